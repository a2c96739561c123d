import pytest
from stable_baselines3 import SAC

from sb3_dsach import DSAC, DSACH, DSACLag
from sb3_dsach.workflow.registry import ALGORITHMS, OWN_ALGORITHMS, algorithm_class, algorithm_name


def test_names_and_classes_round_trip():
    expected = {"dsac": DSAC, "dsach": DSACH, "dsaclag": DSACLag, "sac": SAC}
    assert set(ALGORITHMS) == set(expected) and set(OWN_ALGORITHMS) == {"dsac", "dsach", "dsaclag"}
    for name, cls in expected.items():
        assert algorithm_class(name) is cls
        assert algorithm_name(cls) == name  # DSACLag subclasses DSACH and still maps to its own name


def test_subclass_maps_to_its_registered_base_and_unknown_names_fail():
    class MyDSACH(DSACH):
        pass

    assert algorithm_name(MyDSACH) == "dsach"
    with pytest.raises(ValueError, match="'ppo'"):
        algorithm_class("ppo")
