"""Cost wrappers in the form rl-zoo3 YAML files can name (``env_wrapper: module.Class``).

rl-zoo3 builds an ``env_wrapper`` entry as ``Class(env, **kwargs)`` with kwargs from YAML, so
a wrapper that needs a cost *function* (``sb3_dsach.wrappers.CostWrapper(env, cost_fn)``)
cannot be named there directly. These classes bind the ready-made costs of
:mod:`sb3_dsach.wrappers` to plain, YAML-friendly arguments::

    Pendulum-v1:
      env_wrapper:
        - sb3_dsach.config_wrappers.PendulumCostWrapper: {limit: 5.0}
"""

from __future__ import annotations

import gymnasium as gym

from sb3_dsach.wrappers import CostWrapper, PendulumCost

__all__ = ["PendulumCostWrapper"]


class PendulumCostWrapper(CostWrapper):
    """``Pendulum-v1`` with ``info["cost"] = 1`` when ``|theta_dot| > limit`` (see :class:`PendulumCost`).

    :param env: a Pendulum-v1 env
    :param limit: allowed angular speed in rad/s
    """

    def __init__(self, env: gym.Env, limit: float = 5.0):
        super().__init__(env, PendulumCost(limit))
