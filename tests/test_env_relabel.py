"""c_safe_gap from stored observations (sb3_dsach.envs.relabel) against the env's own cost."""

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.relabel import relabel_safe_gap, safe_gap_cost_from_observations
from sb3_dsach.replay import CostReplayBuffer

SAFE_GAP = {"cost_weights": {"rho_sg": 5.0}, "traffic_density_scale": 1.5, "duration": 20.0}


def _rollout(steps: int = 400):
    env = gym.make("multilane-v0", config=SAFE_GAP)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=7)
    records = []
    for _ in range(steps):
        action = np.array(
            [abs(rng.uniform(-1.0, 1.0)), rng.uniform(-0.2, 0.2)], dtype=np.float32
        )  # speeding up
        next_obs, _, terminated, truncated, info = env.step(action)
        records.append((obs, action, next_obs, info))
        obs = env.reset()[0] if terminated or truncated else next_obs
    return env, records


def test_safe_gap_cost_from_observations_matches_the_env():
    env, records = _rollout()
    config = env.unwrapped.config
    next_obs = np.stack([r[2] for r in records])
    paid = np.array([r[3]["cost_terms"]["c_safe_gap"] for r in records])
    assert (paid > 0.0).mean() > 0.2  # a driver that speeds up into traffic pays the term often
    from_obs = safe_gap_cost_from_observations(next_obs, config)
    # the slots are a subset of the vehicles the env scores: never more, and the same wherever the
    # worst vehicle has a slot (in this dense traffic a vehicle beyond d_front, or a crossing one,
    # sometimes loses its slot to nearer neighbours)
    assert (from_obs <= paid + 1e-4).all()
    same = np.abs(from_obs - paid) <= 1e-4
    assert same.mean() >= 0.9 and (same & (paid > 0.0)).sum() >= 0.8 * (paid > 0.0).sum()
    with pytest.raises(ValueError, match=r"93 \(or 98\) entries"):
        safe_gap_cost_from_observations(next_obs[:, :90], config)


def test_relabel_safe_gap_adds_the_term_to_the_stored_costs():
    env, records = _rollout(120)
    config = env.unwrapped.config
    buffer = CostReplayBuffer(200, env.observation_space, env.action_space, device="cpu")
    for obs, action, next_obs, info in records:
        info = {
            **info,
            "cost": info["cost"] - info["cost_terms"]["c_safe_gap"],
        }  # as stored by a run without it
        buffer.add(obs[None], next_obs[None], action[None], np.zeros(1), np.zeros(1), [info])
    stored = buffer.costs[: len(records), 0].copy()
    added = relabel_safe_gap(buffer, config)
    from_obs = safe_gap_cost_from_observations(np.stack([r[2] for r in records]), config)
    np.testing.assert_allclose(buffer.costs[: len(records), 0], stored + from_obs, atol=1e-4)
    np.testing.assert_allclose(added[: len(records), 0], from_obs, atol=1e-6)
    assert (added[: len(records), 0] > 0).any()
    assert (
        not buffer.costs[len(records) :].any() and not added[len(records) :].any()
    )  # unused rows stay empty
    off = {**config, "cost_weights": {**config["cost_weights"], "rho_sg": 0.0}}
    with pytest.raises(ValueError, match="rho_sg"):
        relabel_safe_gap(buffer, off)
