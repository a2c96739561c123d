"""Critic accuracy: discounted targets by hand, error summaries, and a run on a real model."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sb3_dsach import DSACH
from sb3_dsach.workflow.cli import main
from sb3_dsach.workflow.critic_accuracy import critic_accuracy, discounted_to_go, summarise_errors


def test_discounted_to_go_by_hand():
    np.testing.assert_allclose(discounted_to_go(np.array([1.0, 2.0, 3.0]), 0.5), [1 + 1 + 0.75, 2 + 1.5, 3.0])
    np.testing.assert_allclose(discounted_to_go(np.array([1.0, 1.0]), 0.5, tail=8.0), [1 + 0.5 + 2.0, 1 + 4.0])
    with pytest.raises(ValueError, match="1.5"):
        discounted_to_go(np.ones(2), 1.5)


def test_summarise_errors():
    s = summarise_errors(np.array([1.0, 2.0, 3.0]), np.array([0.0, 1.0, 2.0]))
    assert s["bias"] == pytest.approx(1.0) and s["rmse"] == pytest.approx(1.0)
    assert s["correlation"] == pytest.approx(1.0) and s["n"] == 3
    with pytest.raises(ValueError, match="equal non-empty"):
        summarise_errors(np.ones(2), np.ones(3))


def test_critic_accuracy_runs_on_a_model_and_from_the_command_line(tmp_path):
    model = DSACH("MlpPolicy", "multilane-v0", policy_kwargs={"net_arch": [16, 16]}, buffer_size=100, seed=0)
    result = critic_accuracy(model, [10_000_000, 10_000_001], min_horizon=5, max_steps=40, gradients=True)
    assert result["reward"]["n"] > 0 and result["cost"]["n"] == result["reward"]["n"]
    assert {e["end"] for e in result["episodes"]} <= {"terminated", "arrival", "time-out"}
    assert all(e["steps"] <= 40 for e in result["episodes"])
    assert result["gradients"]["norm_r"] > 0 and -1 <= result["gradients"]["cosine"] <= 1
    model.save(tmp_path / "m.zip")
    out = tmp_path / "acc.json"
    argv = ["critic-accuracy", str(tmp_path / "m.zip"), "--episodes", "1", "--max-steps", "30", "--min-horizon", "5",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert json.loads(out.read_text())["cost"]["n"] >= 1


def test_gradient_balance_matches_the_actor_step_quantities():
    import torch as th

    from sb3_dsach.dsach.harmonic import solve_harmonic
    from sb3_dsach.workflow.gradient_balance import gradient_balance

    model = DSACH("MlpPolicy", "multilane-v0", policy_kwargs={"net_arch": [16, 16]}, buffer_size=100, seed=0)
    obs = np.random.default_rng(0).standard_normal((40, 93)).astype(np.float32)
    th.manual_seed(5)  # the actor gradients use sampled actions, as in training
    out = gradient_balance(model, obs, batch_size=40)
    th.manual_seed(5)
    g_r, g_c, _, _ = model.actor_gradients(th.as_tensor(obs), th.exp(model.log_ent_coef.detach()))
    sol = solve_harmonic(g_r, g_c, lam=1.0, rho=0.9)
    assert out["batches"] == 1
    assert out["norm_r"] == pytest.approx(float(g_r.norm()), rel=1e-4)
    assert out["norm_c"] == pytest.approx(float(g_c.norm()), rel=1e-4)
    assert out["cosine"] == pytest.approx(sol.cosine, abs=1e-4) and out["w"] == pytest.approx(sol.w, abs=1e-4)
    # the harmonic direction never makes the worse objective's first-order change negative when one exists
    assert max(out["decrease_r"], out["decrease_c"]) > 0
    with pytest.raises(ValueError, match="non-empty"):
        gradient_balance(model, np.zeros((0, 93)))
    with pytest.raises(ValueError, match="NaN"):
        gradient_balance(model, np.full((4, 93), np.nan, dtype=np.float32))
    with pytest.raises(TypeError, match="cost critics"):
        from sb3_dsach import DSAC

        gradient_balance(DSAC("MlpPolicy", "multilane-v0", buffer_size=100), obs)


def test_cost_values_are_reported_in_env_units():
    """A DSACH whose cost critics learn c / c_max is scored in the env's cost units."""
    import gymnasium as gym

    from sb3_dsach import DSACH
    from sb3_dsach.workflow.critic_accuracy import _values

    env = gym.make("multilane-v0")
    model = DSACH("MlpPolicy", env, policy_kwargs={"net_arch": [16]}, seed=0)
    obs, _ = env.reset(seed=0)
    action = np.zeros(2, dtype=np.float32)
    model.cost_scale = 0.0
    _, raw = _values(model, obs, action)
    model.cost_scale = 400.0  # the largest cost collected: an out-of-area penalty
    _, scaled = _values(model, obs, action)
    assert model.normalize_cost and scaled == pytest.approx(400.0 * raw, rel=1e-6)
