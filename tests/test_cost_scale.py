"""DSACH's defaults for a user's env (issue 13): cost budget, cost-unit invariance of the actor step."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch as th
import yaml

from sb3_dsach import DSACH
from sb3_dsach.dsach.harmonic import harmonic_gradient
from sb3_dsach.wrappers import CostWrapper, PendulumCost
from sb3_dsach.zoo_configs import CONFIG_DIR

SMALL = dict(learning_starts=50, batch_size=32, buffer_size=2_000, policy_kwargs=dict(net_arch=[32, 32]), device="cpu")


class Scaled:
    def __init__(self, base, scale: float):
        self.base, self.scale = base, scale

    def __call__(self, *args):
        return self.scale * self.base(*args)


def cost_env(scale: float = 1.0, limit: float = 1.0) -> gym.Env:
    return CostWrapper(gym.make("Pendulum-v1"), Scaled(PendulumCost(limit=limit), scale))


@pytest.fixture(scope="module")
def trained() -> DSACH:
    model = DSACH("MlpPolicy", cost_env(), seed=0, **SMALL)
    model.learn(200)
    return model


def harmonic_step(model: DSACH, obs: th.Tensor, seed: int) -> th.Tensor:
    th.manual_seed(seed)  # the same reparameterised actions for every call
    g_r, g_c, _, _ = model.actor_gradients(
        obs, model._ent_coef(), cost_threshold=model.cost_threshold(), normalize_cost=model.normalize_cost_gradient
    )
    return harmonic_gradient(g_r, g_c, lam=model.cost_weight, rho=model.harmonic_rho)


def test_defaults_are_sac_rates_with_budget_and_normalised_cost() -> None:
    model = DSACH("MlpPolicy", cost_env(), **SMALL)
    assert (model.learning_rate, model.actor_learning_rate, model.alpha_learning_rate) == (3e-4, 3e-4, 3e-4)
    assert (model.policy_delay, model.harmonic_rho, model.cost_weight) == (1, 0.9, 1.0)
    assert (model.cost_budget, model.normalize_cost, model.normalize_cost_gradient) == (0.1, True, False)
    assert model.cost_scale == 0.0 and model.cost_value_unit() == 1.0


def test_paper_zoo_config_sets_every_changed_default() -> None:
    entry = yaml.safe_load((CONFIG_DIR / "dsach.yml").read_text())["multilane-v0"]
    paper = dict(
        learning_rate=1e-4, actor_learning_rate=3e-4, alpha_learning_rate=3e-4, policy_delay=2,
        harmonic_rho=0.9, cost_weight=1.0, harmonic_max_iter=20, cost_budget=None, normalize_cost=False,
        normalize_cost_gradient=False,
    )
    assert {k: entry[k] for k in paper} == paper


def test_cost_scale_is_the_largest_cost_collected(trained: DSACH) -> None:
    costs = trained.replay_buffer.costs[: trained.replay_buffer.pos]
    assert trained.cost_scale == pytest.approx(float(abs(costs).max())) and trained.cost_scale == 1.0
    assert trained.cost_threshold() == pytest.approx(0.1)


def test_no_cost_gradient_before_a_cost_or_within_the_budget(trained: DSACH) -> None:
    obs = trained.replay_buffer.sample(32).observations
    for threshold in (float("inf"), 1e9):  # inf: no cost collected yet
        _, g_c, logs, _ = trained.actor_gradients(obs, cost_threshold=threshold, normalize_cost=True)
        assert th.count_nonzero(g_c) == 0 and float(logs["cost_over_budget"]) == 0.0
    fresh = DSACH("MlpPolicy", cost_env(limit=100.0), seed=0, **SMALL)  # the cost is never paid
    fresh.learn(80)
    assert fresh.cost_scale == 0.0 and fresh.cost_threshold() == float("inf")


def test_budget_gradient_is_the_hinge_gradient(trained: DSACH) -> None:
    obs = trained.replay_buffer.sample(32).observations
    d = 0.2
    th.manual_seed(4)
    _, g_c, _, _ = trained.actor_gradients(obs, cost_threshold=d)
    th.manual_seed(4)
    actions, _ = trained.actor.action_log_prob(obs)
    hinge = th.relu(trained.policy.cost_value(obs, actions) - d).mean()
    ref = th.cat([g.reshape(-1) for g in th.autograd.grad(hinge, list(trained.actor.parameters()))])
    th.testing.assert_close(g_c, ref)
    # a budget inside the batch's Q_c: the hinge is per state, so only the states over it count
    th.manual_seed(4)
    actions, _ = trained.actor.action_log_prob(obs)
    q_c = trained.policy.cost_value(obs, actions).reshape(-1)
    d = float(q_c.detach().median())
    hinge = th.relu(q_c - d).mean()
    params = list(trained.actor.parameters())
    ref = th.cat([g.reshape(-1) for g in th.autograd.grad(hinge, params, retain_graph=True)])
    th.manual_seed(4)
    _, g_c, logs, _ = trained.actor_gradients(obs, cost_threshold=d)
    assert 0.3 < float(logs["cost_over_budget"]) < 0.7
    th.testing.assert_close(g_c, ref)
    whole = th.cat([g.reshape(-1) for g in th.autograd.grad(q_c.mean(), params)])
    assert not th.allclose(g_c, whole)  # a per-batch switch would give the whole batch's gradient


def test_cost_scale_is_saved_with_the_model(trained: DSACH, tmp_path) -> None:
    """A model loaded without its replay buffer (evaluation, the cost shield) keeps its cost unit."""
    model = DSACH("MlpPolicy", cost_env(scale=566.5), seed=0, **SMALL)
    model.learn(80)
    assert model.cost_scale == pytest.approx(566.5) and model.cost_value_unit() == pytest.approx(566.5)
    model.save(tmp_path / "m.zip")
    loaded = DSACH.load(tmp_path / "m.zip", device="cpu")
    assert loaded.cost_scale == pytest.approx(566.5) and loaded.cost_value_unit() == pytest.approx(566.5)
    assert loaded.cost_threshold() == pytest.approx(model.cost_threshold())


def test_actor_step_is_invariant_to_the_cost_units(monkeypatch: pytest.MonkeyPatch) -> None:
    """Raw costs (``normalize_cost=False``): Q_c and the collected costs x100 (a crash counted as
    100) give the same h with the normalised cost gradient and the budget in units of c_max, and
    a different h with the paper's raw g_c."""
    model = DSACH("MlpPolicy", cost_env(), seed=0, normalize_cost=False, normalize_cost_gradient=True, **SMALL)
    model.learn(200)
    obs = model.replay_buffer.sample(64).observations
    h1, paper_1 = harmonic_step(model, obs, 5), harmonic_step_raw(model, obs, 5)
    cost_q = model.policy.cost_q
    monkeypatch.setattr(model.policy, "cost_q", lambda means: 100.0 * cost_q(means))
    monkeypatch.setattr(model, "cost_scale", 100.0 * model.cost_scale)
    h100, paper_100 = harmonic_step(model, obs, 5), harmonic_step_raw(model, obs, 5)
    assert th.count_nonzero(h1) > 0
    th.testing.assert_close(h100, h1, rtol=1e-4, atol=1e-6 * float(h1.abs().max()))
    assert not th.allclose(paper_100, paper_1, rtol=1e-2, atol=1e-2 * float(paper_1.abs().max()))


def harmonic_step_raw(model: DSACH, obs: th.Tensor, seed: int) -> th.Tensor:
    th.manual_seed(seed)
    g_r, g_c, _, _ = model.actor_gradients(obs, model._ent_coef())
    return harmonic_gradient(g_r, g_c, lam=model.cost_weight, rho=model.harmonic_rho)


def actor_after(scale: float, steps: int = 200, **kwargs) -> tuple[th.Tensor, DSACH]:
    model = DSACH("MlpPolicy", cost_env(scale), seed=1, **SMALL, **kwargs)
    model.learn(steps)
    probe = th.linspace(-1, 1, 60).reshape(20, 3)
    return model.actor(probe, deterministic=True).detach(), model


def test_cost_times_100_trains_the_same_actor() -> None:
    """End to end: a 0/1 cost and the same cost x100, same seed. With the defaults the
    training is the same (the critics see c / c_max); with the paper's raw costs it is not."""
    (a1, m1), (a100, m100) = actor_after(1.0), actor_after(100.0)
    assert (m1.cost_scale, m100.cost_scale) == (1.0, 100.0)
    th.testing.assert_close(a100, a1, rtol=0, atol=1e-6)
    assert m100.cost_value_unit() == 100.0 and m1.cost_value_unit() == 1.0
    paper = dict(cost_budget=None, normalize_cost=False, normalize_cost_gradient=False)
    (p1, _), (p100, _) = actor_after(1.0, **paper), actor_after(100.0, **paper)
    assert float((p1 - p100).abs().max()) > 1e-3
