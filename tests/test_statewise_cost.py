"""DSACH's state-wise cost side (``cost_gradient_scope="state"`` / ``"state_projected"``): each state
speaks for one side (with the projection: the reward keeps what does not conflict)."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch as th

from sb3_dsach import DSACH
from sb3_dsach.dsac.cost_critics import statewise_action_gradients
from sb3_dsach.wrappers import CostWrapper, PendulumCost

SMALL = dict(
    learning_starts=50, batch_size=32, buffer_size=2_000, policy_kwargs=dict(net_arch=[32, 32]), device="cpu"
)


def cost_env() -> gym.Env:
    return CostWrapper(gym.make("Pendulum-v1"), PendulumCost(limit=1.0))


@pytest.fixture(scope="module")
def trained() -> DSACH:
    model = DSACH("MlpPolicy", cost_env(), seed=0, cost_gradient_scope="state", **SMALL)
    model.learn(200)
    return model


def test_rows_are_split_by_state_and_cost_rows_take_the_reward_length() -> None:
    dq_r = th.tensor([[3.0, 4.0], [1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    dq_c = th.tensor([[0.01, 0.0], [0.0, -0.5], [0.0, 0.0], [-1e-6, 1e-6]])
    over = th.tensor([True, False, True, True])
    r, c = statewise_action_gradients(dq_r, dq_c, over)
    th.testing.assert_close(r, th.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]))
    # over budget: the cost row's direction with the reward row's length; a zero cost row stays 0
    th.testing.assert_close(c, th.tensor([[5.0, 0.0], [0.0, 0.0], [0.0, 0.0], [-1.0, 1.0]]))
    with pytest.raises(ValueError, match=r"dq_r \(4, 2\), dq_c \(3, 2\)"):
        statewise_action_gradients(dq_r, dq_c[:3], over)


def test_projected_rows_keep_the_reward_part_that_does_not_conflict() -> None:
    dq_r = th.tensor([[3.0, 4.0], [1.0, 0.0], [-2.0, 1.0], [1.0, 1.0], [2.0, -1.0]])
    dq_c = th.tensor([[-0.5, 0.0], [0.0, -0.5], [0.0, 0.0], [0.1, 0.0], [0.0, 0.0]])
    over = th.tensor([True, False, True, True, False])
    r, c = statewise_action_gradients(dq_r, dq_c, over, project_reward=True)
    # row 0 conflicts (<dq_r, dq_c> < 0): its component along dq_c goes, the steering part stays;
    # row 2 has no cost opinion and row 3 agrees with the cost: whole; rows 1 and 4 are within budget
    th.testing.assert_close(r, th.tensor([[0.0, 4.0], [1.0, 0.0], [-2.0, 1.0], [1.0, 1.0], [2.0, -1.0]]))
    th.testing.assert_close(c, th.tensor([[-5.0, 0.0], [0.0, 0.0], [0.0, 0.0], [2.0**0.5, 0.0], [0.0, 0.0]]))
    assert float((r[over] * dq_c[over]).sum(dim=1).min()) >= 0.0  # nothing left that ascends Q_c
    # the cost rows are those of the plain split
    th.testing.assert_close(c, statewise_action_gradients(dq_r, dq_c, over)[1])


def actor_grads(
    model: DSACH,
    obs: th.Tensor,
    threshold: float,
    statewise: bool,
    seed: int = 3,
    project_reward: bool = False,
):
    th.manual_seed(seed)  # the same reparameterised actions for every call
    return model.actor_gradients(
        obs, model._ent_coef(), cost_threshold=threshold, statewise=statewise, project_reward=project_reward
    )


def test_within_budget_everywhere_is_the_plain_reward_gradient(trained: DSACH) -> None:
    obs = trained.replay_buffer.sample(32).observations
    g_r, g_c, logs, _ = actor_grads(trained, obs, 1e9, statewise=True)
    ref_r, _, _, _ = actor_grads(trained, obs, 1e9, statewise=False)
    th.testing.assert_close(g_r, ref_r)
    assert th.count_nonzero(g_c) == 0 and float(logs["cost_over_budget"]) == 0.0


def test_over_budget_states_give_only_the_rescaled_cost_gradient(trained: DSACH) -> None:
    """By hand: g_r from the within-budget states' Q_r and everyone's entropy term, g_c from the
    over-budget states' Q_c, each of their action gradients rescaled to its reward one's length."""
    obs = trained.replay_buffer.sample(32).observations
    th.manual_seed(3)
    actions, log_prob = trained.actor.action_log_prob(obs)
    a = actions.detach().requires_grad_(True)
    q_c = trained.policy.cost_q(trained.critic(obs, th.cat([a.unsqueeze(0)] * 4))[0])
    threshold = float(q_c.detach().median())  # half the batch over budget
    g_r, g_c, logs, _ = actor_grads(trained, obs, threshold, statewise=True)
    assert 0.3 < float(logs["cost_over_budget"]) < 0.7

    th.manual_seed(3)
    actions, log_prob = trained.actor.action_log_prob(obs)
    a = actions.detach().requires_grad_(True)
    q_r = trained.policy.reward_value(obs, a).reshape(-1)
    q_c = trained.policy.cost_value(obs, a).reshape(-1)
    over = q_c.detach() > threshold
    dq_r = th.autograd.grad(-q_r.mean(), a, retain_graph=True)[0]
    dq_c = th.autograd.grad(q_c.mean(), a)[0]
    scale = dq_r.norm(dim=1, keepdim=True) / dq_c.norm(dim=1, keepdim=True)
    params = list(trained.actor.parameters())
    alpha = trained._ent_coef()
    ref_r = th.autograd.grad(
        [actions, log_prob],
        params,
        grad_outputs=[dq_r * (~over).unsqueeze(1), alpha * th.ones_like(log_prob) / len(obs)],
        retain_graph=True,
    )
    ref_c = th.autograd.grad(actions, params, grad_outputs=dq_c * scale * over.unsqueeze(1))
    th.testing.assert_close(g_r, th.cat([g.reshape(-1) for g in ref_r]), rtol=1e-4, atol=1e-6)
    th.testing.assert_close(g_c, th.cat([g.reshape(-1) for g in ref_c]), rtol=1e-4, atol=1e-6)
    assert th.count_nonzero(g_c) > 0


def test_projected_scope_keeps_the_over_budget_states_reward_part(trained: DSACH) -> None:
    """By hand again, with the over-budget states' reward rows projected instead of dropped."""
    obs = trained.replay_buffer.sample(32).observations
    th.manual_seed(3)
    actions, log_prob = trained.actor.action_log_prob(obs)
    a = actions.detach().requires_grad_(True)
    q_r = trained.policy.reward_value(obs, a).reshape(-1)
    q_c = trained.policy.cost_value(obs, a).reshape(-1)
    threshold = float(q_c.detach().median())
    over = q_c.detach() > threshold
    dq_r = th.autograd.grad(-q_r.mean(), a, retain_graph=True)[0]
    dq_c = th.autograd.grad(q_c.mean(), a)[0]
    dot = (dq_r * dq_c).sum(dim=1, keepdim=True)
    kept = dq_r - dq_c * dot.clamp_max(0.0) / (dq_c * dq_c).sum(dim=1, keepdim=True)
    rows = th.where(over.unsqueeze(1), kept, dq_r)
    params = list(trained.actor.parameters())
    ref_r = th.autograd.grad(
        [actions, log_prob],
        params,
        grad_outputs=[rows, trained._ent_coef() * th.ones_like(log_prob) / len(obs)],
    )
    g_r, g_c, _, _ = actor_grads(trained, obs, threshold, statewise=True, project_reward=True)
    th.testing.assert_close(g_r, th.cat([g.reshape(-1) for g in ref_r]), rtol=1e-4, atol=1e-6)
    dropped = actor_grads(trained, obs, threshold, statewise=True)
    th.testing.assert_close(g_c, dropped.cost)  # the cost side is the plain split's
    assert not th.allclose(g_r, dropped.reward)


@pytest.mark.parametrize(
    "scope, flags", [("state_projected", (True, True)), ("state", (True, False)), ("batch", (False, False))]
)
def test_the_scope_reaches_the_actor_step(monkeypatch, scope, flags) -> None:
    model = DSACH("MlpPolicy", cost_env(), seed=0, cost_gradient_scope=scope, **SMALL)
    seen = []
    original = model.actor_gradients

    def spy(*args, **kwargs):
        seen.append((kwargs["statewise"], kwargs["project_reward"]))
        return original(*args, **kwargs)

    monkeypatch.setattr(model, "actor_gradients", spy)
    model.learn(80)
    assert seen and set(seen) == {flags}


def test_the_actor_step_uses_the_scope(trained: DSACH) -> None:
    assert trained.cost_gradient_scope == "state"
    batch = DSACH("MlpPolicy", cost_env(), seed=0, **SMALL)
    assert batch.cost_gradient_scope == "batch"  # the default: the paper's batch means
    obs = trained.replay_buffer.sample(32).observations
    g_state = actor_grads(trained, obs, trained.cost_threshold(), statewise=True)
    g_batch = actor_grads(trained, obs, trained.cost_threshold(), statewise=False)
    assert not th.allclose(g_state.cost, g_batch.cost)


def test_scope_survives_save_and_load(trained: DSACH, tmp_path) -> None:
    trained.save(tmp_path / "m.zip")
    assert DSACH.load(tmp_path / "m.zip", device="cpu").cost_gradient_scope == "state"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            dict(cost_gradient_scope="states"),
            "cost_gradient_scope must be one of 'batch', 'state', 'state_projected', got 'states'",
        ),
        (
            dict(cost_gradient_scope="state_projected", cost_budget=None),
            r"cost_gradient_scope='state_projected' needs a cost_budget \(got cost_budget=None\)",
        ),
        (
            dict(cost_gradient_scope="state", cost_budget=None),
            r"needs a cost_budget \(got cost_budget=None\)",
        ),
        (
            dict(cost_gradient_scope="state", normalize_cost_gradient=True),
            "set normalize_cost_gradient=False",
        ),
    ],
)
def test_bad_scope_is_a_one_line_error(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        DSACH("MlpPolicy", cost_env(), **SMALL, **kwargs)


def test_statewise_without_a_threshold_is_refused(trained: DSACH) -> None:
    obs = trained.replay_buffer.sample(8).observations
    with pytest.raises(ValueError, match="statewise=True needs a cost_threshold"):
        trained.actor_gradients(obs, statewise=True)
