"""Replay buffers that also store the per-step cost ``info["cost"]`` (DSACH's second objective)."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import TensorDict
from stable_baselines3.common.vec_env import VecNormalize

__all__ = [
    "CostDictReplayBuffer",
    "CostDictReplayBufferSamples",
    "CostReplayBuffer",
    "CostReplayBufferSamples",
    "costs_from_infos",
]

MISSING_COST_HELP = (
    "Cost-aware algorithms (DSACH) read the per-step cost from info['cost']. "
    "Add one, e.g. `sb3_dsach.wrappers.CostWrapper(env, cost_fn)` with "
    "`cost_fn(obs, action, reward, terminated, truncated, info) -> float` "
    "(for highway-env: `lambda *args: float(args[-1]['crashed'])`)."
)


class CostReplayBufferSamples(NamedTuple):
    """SB3's ``ReplayBufferSamples`` plus ``costs`` (batch, 1)."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    costs: th.Tensor
    discounts: th.Tensor | None = None


class CostDictReplayBufferSamples(NamedTuple):
    """SB3's ``DictReplayBufferSamples`` plus ``costs`` (batch, 1)."""

    observations: TensorDict
    actions: th.Tensor
    next_observations: TensorDict
    dones: th.Tensor
    rewards: th.Tensor
    costs: th.Tensor
    discounts: th.Tensor | None = None


def costs_from_infos(infos: list[dict[str, Any]], n_envs: int) -> np.ndarray:
    """The ``info["cost"]`` of each env as a float32 array of shape ``(n_envs,)``.

    :raises KeyError: if an info has no ``"cost"`` (with a message on how to add one)
    :raises ValueError: if a cost is not a finite number
    """
    if len(infos) != n_envs:
        raise ValueError(f"expected {n_envs} infos (one per env), got {len(infos)}")
    costs = np.empty(n_envs, dtype=np.float32)
    for i, info in enumerate(infos):
        if "cost" not in info:
            raise KeyError(
                f"env {i} returned an info without 'cost' (keys: {sorted(info)}). {MISSING_COST_HELP}"
            )
        cost = info["cost"]
        try:
            value = float(np.asarray(cost, dtype=np.float64).reshape(()))
        except (TypeError, ValueError):
            raise ValueError(f"info['cost'] of env {i} must be a finite number, got {cost!r}") from None
        if not math.isfinite(value):
            raise ValueError(f"info['cost'] of env {i} must be a finite number, got {cost!r}")
        costs[i] = value
    return costs


class _CostStorage:
    """Mixin for SB3 replay buffers: a ``costs`` array filled from ``info["cost"]`` in ``add``.

    It takes the arguments of the SB3 buffer it is mixed into.
    """

    costs: np.ndarray
    buffer_size: int
    n_envs: int
    pos: int

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.costs = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)

    def add(
        self,
        obs: Any,
        next_obs: Any,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        costs = costs_from_infos(infos, self.n_envs)  # validate before anything is written
        self.costs[self.pos] = costs
        super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[misc]


class CostReplayBuffer(_CostStorage, ReplayBuffer):
    """SB3 ``ReplayBuffer`` that also stores ``info["cost"]``; samples have ``.costs`` of shape (batch, 1).

    Same arguments as :class:`stable_baselines3.common.buffers.ReplayBuffer`. Costs are not
    normalised by ``VecNormalize``. Saved and loaded with ``save_replay_buffer``/``load_replay_buffer``.
    """

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> CostReplayBufferSamples:  # type: ignore[override]
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        return self._samples_at(batch_inds, env_indices, env)

    def _samples_at(
        self, batch_inds: np.ndarray, env_indices: np.ndarray, env: VecNormalize | None = None
    ) -> CostReplayBufferSamples:
        """The transitions stored at ``(batch_inds, env_indices)``."""
        if self.optimize_memory_usage:
            next_obs = self._normalize_obs(
                self.observations[(batch_inds + 1) % self.buffer_size, env_indices, :], env
            )
        else:
            next_obs = self._normalize_obs(self.next_observations[batch_inds, env_indices, :], env)
        data = (
            self._normalize_obs(self.observations[batch_inds, env_indices, :], env),
            self.actions[batch_inds, env_indices, :],
            next_obs,
            (self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])).reshape(
                -1, 1
            ),
            self._normalize_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), env),
            self.costs[batch_inds, env_indices].reshape(-1, 1),
        )
        return CostReplayBufferSamples(*tuple(map(self.to_torch, data)))


class CostDictReplayBuffer(_CostStorage, DictReplayBuffer):
    """SB3 ``DictReplayBuffer`` (``Dict`` observations) that also stores ``info["cost"]``."""

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> CostDictReplayBufferSamples:  # type: ignore[override]
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        obs_ = self._normalize_obs(
            {key: obs[batch_inds, env_indices, :] for key, obs in self.observations.items()}, env
        )
        next_obs_ = self._normalize_obs(
            {key: obs[batch_inds, env_indices, :] for key, obs in self.next_observations.items()}, env
        )
        assert isinstance(obs_, dict) and isinstance(next_obs_, dict)
        return CostDictReplayBufferSamples(
            observations={key: self.to_torch(obs) for key, obs in obs_.items()},
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations={key: self.to_torch(obs) for key, obs in next_obs_.items()},
            dones=self.to_torch(
                self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])
            ).reshape(-1, 1),
            rewards=self.to_torch(
                self._normalize_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), env)
            ),
            costs=self.to_torch(self.costs[batch_inds, env_indices].reshape(-1, 1)),
        )
