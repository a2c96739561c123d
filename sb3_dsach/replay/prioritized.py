"""Hierarchical prioritized experience replay (the paper's "Training Settings").

Every transition carries an event type, read from ``info["event"]``: ``"normal"``,
``"braking"``, ``"collision"`` or ``"out_of_area"`` (multilane-v0 sets it). Sampling
is two-level:

1. an event type ``k`` with probability ``P(k) ∝ n_k^kappa * pbar_k``, where ``n_k`` is the
   number of stored transitions of that type and ``pbar_k`` their mean priority;
2. a transition ``i`` of that type with probability ``P(i | k) = p_i / S_k`` (``S_k`` the
   type's priority sum).

The priority of a transition is ``p_i = (pri_i + eps)^alpha``. The indicator ``pri`` is the
reward critic's TD error ``delta = Q_r,mean - Q_r,target``, refreshed after every update of the
transitions just sampled; new transitions enter with the largest priority seen so far.
``priority_indicator="abs_td"`` with ``alpha = 0.6`` (the defaults) is ``|delta|^0.6``, the
prioritized replay of Schaul et al. and of GOPS's DSAC-T buffer.
``priority_indicator="squared_td"`` with ``alpha = 1`` is the paper's wording taken literally
(``pri = delta^2``, sampling weight proportional to it), the behaviour of sb3_dsach <= 0.3 and
of ``zoo_configs/dsach.yml``: it draws terminal transitions, whose TD errors are the largest,
orders of magnitude above their share (docs/results.md).

``kappa`` (``type_share_exponent``) is the mixing rule the paper leaves open. With
``kappa = 1`` the rule collapses to flat proportional PER (``P(k) = S_k / S``); with
``kappa < 1`` small types get more than their share: at ``kappa = 0.5`` (sb3_dsach <= 0.3) a
type that is 0.1 % of the buffer with average priority is drawn about 30x more often than its
share, at ``kappa = 0.9`` (default) about 2x. ``kappa = 0`` weights the types by mean priority
only. On the buffer of a DSAC-H run at 1e6 steps (docs/algorithm.md) collisions, 0.43 % of it,
filled 81x their share of the batches with ``delta^2, alpha 1, kappa 0.5``, and 3.6x with the
defaults ``|delta|^0.6, kappa 0.9``.

Importance-sampling weights ``w_i = (N P(i))^(-beta) / max_batch w`` correct the bias
(``P(i) = P(k) P(i | k)``, ``N`` transitions stored); the algorithms multiply the
per-sample critic losses by them, and (``actor_importance_weights=True``, their default) the
actor's per-state terms. ``beta`` rises linearly from ``importance_exponent`` to
``importance_exponent_final`` (default 1, full correction at the end of training) as the
algorithm reports its progress (:meth:`HierarchicalPrioritizedReplayBuffer.set_training_progress`);
``importance_exponent_final=None`` keeps it fixed.

One sum tree per event type over the buffer's slots makes every batched sample and
priority update ``O(batch log n)``; nothing scans the buffer.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecNormalize

from sb3_dsach.replay.cost_buffers import CostReplayBuffer
from sb3_dsach.replay.sum_tree import SumTree

__all__ = ["EVENT_TYPES", "HierarchicalPrioritizedReplayBuffer", "PrioritizedReplayBufferSamples"]

EVENT_TYPES = ("normal", "braking", "collision", "out_of_area")
PRIORITY_INDICATORS = ("abs_td", "squared_td")


class PrioritizedReplayBufferSamples(NamedTuple):
    """A cost-aware batch plus importance weights ``(batch, 1)`` and the sampled slots."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    costs: th.Tensor
    weights: th.Tensor
    indices: np.ndarray
    discounts: th.Tensor | None = None


class HierarchicalPrioritizedReplayBuffer(CostReplayBuffer):
    """Cost replay buffer with two-level (event type, then TD-error priority) sampling.

    The first arguments are those of SB3's ``ReplayBuffer``. Select it with
    ``replay_buffer_class=HierarchicalPrioritizedReplayBuffer`` (or ``prioritized_replay=True``
    in the zoo configs) for DSAC, DSACH and DSACLag.

    :param priority_exponent: ``alpha`` in ``p = (pri + eps)^alpha``
    :param type_share_exponent: ``kappa`` in ``P(k) ∝ n_k^kappa pbar_k`` (see module docstring)
    :param importance_exponent: ``beta`` of the importance-sampling weights at the start of
        training (0: no correction)
    :param priority_indicator: ``pri``: ``"abs_td"`` (``|delta|``) or ``"squared_td"`` (``delta^2``)
    :param importance_exponent_final: ``beta`` at the end of training, reached linearly with
        :meth:`set_training_progress` (``None``: ``beta`` stays ``importance_exponent``)
    :param priority_eps: ``eps``, keeps every transition's probability positive
    :param default_event: event type for infos without ``"event"``; ``None`` (default) makes a
        missing ``info["event"]`` an error
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        priority_exponent: float = 0.6,
        type_share_exponent: float = 0.9,
        importance_exponent: float = 0.4,
        priority_eps: float = 1e-6,
        default_event: str | None = None,
        priority_indicator: str = "abs_td",
        importance_exponent_final: float | None = 1.0,
    ):
        if optimize_memory_usage:
            raise ValueError("HierarchicalPrioritizedReplayBuffer does not support optimize_memory_usage=True")
        for name, value, low, high in (
            ("priority_exponent", priority_exponent, 0.0, np.inf),
            ("type_share_exponent", type_share_exponent, 0.0, 1.0),
            ("importance_exponent", importance_exponent, 0.0, 1.0),
        ):
            if not (np.isfinite(value) and low <= value <= high):
                raise ValueError(f"{name} must lie in [{low}, {high}], got {value!r}")
        if importance_exponent_final is not None and not (
            np.isfinite(importance_exponent_final) and 0.0 <= importance_exponent_final <= 1.0
        ):
            raise ValueError(f"importance_exponent_final must lie in [0, 1] or be None, got {importance_exponent_final!r}")
        if priority_indicator not in PRIORITY_INDICATORS:
            raise ValueError(f"priority_indicator must be one of {PRIORITY_INDICATORS}, got {priority_indicator!r}")
        if not (np.isfinite(priority_eps) and priority_eps > 0):
            raise ValueError(f"priority_eps must be finite and > 0, got {priority_eps!r}")
        if default_event is not None and default_event not in EVENT_TYPES:
            raise ValueError(f"default_event must be one of {EVENT_TYPES} or None, got {default_event!r}")
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=False,
            handle_timeout_termination=handle_timeout_termination,
        )
        self.priority_exponent = float(priority_exponent)
        self.type_share_exponent = float(type_share_exponent)
        self.importance_exponent = float(importance_exponent)
        self.importance_exponent_initial = float(importance_exponent)
        self.importance_exponent_final = None if importance_exponent_final is None else float(importance_exponent_final)
        self.priority_indicator = priority_indicator
        self.priority_eps = float(priority_eps)
        self.default_event = default_event
        n_slots = self.buffer_size * self.n_envs
        self.trees = [SumTree(n_slots) for _ in EVENT_TYPES]
        self.event_types = np.zeros((self.buffer_size, self.n_envs), dtype=np.int8)
        self.type_counts = np.zeros(len(EVENT_TYPES), dtype=np.int64)
        self.max_priority = 1.0

    def __setstate__(self, state: dict[str, Any]) -> None:
        # buffers pickled by sb3_dsach <= 0.3 (checkpoints) had delta^2 priorities and a fixed beta
        state.setdefault("priority_indicator", "squared_td")
        state.setdefault("importance_exponent_initial", state["importance_exponent"])
        state.setdefault("importance_exponent_final", None)
        self.__dict__.update(state)

    def set_training_progress(self, fraction: float) -> None:
        """``beta`` for the fraction of training done (0 to 1): linear from the initial to the final value."""
        if self.importance_exponent_final is None:
            return
        f = min(max(float(fraction), 0.0), 1.0)
        b0, b1 = self.importance_exponent_initial, self.importance_exponent_final
        self.importance_exponent = b0 + (b1 - b0) * f

    # ---------------------------------------------------------------- storing
    def events_from_infos(self, infos: list[dict[str, Any]]) -> np.ndarray:
        """The event-type index of each env's transition, from ``info["event"]``."""
        events = np.empty(self.n_envs, dtype=np.int8)
        for i, info in enumerate(infos):
            event = info.get("event", self.default_event)
            if event is None:
                raise KeyError(
                    f"env {i} returned an info without 'event' (keys: {sorted(info)}); the hierarchical "
                    f"replay needs one of {EVENT_TYPES} per step, or pass default_event='normal'"
                )
            if event not in EVENT_TYPES:
                raise ValueError(f"info['event'] of env {i} must be one of {EVENT_TYPES}, got {event!r}")
            events[i] = EVENT_TYPES.index(event)
        return events

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        events = self.events_from_infos(infos)  # validate before anything is written
        pos, overwrites = self.pos, self.full
        slots = pos * self.n_envs + np.arange(self.n_envs)
        # the costs are checked here, before any row is written: a refused add leaves the trees as they were
        super().add(obs, next_obs, action, reward, done, infos)
        if overwrites:  # the slots being overwritten leave their type's tree
            old = self.event_types[pos]
            for k in np.unique(old):
                self.trees[k].update(slots[old == k], np.zeros(int(np.sum(old == k))))
            np.subtract.at(self.type_counts, old, 1)
        self.event_types[pos] = events
        for k in np.unique(events):
            mask = events == k
            self.trees[k].update(slots[mask], np.full(int(mask.sum()), self.max_priority))
        np.add.at(self.type_counts, events, 1)

    # --------------------------------------------------------------- sampling
    def type_probabilities(self) -> np.ndarray:
        """``P(k) ∝ n_k^kappa * pbar_k`` over the event types (0 for empty types)."""
        counts = self.type_counts.astype(np.float64)
        sums = np.array([tree.total for tree in self.trees])
        mean_priority = np.divide(sums, counts, out=np.zeros_like(sums), where=counts > 0)
        weights = np.where(counts > 0, counts**self.type_share_exponent * mean_priority, 0.0)
        total = weights.sum()
        if not total > 0:
            raise ValueError("cannot sample from an empty HierarchicalPrioritizedReplayBuffer")
        return weights / total

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> PrioritizedReplayBufferSamples:  # type: ignore[override]
        p_type = self.type_probabilities()
        per_type = np.random.multinomial(batch_size, p_type)
        slots, types, priorities = [], [], []
        for k, n in enumerate(per_type):
            if n > 0:
                drawn = self.trees[k].sample(int(n), np.random)
                slots.append(drawn)
                types.append(np.full(int(n), k))
                priorities.append(self.trees[k][drawn])
        slots, types, priorities = (np.concatenate(parts) for parts in (slots, types, priorities))
        sums = np.array([tree.total for tree in self.trees])
        probabilities = p_type[types] * priorities / sums[types]
        n_stored = int(self.type_counts.sum())
        weights = (n_stored * probabilities) ** (-self.importance_exponent)
        weights /= weights.max()
        batch_inds, env_inds = np.divmod(slots, self.n_envs)
        batch = self._samples_at(batch_inds, env_inds, env)
        return PrioritizedReplayBufferSamples(
            *batch[:6],
            weights=self.to_torch(weights.reshape(-1, 1).astype(np.float32)),
            indices=slots,
            discounts=batch.discounts,
        )

    # -------------------------------------------------------------- priorities
    def update_priorities(self, indices: np.ndarray, td_errors_squared: np.ndarray | th.Tensor) -> None:
        """Refresh the sampled slots' priorities from their squared TD errors ``delta^2`` (>= 0);
        the indicator is ``|delta|`` or ``delta^2`` (``priority_indicator``)."""
        if isinstance(td_errors_squared, th.Tensor):
            td_errors_squared = td_errors_squared.detach().cpu().numpy()
        pri = np.asarray(td_errors_squared, dtype=np.float64).reshape(-1)
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        if pri.shape != indices.shape:
            raise ValueError(f"{indices.size} indices but {pri.size} priorities")
        if not np.all(np.isfinite(pri)) or (pri.size and pri.min() < 0):
            raise ValueError(f"priorities must be finite and >= 0, got min {pri.min() if pri.size else None!r}")
        if self.priority_indicator == "abs_td":
            pri = np.sqrt(pri)
        priorities = (pri + self.priority_eps) ** self.priority_exponent
        types = self.event_types.reshape(-1)[indices]
        for k in np.unique(types):
            mask = types == k
            self.trees[k].update(indices[mask], priorities[mask])
        if priorities.size:
            self.max_priority = max(self.max_priority, float(priorities.max()))
