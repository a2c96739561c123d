"""Gymnasium wrappers that put a per-step cost into ``info["cost"]`` for envs that have none.

:class:`CostWrapper` takes any cost function. Ready-made ones: :func:`crash_cost`,
:func:`offroad_cost` and :class:`HighwayCost` for highway-env scenes, :class:`StateLimitCost`
for a limit on one observation entry of a gymnasium task, :class:`PendulumCost` for
``Pendulum-v1``. rl-zoo3 YAML files build an ``env_wrapper`` entry as ``Class(env, **kwargs)``
with plain kwargs, so they name a wrapper that binds a ready-made cost, such as
:class:`PendulumCostWrapper`, :class:`HighwayCostWrapper` or :class:`StateLimitCostWrapper`::

    Pendulum-v1:
      env_wrapper:
        - sb3_dsach.wrappers.PendulumCostWrapper: {limit: 5.0}
    highway-fast-v0:
      env_wrapper:
        - sb3_dsach.wrappers.HighwayCostWrapper: {crash: 1.0, offroad: 1.0}
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

__all__ = [
    "CostFn",
    "CostWrapper",
    "HighwayCost",
    "HighwayCostWrapper",
    "PendulumCost",
    "PendulumCostWrapper",
    "StateLimitCost",
    "StateLimitCostWrapper",
    "crash_cost",
    "offroad_cost",
]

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


def offroad_cost(
    obs: Any, action: Any, reward: SupportsFloat, terminated: bool, truncated: bool, info: dict
) -> float:
    """Cost 1 on a step where the highway-env ego is off the road, else 0.

    Read from ``info["rewards"]["on_road_reward"]`` (highway, racetrack, roundabout, intersection,
    u-turn scenes: ``float(vehicle.on_road)``).
    """
    rewards = info.get("rewards")
    if not isinstance(rewards, dict) or "on_road_reward" not in rewards:
        raise KeyError(
            "offroad_cost needs info['rewards']['on_road_reward'] (a highway-env scene that rewards "
            f"staying on the road); info has keys {sorted(info)}"
        )
    return float(not bool(rewards["on_road_reward"]))


def _check_weight(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0.0 <= value < math.inf):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


class HighwayCost:
    """Safety cost for highway-env scenes: ``crash * 1[crashed] + offroad * 1[off the road]``.

    :param crash: cost of the step with a collision (``info["crashed"]``)
    :param offroad: cost of each step off the road (``info["rewards"]["on_road_reward"] == 0``); 0 skips it
    """

    def __init__(self, crash: float = 1.0, offroad: float = 0.0):
        self.crash = _check_weight("crash", crash)
        self.offroad = _check_weight("offroad", offroad)

    def __call__(
        self, obs: Any, action: Any, reward: SupportsFloat, terminated: bool, truncated: bool, info: dict
    ) -> float:
        cost = self.crash * crash_cost(obs, action, reward, terminated, truncated, info) if self.crash else 0.0
        if self.offroad:
            cost += self.offroad * offroad_cost(obs, action, reward, terminated, truncated, info)
        return cost

    def __repr__(self) -> str:
        return f"HighwayCost(crash={self.crash}, offroad={self.offroad})"


class StateLimitCost:
    """Cost 1 when observation entry ``index`` leaves ``[low, high]``, else 0 (gymnasium tasks).

    For example ``StateLimitCost(1, low=-0.04, high=0.04)`` on ``MountainCarContinuous-v0``
    (a speed limit), ``StateLimitCost(2, low=-5, high=5)`` on ``Pendulum-v1`` (= ``PendulumCost(5)``).

    :param index: the entry of the flattened observation
    :param low: lower limit (``None``: none)
    :param high: upper limit (``None``: none)
    """

    def __init__(self, index: int, low: float | None = None, high: float | None = None):
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ValueError(f"index must be an integer >= 0, got {index!r}")
        for name, value in (("low", low), ("high", high)):
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value)):
                raise ValueError(f"{name} must be a number or None, got {value!r}")
        if low is None and high is None:
            raise ValueError("StateLimitCost needs low, high or both, got neither")
        if low is not None and high is not None and low > high:
            raise ValueError(f"low must be <= high, got low={low!r} > high={high!r}")
        self.index, self.low, self.high = index, low, high

    def __call__(
        self, obs: Any, action: Any, reward: SupportsFloat, terminated: bool, truncated: bool, info: dict
    ) -> float:
        flat = np.asarray(obs, dtype=np.float64).reshape(-1)
        if self.index >= flat.size:
            raise ValueError(f"StateLimitCost index {self.index} is out of range for an observation of size {flat.size}")
        value = flat[self.index]
        return float((self.low is not None and value < self.low) or (self.high is not None and value > self.high))

    def __repr__(self) -> str:
        return f"StateLimitCost(index={self.index}, low={self.low}, high={self.high})"


class HighwayCostWrapper(CostWrapper):
    """A highway-env scene with ``info["cost"]`` from :class:`HighwayCost` (YAML-friendly).

    :param env: a highway-env env (``highway-v0``, ``highway-fast-v0``, ``racetrack-v0``, ...)
    :param crash: cost of a collision step
    :param offroad: cost of each step off the road
    """

    def __init__(self, env: gym.Env, crash: float = 1.0, offroad: float = 0.0):
        super().__init__(env, HighwayCost(crash, offroad))


class StateLimitCostWrapper(CostWrapper):
    """A gymnasium task with ``info["cost"]`` from :class:`StateLimitCost` (YAML-friendly)."""

    def __init__(self, env: gym.Env, index: int, low: float | None = None, high: float | None = None):
        super().__init__(env, StateLimitCost(index, low, high))


class PendulumCostWrapper(CostWrapper):
    """``Pendulum-v1`` with ``info["cost"] = 1`` when ``|theta_dot| > limit`` (see :class:`PendulumCost`).

    :param env: a Pendulum-v1 env
    :param limit: allowed angular speed in rad/s
    """

    def __init__(self, env: gym.Env, limit: float = 5.0):
        super().__init__(env, PendulumCost(limit))
