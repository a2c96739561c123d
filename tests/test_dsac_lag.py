import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_dsach import DSACLag
from sb3_dsach.dsaclag.lagrangian import LagrangeMultiplier, PIDLagrangian
from sb3_dsach.wrappers import CostWrapper, PendulumCost

SMALL = dict(policy_kwargs=dict(net_arch=[32, 32]), learning_starts=50, batch_size=32, buffer_size=2_000)


def pendulum_with_cost():
    return CostWrapper(gym.make("Pendulum-v1", max_episode_steps=50), PendulumCost(limit=1.0))


def test_learns_and_raises_multiplier_while_cost_is_over_limit():
    model = DSACLag("MlpPolicy", pendulum_with_cost(), cost_limit=0.0, lagrangian_lr=0.05, seed=0, **SMALL)
    model.learn(400)
    # Pendulum swinging at > 1 rad/s for part of every episode: cost above the 0 limit
    assert model.lagrangian.value > 0.0
    assert model._n_updates > 0
    assert np.isfinite(model.logger.name_to_value["train/lagrange_multiplier"])


def test_multiplier_stays_at_zero_under_a_loose_limit():
    model = DSACLag("MlpPolicy", pendulum_with_cost(), cost_limit=1e6, seed=0, **SMALL)
    model.learn(300)
    assert model.lagrangian.value == 0.0


def test_episode_costs_are_summed_per_episode():
    model = DSACLag("MlpPolicy", pendulum_with_cost(), cost_limit=0.0, seed=0, **SMALL)
    model._setup_learn(100)
    model._update_info_buffer([{"cost": 2.0}], np.array([False]))
    model._update_info_buffer([{"cost": 3.0}], np.array([True]))
    model._update_info_buffer([{"cost": 1.0}], np.array([False]))
    assert list(model._finished_episode_costs) == [5.0]
    assert model._running_episode_cost.tolist() == [1.0]
    with pytest.raises(KeyError, match="cost"):
        model._update_info_buffer([{}], np.array([False]))


def test_actor_loss_is_the_normalised_lagrangian():
    model = DSACLag("MlpPolicy", pendulum_with_cost(), seed=0, lagrangian_init=3.0, ent_coef=0.0, **SMALL)
    obs = th.randn(16, 3)
    th.manual_seed(0)
    logs = model._actor_step(obs, th.tensor(0.0))
    expected = (logs["actor_loss_reward"] + 3.0 * logs["actor_loss_cost"]) / 4.0
    assert float(logs["actor_loss"]) == pytest.approx(float(expected), rel=1e-6)


def test_pid_option_and_save_load(tmp_path):
    model = DSACLag("MlpPolicy", pendulum_with_cost(), cost_limit=0.0, lagrangian_method="pid", seed=0, **SMALL)
    assert isinstance(model.lagrangian, PIDLagrangian)
    model.learn(200)
    model.save(tmp_path / "lag")
    loaded = DSACLag.load(tmp_path / "lag", env=pendulum_with_cost())
    assert loaded.lagrangian.state_dict() == model.lagrangian.state_dict()
    assert isinstance(DSACLag("MlpPolicy", pendulum_with_cost(), **SMALL).lagrangian, LagrangeMultiplier)


def test_bad_lagrangian_arguments():
    with pytest.raises(ValueError, match="lagrangian_method"):
        DSACLag("MlpPolicy", pendulum_with_cost(), lagrangian_method="newton", **SMALL)
    with pytest.raises(ValueError, match="pid_gains"):
        DSACLag("MlpPolicy", pendulum_with_cost(), lagrangian_method="pid", pid_gains=(1.0, 2.0), **SMALL)
    with pytest.raises(ValueError, match="initial"):
        DSACLag("MlpPolicy", pendulum_with_cost(), lagrangian_init=-1.0, **SMALL)


def test_window_keeps_the_last_episodes_and_updates_at_every_call():
    model = DSACLag(
        "MlpPolicy", pendulum_with_cost(), cost_limit=0.0, lagrangian_lr=0.1, lagrangian_window=2, seed=0, **SMALL
    )
    model._setup_learn(100)
    for cost in (1.0, 2.0, 4.0):
        model._update_info_buffer([{"cost": cost}], np.array([True]))
    assert list(model._finished_episode_costs) == [2.0, 4.0]  # the last 2 episodes
    model._update_multiplier()
    model._update_multiplier()  # no new episode: the same window counts again
    assert model.lagrangian.value == pytest.approx(2 * 0.1 * 3.0)
    assert list(model._finished_episode_costs) == [2.0, 4.0]


def test_without_window_each_episode_counts_once():
    model = DSACLag("MlpPolicy", pendulum_with_cost(), cost_limit=0.0, lagrangian_lr=0.1, seed=0, **SMALL)
    model._setup_learn(100)
    model._update_info_buffer([{"cost": 3.0}], np.array([True]))
    model._update_multiplier()
    model._update_multiplier()  # nothing finished since: no update
    assert model.lagrangian.value == pytest.approx(0.1 * 3.0)


def test_adam_option_learns_and_survives_save_load(tmp_path):
    model = DSACLag(
        "MlpPolicy",
        pendulum_with_cost(),
        cost_limit=0.0,
        lagrangian_optimizer="adam",
        lagrangian_lr=0.01,
        lagrangian_window=5,
        seed=0,
        **SMALL,
    )
    model.learn(300)
    updates = model._n_updates
    assert model.lagrangian.optimizer == "adam" and model.lagrangian.steps == updates
    # Adam's steps are about lr each: after n updates on a violation of one sign, about n * lr
    assert 0.5 * 0.01 * updates < model.lagrangian.value < 1.1 * 0.01 * updates
    model.save(tmp_path / "lag")
    loaded = DSACLag.load(tmp_path / "lag", env=pendulum_with_cost())
    assert loaded.lagrangian.state_dict() == model.lagrangian.state_dict()
    assert loaded._finished_episode_costs.maxlen == 5
    assert list(loaded._finished_episode_costs) == list(model._finished_episode_costs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(lagrangian_optimizer="rmsprop"), "lagrangian_optimizer"),
        (dict(lagrangian_method="pid", lagrangian_optimizer="adam"), "'dual' rule"),
        (dict(lagrangian_window=0), "lagrangian_window"),
        (dict(lagrangian_window=2.5), "lagrangian_window"),
        (dict(lagrangian_window=True), "lagrangian_window"),
    ],
)
def test_bad_multiplier_schedule_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DSACLag("MlpPolicy", pendulum_with_cost(), **kwargs, **SMALL)
