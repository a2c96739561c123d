"""DSACH: cost critics, harmonic actor step, costs from info, save/load, errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_dsach import DSACH
from sb3_dsach.dsach.harmonic import harmonic_gradient
from sb3_dsach.replay.cost_buffers import CostReplayBuffer, CostReplayBufferSamples
from sb3_dsach.wrappers import CostWrapper, PendulumCost

SMALL = dict(
    learning_starts=50,
    batch_size=32,
    buffer_size=2_000,
    policy_kwargs=dict(net_arch=[32, 32]),
    device="cpu",
)


def cost_env() -> gym.Env:
    return CostWrapper(gym.make("Pendulum-v1"), PendulumCost(limit=1.0))


def flat_params(module: th.nn.Module) -> th.Tensor:
    return th.cat([p.detach().reshape(-1) for p in module.parameters()])


@pytest.fixture(scope="module")
def trained() -> DSACH:
    model = DSACH("MlpPolicy", cost_env(), seed=0, **SMALL)
    model.learn(150)
    return model


def test_policy_has_reward_and_cost_twins(trained: DSACH) -> None:
    obs, actions = th.randn(9, 3), th.rand(9, 1) * 2 - 1
    mean, std = trained.critic(obs, actions)
    assert mean.shape == std.shape == (4, 9)
    th.testing.assert_close(trained.policy.reward_value(obs, actions), mean[:2].min(dim=0).values)
    th.testing.assert_close(trained.policy.cost_value(obs, actions), mean[2:].max(dim=0).values)
    assert isinstance(trained.replay_buffer, CostReplayBuffer)
    assert trained.critic.std_bar.shape == (4,) and (trained.critic.std_bar > 0).all()


def test_tiny_learn_logs_every_documented_key(trained: DSACH) -> None:
    logged = trained.logger.name_to_value
    keys = (
        "critic_loss",
        "cost_critic_loss",
        "actor_loss_reward",
        "actor_loss_cost",
        "q_reward",
        "q_cost",
        "grad_cosine",
        "conflict_fraction",
        "harmonic_w",
        "ent_coef",
    )
    for key in keys:
        assert f"train/{key}" in logged and np.isfinite(logged[f"train/{key}"]), key
    assert -1.0 <= logged["train/grad_cosine"] <= 1.0
    assert 0.0 <= logged["train/harmonic_w"] <= 1.0 and 0.0 <= logged["train/conflict_fraction"] <= 1.0


def test_actor_gradients_equal_direct_autograd(trained: DSACH) -> None:
    obs = trained.replay_buffer.sample(32).observations
    alpha = trained._ent_coef()
    th.manual_seed(1)
    g_r, g_c, _, _ = trained.actor_gradients(obs, alpha)
    th.manual_seed(1)  # same reparameterised actions
    actions, log_prob = trained.actor.action_log_prob(obs)
    loss_r = (alpha * log_prob - trained.policy.reward_value(obs, actions)).mean()
    loss_c = trained.policy.cost_value(obs, actions).mean()
    params = list(trained.actor.parameters())
    ref_r = th.cat([g.reshape(-1) for g in th.autograd.grad(loss_r, params, retain_graph=True)])
    ref_c = th.cat([g.reshape(-1) for g in th.autograd.grad(loss_c, params)])
    th.testing.assert_close(g_r, ref_r)
    th.testing.assert_close(g_c, ref_c)
    assert g_r.numel() == sum(p.numel() for p in params)


def test_actor_step_applies_the_harmonic_gradient(trained: DSACH) -> None:
    obs = trained.replay_buffer.sample(32).observations
    alpha = trained._ent_coef()
    th.manual_seed(2)
    g_r, g_c, _, _ = trained.actor_gradients(obs, alpha)
    expected = harmonic_gradient(g_r, g_c, lam=trained.cost_weight, rho=trained.harmonic_rho)
    state = {k: v.clone() for k, v in trained.actor.state_dict().items()}
    opt_state = trained.actor.optimizer.state_dict()
    th.manual_seed(2)
    trained._actor_step(obs, alpha)
    written = th.cat([p.grad.reshape(-1) for p in trained.actor.parameters()])
    th.testing.assert_close(written, expected)
    trained.actor.load_state_dict(state)
    trained.actor.optimizer.load_state_dict(opt_state)


def test_rho_zero_is_the_weighted_sum_of_gradients() -> None:
    model = DSACH("MlpPolicy", cost_env(), seed=0, harmonic_rho=0.0, cost_weight=2.0, **SMALL)
    model.learn(60)
    obs = model.replay_buffer.sample(32).observations
    alpha = model._ent_coef()
    th.manual_seed(3)
    g_r, g_c, _, _ = model.actor_gradients(obs, alpha)
    th.manual_seed(3)
    model._actor_step(obs, alpha)
    written = th.cat([p.grad.reshape(-1) for p in model.actor.parameters()])
    th.testing.assert_close(written, g_r + 2.0 * g_c)


def _hand_batch(n: int = 3) -> CostReplayBufferSamples:
    z = th.zeros(n, 1)
    return CostReplayBufferSamples(
        observations=th.zeros(n, 3),
        actions=z,
        next_observations=th.zeros(n, 3),
        dones=th.tensor([[0.0], [1.0], [0.0]]),
        rewards=th.tensor([[1.0], [2.0], [3.0]]),
        costs=th.tensor([[0.5], [1.0], [0.0]]),
    )


@pytest.mark.parametrize(("choice", "cost_twin"), [("max", 1), ("min", 0)])
def test_cost_targets_have_no_entropy_and_use_the_chosen_twin(choice: str, cost_twin: int) -> None:
    model = DSACH("MlpPolicy", cost_env(), cost_critic_choice=choice, gamma=0.5, **SMALL)
    next_mean = th.tensor(
        [
            [10.0, 10.0, 10.0],  # reward twin 0
            [20.0, 20.0, 20.0],  # reward twin 1
            [1.0, 1.0, 1.0],  # cost twin 0
            [4.0, 4.0, 4.0],  # cost twin 1
        ]
    )
    next_std = th.zeros(4, 3)  # zero std: the sampled target equals the expected one
    log_prob = th.full((3,), 2.0)
    alpha = th.tensor([3.0])
    y_q, y_z = model._critic_targets(_hand_batch(), next_mean, next_std, log_prob, alpha)
    assert y_q.shape == (4, 3)
    not_done = th.tensor([0.5, 0.0, 0.5])
    reward_target = th.tensor([1.0, 2.0, 3.0]) + not_done * (
        10.0 - 3.0 * 2.0
    )  # min reward twin, with entropy
    cost_target = th.tensor([0.5, 1.0, 0.0]) + not_done * next_mean[2 + cost_twin]  # no entropy term
    th.testing.assert_close(y_q[:2], reward_target.expand(2, 3))
    th.testing.assert_close(y_q[2:], cost_target.expand(2, 3))
    th.testing.assert_close(y_z, y_q)


def test_env_without_cost_fails_on_first_step() -> None:
    model = DSACH("MlpPolicy", "Pendulum-v1", **SMALL)
    with pytest.raises(KeyError, match="info without 'cost'.*CostWrapper"):
        model.learn(5)


def test_buffer_without_costs_is_a_clear_error() -> None:
    from stable_baselines3.common.buffers import ReplayBuffer

    model = DSACH("MlpPolicy", cost_env(), replay_buffer_class=ReplayBuffer, **SMALL)
    with pytest.raises(TypeError, match="samples carry `.costs`"):
        model.learn(60)


def test_save_load_keeps_costs_and_continues_identically(tmp_path) -> None:
    model = DSACH("MlpPolicy", cost_env(), seed=7, **SMALL)
    model.learn(150)
    model.save(tmp_path / "dsach")
    model.save_replay_buffer(tmp_path / "buffer")
    loaded = DSACH.load(tmp_path / "dsach", env=cost_env(), device="cpu")
    loaded.load_replay_buffer(tmp_path / "buffer")

    np.testing.assert_array_equal(loaded.replay_buffer.costs, model.replay_buffer.costs)
    assert loaded.replay_buffer.costs.sum() > 0
    assert (loaded.harmonic_rho, loaded.cost_weight, loaded.cost_critic_choice) == (0.9, 1.0, "max")
    obs = np.random.default_rng(0).uniform(-1, 1, (8, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    obs_t, act_t = th.as_tensor(obs), th.zeros(8, 1)
    th.testing.assert_close(loaded.policy.cost_value(obs_t, act_t), model.policy.cost_value(obs_t, act_t))

    for m in (model, loaded):
        m.set_random_seed(13)
        m.learn(80)
    th.testing.assert_close(flat_params(loaded.policy), flat_params(model.policy), rtol=0, atol=0)
    th.testing.assert_close(loaded.critic.std_bar, model.critic.std_bar, rtol=0, atol=0)
    th.testing.assert_close(loaded.log_ent_coef, model.log_ent_coef, rtol=0, atol=0)


def test_same_seed_same_updates() -> None:
    params = []
    for _ in range(2):
        model = DSACH("MlpPolicy", cost_env(), seed=3, **SMALL)
        model.learn(110)
        params.append(flat_params(model.policy))
    assert th.equal(params[0], params[1])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"harmonic_rho": 1.0}, "harmonic_rho must be a number in \\[0, 1\\), got 1.0"),
        ({"cost_weight": -0.5}, "cost_weight must be a finite number >= 0, got -0.5"),
        ({"harmonic_max_iter": -2}, "harmonic_max_iter must be an integer >= 0, got -2"),
        ({"cost_critic_choice": "mean"}, "cost_critic_choice must be one of \\('max', 'min'\\), got 'mean'"),
        ({"n_steps": 3}, "DSACH does not support n-step returns"),
    ],
)
def test_invalid_arguments_raise(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DSACH("MlpPolicy", cost_env(), **SMALL, **kwargs)


def test_multi_input_policy_learns_with_dict_observations() -> None:
    class DictObs(gym.ObservationWrapper):
        def __init__(self, env: gym.Env):
            super().__init__(env)
            self.observation_space = gym.spaces.Dict({"state": env.observation_space})

        def observation(self, observation):
            return {"state": observation}

    model = DSACH("MultiInputPolicy", DictObs(cost_env()), seed=0, **SMALL)
    model.learn(70)
    assert type(model.replay_buffer).__name__ == "CostDictReplayBuffer"
    assert model._n_updates > 0


def test_cost_value_follows_cost_critic_choice_also_after_load(tmp_path) -> None:
    model = DSACH("MlpPolicy", cost_env(), seed=3, cost_critic_choice="min", **SMALL)
    obs, actions = th.randn(7, 3), th.rand(7, 1) * 2 - 1
    mean, _ = model.critic(obs, actions)
    assert not th.equal(mean[2], mean[3])  # the twins differ, so min and max differ
    th.testing.assert_close(model.policy.cost_value(obs, actions), mean[2:].min(dim=0).values)
    model.save(tmp_path / "dsach_min")
    loaded = DSACH.load(tmp_path / "dsach_min", device="cpu")
    assert loaded.policy.cost_critic_choice == "min"
    th.testing.assert_close(loaded.policy.cost_value(obs, actions), mean[2:].min(dim=0).values)


def test_pessimistic_cost_rejects_an_unknown_choice() -> None:
    from sb3_dsach.dsac.policies import pessimistic_cost

    with pytest.raises(ValueError, match="'mean'"):
        pessimistic_cost(th.zeros(2, 3), "mean")
