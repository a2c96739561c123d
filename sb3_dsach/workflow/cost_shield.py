"""A cost shield for deployment: the learned cost critic vetoes the policy's action (beyond the paper).

At every step the deterministic policy proposes ``a = pi(o)``. If the cost critic expects
more than the budget, ``Q_c(o, a) > d``, the shield looks at the candidates ``a`` with its
longitudinal component ``a[0]`` replaced by each value of a grid (steering kept):

* among the candidates within the budget, it takes the one the reward critic likes best
  (max ``Q_r``), the policy's own action counting as a candidate;
* if none is within the budget, the one of least ``Q_c``.

This is the critic-based action filter of safe RL (a "recovery" choice when the safety
critic is over its threshold, as in Recovery RL, Thananjeyan et al. 2021), with DSAC-H's own
cost critic. The decision (:func:`shield_choice`) is a pure function; :class:`CostShield`
wraps a model so that evaluation, the reference selection and video see it as the model.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch as th

__all__ = ["DEFAULT_GRID", "CostShield", "shield_choice"]

#: the longitudinal actions a[0] the shield may put in place of the policy's
DEFAULT_GRID = (-1.0, -0.5, 0.0, 0.5, 1.0)


def shield_choice(q_r: np.ndarray, q_c: np.ndarray, threshold: float) -> np.ndarray:
    """Which candidate each state takes: index 0 (the policy's action) while ``q_c[:, 0] <= threshold``.

    :param q_r: reward values ``(batch, k)``, column 0 the policy's action
    :param q_c: cost values ``(batch, k)``, same layout
    :param threshold: the budget on ``Q_c``
    :return: ``(batch,)`` candidate indices
    """
    q_r, q_c = np.asarray(q_r, dtype=np.float64), np.asarray(q_c, dtype=np.float64)
    if q_r.shape != q_c.shape or q_r.ndim != 2 or q_r.shape[1] < 1:
        raise ValueError(f"q_r {q_r.shape} and q_c {q_c.shape} must be the same (batch, k) shape, k >= 1")
    inside = q_c <= threshold
    best_inside = np.argmax(np.where(inside, q_r, -np.inf), axis=1)
    least_cost = np.argmin(q_c, axis=1)
    choice = np.where(inside.any(axis=1), best_inside, least_cost)
    return np.where(inside[:, 0], 0, choice)


class CostShield:
    """A model whose ``predict`` is shielded by its cost critic; everything else is the model's.

    :param model: a DSACH or DSACLag (a policy with ``reward_value`` and ``cost_value``)
    :param budget: the budget ``d`` in units of the largest per-step cost the model was trained
        with (``cost_scale``, as DSACH's ``cost_budget``; the critic's own units for a model
        without a ``cost_scale``, e.g. DSACLag); >= 0
    :param grid: the longitudinal actions ``a[0]`` (policy scale, in [-1, 1]) to choose from
    """

    def __init__(self, model: Any, budget: float, grid: tuple[float, ...] = DEFAULT_GRID) -> None:
        policy = getattr(model, "policy", None)
        if policy is None or not hasattr(policy, "cost_q") or not hasattr(policy, "reward_q"):
            raise ValueError(
                f"the cost shield needs a model with reward and cost critics (DSACH, DSACLag), got {type(model).__name__}"
            )
        if isinstance(budget, bool) or not isinstance(budget, (int, float)) or not (0.0 <= budget < math.inf):
            raise ValueError(f"cost shield budget must be a finite number >= 0, got {budget!r}")
        grid_arr = np.asarray(grid, dtype=np.float32).reshape(-1)
        if grid_arr.size == 0 or not np.all(np.abs(grid_arr) <= 1.0):
            raise ValueError(f"cost shield grid must be values in [-1, 1], got {list(grid)!r}")
        self.model = model
        self.budget = float(budget)
        self.grid = grid_arr
        scale = float(getattr(model, "cost_scale", 0.0) or 0.0)
        unit = model.cost_value_unit() if hasattr(model, "cost_value_unit") else 1.0
        #: the budget on the critic's ``Q_c`` (critic units)
        self.threshold = self.budget * (scale if scale > 0.0 else 1.0) / unit
        #: steps seen and steps where the shield replaced the policy's action
        self.steps = 0
        self.interventions = 0
        #: whether the last single-state call replaced the policy's action (evaluation logs it)
        self.last_shielded = False

    def __getattr__(self, name: str) -> Any:
        return (
            getattr(self.__dict__["model"], name)
            if "model" in self.__dict__
            else super().__getattribute__(name)
        )

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ):
        actions, state = self.model.predict(observation, state, episode_start, deterministic)
        return self.filter(observation, actions), state

    def filter(self, observation: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The shielded actions (env scale) for raw observations and the policy's actions."""
        policy = self.model.policy
        single = np.asarray(actions).ndim == 1
        acts = np.asarray(actions, dtype=np.float32).reshape(1 if single else len(actions), -1)
        obs_tensor, _ = policy.obs_to_tensor(observation)
        n, k = acts.shape[0], 1 + self.grid.size
        scaled = policy.scale_action(acts)
        cand = np.repeat(scaled[:, None, :], k, axis=1)
        cand[:, 1:, 0] = self.grid
        with th.no_grad():
            if isinstance(obs_tensor, dict):  # Dict observations (MultiInputPolicy)
                o = {key: value.repeat_interleave(k, dim=0) for key, value in obs_tensor.items()}
            else:
                o = obs_tensor.repeat_interleave(k, dim=0)
            a = th.as_tensor(cand.reshape(n * k, -1), device=policy.device)
            mean, _ = policy.critic(o, a)  # every twin, reward and cost, in one forward
            q_r = policy.reward_q(mean).reshape(n, k).cpu().numpy()
            q_c = policy.cost_q(mean).reshape(n, k).cpu().numpy()
        pick = shield_choice(q_r, q_c, self.threshold)
        chosen = policy.unscale_action(cand[np.arange(n), pick]).astype(acts.dtype)
        self.steps += n
        self.interventions += int(np.count_nonzero(pick))
        self.last_shielded = bool(pick[0] != 0) if single else False
        return chosen[0] if single else chosen
