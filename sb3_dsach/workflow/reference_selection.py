"""Reference selection by the learned critics: the paper's "action preferences".

At evaluation the agent chooses among the candidate references of ``multilane-v0``
(change to the left lane, keep the lane, change to the right lane). For each
candidate k the env gives the observation o_k the policy would see if that lane
were the reference (``env.unwrapped.candidate_observations()``). The preference of
k is the value of acting on it with the deterministic policy:

    a_k     = pi(o_k)                                  (deterministic action)
    value_k = Q_r(o_k, a_k) - lambda * Q_c(o_k, a_k)  (Q_c only for cost-aware agents)

Q_r is the reward critic (min over the twins), Q_c the cost critic (max over the
twins) and lambda the *selection cost weight* (``selection_cost_weight``; by default
:func:`default_selection_cost_weight`: DSAC-H's harmonic lambda ``cost_weight``, 1.0 in the
paper). Every ``period`` steps the agent switches to the best candidate, but only if
it beats the current one by a hysteresis margin, so that it does not dither between
two lanes of almost equal value.

The decision rule (:func:`choose_reference`) and the display scaling
(:func:`normalise_preferences`) are pure functions; :class:`ReferenceSelector` holds
the little state (step counter, last values) and talks to the model and the env.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

CANDIDATES = ("left", "keep", "right")

__all__ = [
    "CANDIDATES",
    "ReferenceSelector",
    "choose_reference",
    "critic_values",
    "default_selection_cost_weight",
    "normalise_preferences",
    "preference_values",
]


def _check_values(values: dict[str, float | None]) -> None:
    unknown = set(values) - set(CANDIDATES)
    if unknown:
        raise ValueError(
            f"unknown reference candidate(s) {sorted(unknown)}; expected a subset of {CANDIDATES}"
        )
    for key, value in values.items():
        if value is not None and not math.isfinite(value):
            raise ValueError(f"preference value of {key!r} is {value!r}; values must be finite or None")


def choose_reference(current: str, values: dict[str, float | None], hysteresis: float) -> str:
    """Pick the reference to follow next.

    :param current: the candidate currently followed ("left", "keep" or "right",
        relative to the ego's lane; after a finished lane change it is "keep").
    :param values: preference value per candidate; ``None`` for a lane that does not exist.
    :param hysteresis: relative margin >= 0. The best candidate replaces the current
        one only if ``value_best > value_current + hysteresis * max(|value_current|, 1)``.
        Ties between non-current candidates go to the first in (keep, left, right).
    :return: the chosen candidate (``current`` when it stays best or the margin is not met).
    """
    if current not in CANDIDATES:
        raise ValueError(f"current reference {current!r} is not one of {CANDIDATES}")
    if not hysteresis >= 0.0 or not math.isfinite(hysteresis):
        raise ValueError(f"hysteresis must be a finite number >= 0, got {hysteresis!r}")
    _check_values(values)
    valid = {k: v for k, v in values.items() if v is not None}
    if not valid:
        raise ValueError("no valid reference candidate: every value is None")
    # "keep" first so that equal values never trigger a lane change.
    order = ("keep", "left", "right")
    best = max((k for k in order if k in valid), key=lambda k: valid[k])
    if current not in valid:
        return best
    if best == current:
        return current
    margin = hysteresis * max(abs(valid[current]), 1.0)
    return best if valid[best] > valid[current] + margin else current


def normalise_preferences(values: dict[str, float | None]) -> dict[str, float]:
    """Scale preference values to [0, 1] for the bars drawn on rendered frames.

    The best valid candidate gets 1, the worst 0 (min-max over the valid ones); with a
    single valid candidate, or all equal, every valid candidate gets 1. A missing lane
    (``None``) gets 0. All three keys are always present.
    """
    _check_values(values)
    valid = {k: float(v) for k, v in values.items() if v is not None}
    out = {k: 0.0 for k in CANDIDATES}
    if not valid:
        return out
    low, high = min(valid.values()), max(valid.values())
    for key, value in valid.items():
        out[key] = 1.0 if high - low <= 1e-12 * max(1.0, abs(high)) else (value - low) / (high - low)
    return out


def default_selection_cost_weight(model: Any) -> float:
    """lambda of the lane ranking ``Q_r - lambda Q_c`` when none is given: the weight the agent
    was trained with, i.e. DSAC-H's harmonic lambda ``cost_weight``, DSACLag's current multiplier
    lambda_L (its actor minimises ``alpha log pi - Q_r + lambda_L Q_c``), else 1.0."""
    lagrangian = getattr(model, "lagrangian", None)
    if lagrangian is not None and hasattr(lagrangian, "value"):
        return float(lagrangian.value)
    return float(getattr(model, "cost_weight", 1.0))


#: the 0.1 name of :func:`default_selection_cost_weight`
default_cost_weight = default_selection_cost_weight


def critic_values(
    model: Any, observations: np.ndarray, selection_cost_weight: float | None = None
) -> np.ndarray:
    """value = Q_r(o, pi(o)) - lambda Q_c(o, pi(o)) for a batch of raw observations.

    Works with DSAC-H / DSACLag (``policy.reward_value`` and ``policy.cost_value``),
    DSAC (``policy.reward_value`` only) and SB3's SAC (``policy.critic``: min over the
    twin Q-networks). ``selection_cost_weight`` (lambda) defaults to
    :func:`default_selection_cost_weight`.
    Returns a float64 array of shape (n,).
    """
    import torch

    policy = model.policy
    obs_tensor, _ = policy.obs_to_tensor(np.asarray(observations, dtype=np.float32))
    with torch.no_grad():
        actions = policy._predict(obs_tensor, deterministic=True)  # in the policy's [-1, 1] scale
        if hasattr(policy, "reward_value"):
            q_r = policy.reward_value(obs_tensor, actions)
        elif hasattr(policy, "critic"):
            q_r = torch.min(torch.cat(policy.critic(obs_tensor, actions), dim=1), dim=1).values
        else:
            raise TypeError(
                f"{type(model).__name__} has neither policy.reward_value nor policy.critic: "
                "cannot compute preference values (use --no-reference-selection)"
            )
        value = q_r.reshape(-1).double()
        if hasattr(policy, "cost_value"):
            lam = selection_cost_weight
            if lam is None:
                lam = default_selection_cost_weight(model)
            value = value - lam * policy.cost_value(obs_tensor, actions).reshape(-1).double()
    out = value.cpu().numpy()
    if not np.all(np.isfinite(out)):
        raise FloatingPointError(f"critic returned non-finite preference values {out.tolist()}")
    return out


def preference_values(
    model: Any, candidates: dict[str, np.ndarray | None], selection_cost_weight: float | None = None
) -> dict[str, float | None]:
    """Preference value per candidate observation (``None`` stays ``None``); one batched critic call."""
    keys = [k for k in CANDIDATES if candidates.get(k) is not None]
    values: dict[str, float | None] = {k: None for k in CANDIDATES}
    if keys:
        batch = np.stack([np.asarray(candidates[k], dtype=np.float32) for k in keys])
        for key, value in zip(keys, critic_values(model, batch, selection_cost_weight)):
            values[key] = float(value)
    return values


class ReferenceSelector:
    """Chooses the reference every ``period`` steps from the model's critics.

    :param model: an SB3 model (DSACH, DSAC, DSACLag or SAC).
    :param period: decision period in env steps (10 = 1 s at 10 Hz); >= 1.
    :param hysteresis: relative switching margin, see :func:`choose_reference`.
    :param selection_cost_weight: lambda in ``Q_r - lambda Q_c``; default:
        :func:`default_selection_cost_weight` (DSAC-H's ``cost_weight``).
    """

    def __init__(
        self,
        model: Any,
        period: int = 10,
        hysteresis: float = 0.01,
        selection_cost_weight: float | None = None,
    ) -> None:
        if int(period) != period or period < 1:
            raise ValueError(f"period must be an integer >= 1, got {period!r}")
        if not hysteresis >= 0.0:
            raise ValueError(f"hysteresis must be >= 0, got {hysteresis!r}")
        self.model = model
        self.period = int(period)
        self.hysteresis = float(hysteresis)
        self.selection_cost_weight = selection_cost_weight
        self.reset()

    def reset(self) -> None:
        """Forget the step counter and the last values (call at episode start)."""
        self.step_count = 0
        self.values: dict[str, float | None] = {k: None for k in CANDIDATES}

    def maybe_select(self, env: Any, obs: np.ndarray, current: str) -> np.ndarray:
        """Every ``period`` calls: evaluate the candidates, switch the env's reference if
        the rule says so, and show the normalised preferences. Returns the observation to
        act on (the chosen candidate's observation when the reference changed)."""
        decide = self.step_count % self.period == 0
        self.step_count += 1
        if not decide:
            return obs
        base = env.unwrapped
        candidates = base.candidate_observations()
        self.values = preference_values(self.model, candidates, self.selection_cost_weight)
        choice = choose_reference(current, self.values, self.hysteresis)
        if choice != current:
            base.set_reference(choice)
            obs = np.asarray(candidates[choice], dtype=np.float32)
        base.set_action_preferences(normalise_preferences(self.values))
        return obs
