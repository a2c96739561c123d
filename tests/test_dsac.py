"""DSAC: networks, update schedule, learning on Pendulum, save/load, seeding, errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_dsach import DSAC
from sb3_dsach.dsac.policies import DistributionalCritic, EnsembleLinear, EnsembleMLP

SMALL = dict(
    learning_starts=50,
    batch_size=32,
    buffer_size=2_000,
    policy_kwargs=dict(net_arch=[32, 32]),
    device="cpu",
)


def flat_params(module: th.nn.Module) -> th.Tensor:
    return th.cat([p.detach().reshape(-1) for p in module.parameters()])


def test_ensemble_linear_equals_separate_linear_layers() -> None:
    layer = EnsembleLinear(3, 5, 4)
    x = th.randn(7, 5)
    out = layer(x)
    assert out.shape == (3, 7, 4)
    for k in range(3):
        th.testing.assert_close(out[k], x @ layer.weight[k] + layer.bias[k, 0])
    # members are initialised independently, within nn.Linear's bound 1/sqrt(in)
    assert not th.equal(layer.weight[0], layer.weight[1])
    assert layer.weight.abs().max() <= 1 / np.sqrt(5)
    per_member = th.randn(3, 7, 5)
    th.testing.assert_close(layer(per_member)[1], per_member[1] @ layer.weight[1] + layer.bias[1, 0])


def test_ensemble_mlp_structure() -> None:
    mlp = EnsembleMLP(2, 4, 2, [8, 8], th.nn.GELU)
    assert [type(m).__name__ for m in mlp] == [
        "EnsembleLinear",
        "GELU",
        "EnsembleLinear",
        "GELU",
        "EnsembleLinear",
    ]


def test_critic_shapes_and_positive_std() -> None:
    model = DSAC("MlpPolicy", "Pendulum-v1", **SMALL)
    critic: DistributionalCritic = model.critic
    obs = th.randn(11, 3)
    actions = th.rand(11, 1) * 2 - 1
    mean, std = critic(obs, actions)
    assert mean.shape == std.shape == (2, 11)
    assert (std > 0).all()
    assert model.policy.reward_value(obs, actions).shape == (11,)
    th.testing.assert_close(model.policy.reward_value(obs, actions), mean.min(dim=0).values)
    assert critic.std_bar.shape == (2,) and (critic.std_bar < 0).all()  # not initialised before training


def test_default_architecture_is_dsac_t() -> None:
    model = DSAC("MlpPolicy", "Pendulum-v1", device="cpu")
    hidden = [m.out_features for m in model.critic.q_net if isinstance(m, EnsembleLinear)][:-1]
    assert hidden == [256, 256, 256]
    assert [m.out_features for m in model.actor.latent_pi if isinstance(m, th.nn.Linear)] == [256, 256, 256]
    assert isinstance(model.actor.latent_pi[1], th.nn.GELU) and isinstance(model.critic.q_net[1], th.nn.GELU)
    assert model.actor.optimizer.param_groups[0]["lr"] == 3e-4
    assert model.critic.optimizer.param_groups[0]["lr"] == 1e-4
    assert model.ent_coef_optimizer.param_groups[0]["lr"] == 3e-4
    assert model.policy_delay == 2 and model.target_entropy == -1.0


def test_policy_delay_and_targets() -> None:
    model = DSAC("MlpPolicy", "Pendulum-v1", policy_delay=2, seed=0, **SMALL)
    model.learn(60)  # fills the buffer past learning_starts; SB3's update count may end on either parity
    kinds = []
    for _ in range(2):  # two consecutive critic updates: one is critic-only, the other also moves the actor
        actor0, critic0 = flat_params(model.actor), flat_params(model.critic)
        actor_t0, critic_t0 = flat_params(model.actor_target), flat_params(model.critic_target)
        model.train(1, 32)
        actor_step = model._n_updates % 2 == 0
        kinds.append(actor_step)
        assert not th.equal(flat_params(model.critic), critic0)  # the critics learn at every update
        assert th.equal(flat_params(model.actor), actor0) != actor_step
        assert th.equal(flat_params(model.actor_target), actor_t0) != actor_step  # targets move with the actor
        assert th.equal(flat_params(model.critic_target), critic_t0) != actor_step
        if actor_step:  # Polyak with tau = 0.005: targets move a little toward the online nets
            assert (flat_params(model.actor_target) - actor_t0).abs().max() < 0.05
    assert sorted(kinds) == [False, True]


def test_running_std_follows_batch_std() -> None:
    model = DSAC("MlpPolicy", "Pendulum-v1", seed=1, tau_b=0.5, **SMALL)
    model.learn(60)
    old = model.critic.std_bar.clone()
    assert (old > 0).all()
    np.random.seed(7)
    batch = model.replay_buffer.sample(32)
    with th.no_grad():
        _, std = model.critic(batch.observations, batch.actions)
    np.random.seed(7)  # train() draws the same batch
    model.train(1, 32)
    th.testing.assert_close(model.critic.std_bar, 0.5 * old + 0.5 * std.mean(dim=1))


def test_tiny_learn_on_pendulum_logs_reward_side() -> None:
    model = DSAC("MlpPolicy", "Pendulum-v1", seed=0, **SMALL)
    model.learn(150)
    logged = model.logger.name_to_value
    for key in ("critic_loss", "actor_loss_reward", "q_reward", "ent_coef", "critic_std", "ent_coef_loss"):
        assert f"train/{key}" in logged and np.isfinite(logged[f"train/{key}"]), key
    action, _ = model.predict(np.zeros(3, np.float32), deterministic=True)
    assert action.shape == (1,) and -2.0 <= action[0] <= 2.0


def test_same_seed_same_updates() -> None:
    params = []
    for _ in range(2):
        model = DSAC("MlpPolicy", "Pendulum-v1", seed=3, **SMALL)
        model.learn(120)
        params.append(flat_params(model.policy))
    assert th.equal(params[0], params[1])
    other = DSAC("MlpPolicy", "Pendulum-v1", seed=4, **SMALL)
    other.learn(120)
    assert not th.equal(params[0], flat_params(other.policy))


def test_save_load_round_trip_continues_identically(tmp_path) -> None:
    model = DSAC("MlpPolicy", "Pendulum-v1", seed=5, **SMALL)
    model.learn(150)
    model.save(tmp_path / "dsac")
    model.save_replay_buffer(tmp_path / "buffer")
    loaded = DSAC.load(tmp_path / "dsac", env=gym.make("Pendulum-v1"), device="cpu")
    loaded.load_replay_buffer(tmp_path / "buffer")

    obs = np.random.default_rng(0).uniform(-1, 1, (8, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    th.testing.assert_close(loaded.critic.std_bar, model.critic.std_bar)
    th.testing.assert_close(loaded.log_ent_coef, model.log_ent_coef)
    assert loaded._n_updates == model._n_updates and loaded.policy_delay == model.policy_delay
    assert loaded.actor.optimizer.param_groups[0]["lr"] == 3e-4

    for m in (model, loaded):
        m.set_random_seed(11)
        m.learn(80)
    th.testing.assert_close(flat_params(loaded.policy), flat_params(model.policy), rtol=0, atol=0)
    th.testing.assert_close(loaded.critic.std_bar, model.critic.std_bar, rtol=0, atol=0)


def test_learning_rate_schedules_are_separate() -> None:
    model = DSAC(
        "MlpPolicy",
        "Pendulum-v1",
        learning_rate=1e-3,
        actor_learning_rate=lambda progress: 2e-3 * progress,
        alpha_learning_rate=5e-4,
        seed=0,
        **SMALL,
    )
    model.learn(60)
    model._current_progress_remaining = 0.25
    model._update_learning_rate([])
    assert model.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3)
    assert model.actor.optimizer.param_groups[0]["lr"] == pytest.approx(5e-4)
    assert model.ent_coef_optimizer.param_groups[0]["lr"] == pytest.approx(5e-4)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"policy_delay": 0}, "policy_delay must be an integer >= 1, got 0"),
        ({"tau_b": 1.5}, "tau_b must be in \\(0, 1\\], got 1.5"),
        ({"clip_factor": -1.0}, "clip_factor must be > 0, got -1.0"),
        ({"ent_coef": -0.1}, "ent_coef must be"),
        ({"target_update_interval": 0}, "target_update_interval must be an integer >= 1, got 0"),
    ],
)
def test_invalid_arguments_raise(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DSAC("MlpPolicy", "Pendulum-v1", **SMALL, **kwargs)


def test_discrete_actions_are_rejected_with_the_space_named() -> None:
    with pytest.raises(AssertionError, match="Discrete\\(2\\)"):
        DSAC("MlpPolicy", "CartPole-v1", **SMALL)


def test_load_with_mismatching_env_raises(tmp_path) -> None:
    model = DSAC("MlpPolicy", "Pendulum-v1", **SMALL)
    model.save(tmp_path / "dsac")
    with pytest.raises(ValueError, match="Observation spaces do not match"):
        DSAC.load(tmp_path / "dsac", env=gym.make("MountainCarContinuous-v0"), device="cpu")
