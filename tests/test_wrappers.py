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
