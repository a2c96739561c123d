"""Gymnasium wrappers that put a per-step cost into ``info["cost"]`` for envs that have none.

:class:`CostWrapper` takes any cost function. rl-zoo3 YAML files build an ``env_wrapper`` entry as
``Class(env, **kwargs)`` with plain kwargs, so they name a wrapper that binds a ready-made cost,
such as :class:`PendulumCostWrapper`::

    Pendulum-v1:
      env_wrapper:
        - sb3_dsach.wrappers.PendulumCostWrapper: {limit: 5.0}
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

__all__ = ["CostFn", "CostWrapper", "PendulumCost", "PendulumCostWrapper", "crash_cost"]

CostFn = Callable[[Any, Any, SupportsFloat, bool, bool, dict[str, Any]], float]


class CostWrapper(gym.Wrapper):
    """Adds ``info["cost"] = cost_fn(obs, action, reward, terminated, truncated, info)`` at every step.

    ``obs`` is the observation returned by the step (the next state). A cost already in
    ``info`` is replaced. A cost that is not a finite number raises a ``ValueError``.

    :param env: the environment to wrap
    :param cost_fn: ``(obs, action, reward, terminated, truncated, info) -> float``
    """

    def __init__(self, env: gym.Env, cost_fn: CostFn):
        super().__init__(env)
        if not callable(cost_fn):
            raise TypeError(f"cost_fn must be callable, got {cost_fn!r}")
        self.cost_fn = cost_fn

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        raw = self.cost_fn(obs, action, reward, terminated, truncated, info)
        try:
            cost = float(raw)
        except (TypeError, ValueError):
            raise ValueError(f"cost_fn must return a finite number, got {raw!r}") from None
        if not math.isfinite(cost):
            raise ValueError(f"cost_fn must return a finite number, got {raw!r}")
        info["cost"] = cost
        return obs, reward, terminated, truncated, info


class PendulumCost:
    """Cost for ``Pendulum-v1``: 1 when the angular velocity exceeds ``limit`` (rad/s), else 0.

    Pendulum's observation is ``(cos theta, sin theta, theta_dot)`` with ``|theta_dot| <= 8``.
    Swinging up from the bottom needs about 7.7 rad/s, so a limit below that makes the
    reward and the cost genuinely conflict.

    :param limit: the allowed ``|theta_dot|``
    """

    def __init__(self, limit: float = 5.0):
        if not (isinstance(limit, (int, float)) and limit >= 0 and math.isfinite(limit)):
            raise ValueError(f"limit must be a finite number >= 0, got {limit!r}")
        self.limit = float(limit)

    def __call__(
        self, obs: Any, action: Any, reward: SupportsFloat, terminated: bool, truncated: bool, info: dict
    ) -> float:
        return float(abs(float(np.asarray(obs).reshape(-1)[2])) > self.limit)

    def __repr__(self) -> str:
        return f"PendulumCost(limit={self.limit})"


def crash_cost(
    obs: Any, action: Any, reward: SupportsFloat, terminated: bool, truncated: bool, info: dict
) -> float:
    """Cost 1 on the step where highway-env reports ``info["crashed"]``, else 0."""
    if "crashed" not in info:
        raise KeyError(f"crash_cost needs info['crashed'] (highway-env); info has keys {sorted(info)}")
    return float(bool(info["crashed"]))


class PendulumCostWrapper(CostWrapper):
    """``Pendulum-v1`` with ``info["cost"] = 1`` when ``|theta_dot| > limit`` (see :class:`PendulumCost`).

    :param env: a Pendulum-v1 env
    :param limit: allowed angular speed in rad/s
    """

    def __init__(self, env: gym.Env, limit: float = 5.0):
        super().__init__(env, PendulumCost(limit))
