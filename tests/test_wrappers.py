"""CostWrapper, PendulumCost and crash_cost."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from sb3_dsach.wrappers import CostWrapper, PendulumCost, crash_cost


def test_cost_wrapper_adds_cost_from_the_step() -> None:
    seen = {}

    def cost_fn(obs, action, reward, terminated, truncated, info):
        seen.update(obs=obs, action=action, reward=reward)
        return abs(float(obs[2]))

    env = CostWrapper(gym.make("Pendulum-v1"), cost_fn)
    env.reset(seed=0)
    action = np.array([1.5], np.float32)
    obs, reward, _, _, info = env.step(action)
    assert info["cost"] == pytest.approx(abs(float(obs[2])))
    assert seen["obs"] is obs and seen["action"] is action and seen["reward"] == reward


def test_pendulum_cost_flags_large_angular_velocity() -> None:
    cost = PendulumCost(limit=5.0)
    assert cost(np.array([1.0, 0.0, 5.5]), None, 0.0, False, False, {}) == 1.0
    assert cost(np.array([1.0, 0.0, -6.0]), None, 0.0, False, False, {}) == 1.0
    assert cost(np.array([1.0, 0.0, 4.9]), None, 0.0, False, False, {}) == 0.0
    with pytest.raises(ValueError, match="limit must be a finite number >= 0, got -1"):
        PendulumCost(limit=-1)


def test_wrapper_rejects_bad_costs() -> None:
    env = CostWrapper(gym.make("Pendulum-v1"), lambda *args: float("nan"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="cost_fn must return a finite number, got nan"):
        env.step(np.zeros(1, np.float32))
    with pytest.raises(TypeError, match="cost_fn must be callable"):
        CostWrapper(gym.make("Pendulum-v1"), 3.0)


def test_crash_cost() -> None:
    assert crash_cost(None, None, 0.0, True, False, {"crashed": True}) == 1.0
    assert crash_cost(None, None, 0.0, False, False, {"crashed": False}) == 0.0
    with pytest.raises(KeyError, match="crash_cost needs info\\['crashed'\\]"):
        crash_cost(None, None, 0.0, False, False, {})


def test_offroad_and_highway_cost_read_highway_infos() -> None:
    from sb3_dsach.wrappers import HighwayCost, offroad_cost

    on = {"crashed": False, "rewards": {"on_road_reward": 1.0}}
    off = {"crashed": True, "rewards": {"on_road_reward": 0.0}}
    assert offroad_cost(None, None, 0.0, False, False, on) == 0.0
    assert offroad_cost(None, None, 0.0, False, False, off) == 1.0
    assert HighwayCost()(None, None, 0.0, False, False, off) == 1.0  # crash only by default
    assert HighwayCost(crash=100.0, offroad=2.0)(None, None, 0.0, False, False, off) == 102.0
    assert HighwayCost(crash=0.0, offroad=1.0)(None, None, 0.0, False, False, on) == 0.0
    with pytest.raises(KeyError, match="offroad_cost needs info\\['rewards'\\]\\['on_road_reward'\\]"):
        offroad_cost(None, None, 0.0, False, False, {"crashed": False})
    with pytest.raises(ValueError, match="offroad must be a finite number >= 0, got -1"):
        HighwayCost(offroad=-1)


def test_highway_cost_wrapper_on_a_real_highway_env_scene() -> None:
    highway_env = pytest.importorskip("highway_env")
    from sb3_dsach.wrappers import HighwayCostWrapper

    assert highway_env is not None
    config = {"action": {"type": "ContinuousAction"}, "vehicles_count": 5, "duration": 3}
    env = HighwayCostWrapper(gym.make("highway-fast-v0", config=config), crash=1.0, offroad=1.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(2, np.float32))
    expected = float(info["crashed"]) + float(not info["rewards"]["on_road_reward"])
    assert info["cost"] == expected


def test_state_limit_cost() -> None:
    from sb3_dsach.wrappers import StateLimitCost, StateLimitCostWrapper

    speed = StateLimitCost(1, low=-0.04, high=0.04)
    assert speed(np.array([-0.5, 0.05]), None, 0.0, False, False, {}) == 1.0
    assert speed(np.array([-0.5, -0.05]), None, 0.0, False, False, {}) == 1.0
    assert speed(np.array([-0.5, 0.01]), None, 0.0, False, False, {}) == 0.0
    assert StateLimitCost(0, high=0.3)(np.array([0.4]), None, 0.0, False, False, {}) == 1.0
    pend = StateLimitCost(2, low=-5.0, high=5.0)
    for obs in (np.array([1.0, 0.0, 5.5]), np.array([1.0, 0.0, 4.0])):
        assert pend(obs, None, 0.0, False, False, {}) == PendulumCost(5.0)(obs, None, 0.0, False, False, {})
    env = StateLimitCostWrapper(gym.make("MountainCarContinuous-v0"), index=1, low=-0.04, high=0.04)
    env.reset(seed=0)
    assert env.step(np.zeros(1, np.float32))[4]["cost"] == 0.0
    for kwargs, match in (
        ({"index": -1, "high": 1.0}, "index must be an integer >= 0, got -1"),
        ({"index": 0}, "StateLimitCost needs low, high or both, got neither"),
        ({"index": 0, "low": 1.0, "high": 0.0}, "low must be <= high, got low=1.0 > high=0.0"),
        ({"index": 0, "low": "a"}, "low must be a number or None, got 'a'"),
    ):
        with pytest.raises(ValueError, match=match):
            StateLimitCost(**kwargs)
    with pytest.raises(ValueError, match="index 5 is out of range for an observation of size 2"):
        StateLimitCost(5, high=1.0)(np.zeros(2), None, 0.0, False, False, {})
