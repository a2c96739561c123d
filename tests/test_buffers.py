"""CostReplayBuffer / CostDictReplayBuffer: costs stored per transition and sampled aligned."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

from sb3_dsach.replay.cost_buffers import CostDictReplayBuffer, CostReplayBuffer, costs_from_infos

OBS = spaces.Box(-10, 10, (3,), np.float32)
ACT = spaces.Box(-1, 1, (1,), np.float32)


def _fill(buffer, n: int, n_envs: int = 1, dict_obs: bool = False) -> None:
    for t in range(n):
        obs = np.full((n_envs, 3), t, np.float32)
        if dict_obs:
            obs = {"x": obs}
        # reward and cost both encode (t, env) so that sampled rows can be checked for alignment
        codes = np.array([t * 10 + e for e in range(n_envs)], np.float32)
        infos = [{"cost": float(c) + 0.5} for c in codes]
        buffer.add(obs, obs, np.zeros((n_envs, 1), np.float32), codes, np.zeros(n_envs, np.float32), infos)


@pytest.mark.parametrize("optimize_memory_usage", [False, True])
def test_costs_are_sampled_with_their_transition(optimize_memory_usage: bool) -> None:
    buffer = CostReplayBuffer(
        50,
        OBS,
        ACT,
        device="cpu",
        n_envs=2,
        optimize_memory_usage=optimize_memory_usage,
        handle_timeout_termination=not optimize_memory_usage,
    )
    _fill(buffer, 20, n_envs=2)
    batch = buffer.sample(64)
    assert batch.costs.shape == (64, 1) and batch.rewards.shape == (64, 1)
    np.testing.assert_allclose(batch.costs.numpy(), batch.rewards.numpy() + 0.5)
    # the observation row belongs to the same step: obs value t == reward // 10
    np.testing.assert_allclose(batch.observations[:, 0].numpy(), np.floor(batch.rewards[:, 0].numpy() / 10))


def test_dict_buffer_stores_costs() -> None:
    buffer = CostDictReplayBuffer(30, spaces.Dict({"x": OBS}), ACT, device="cpu", n_envs=1)
    _fill(buffer, 10, dict_obs=True)
    batch = buffer.sample(16)
    np.testing.assert_allclose(batch.costs.numpy(), batch.rewards.numpy() + 0.5)
    assert set(batch.observations) == {"x"}


def test_missing_cost_is_a_clear_error_and_writes_nothing() -> None:
    buffer = CostReplayBuffer(10, OBS, ACT, device="cpu")
    obs = np.zeros((1, 3), np.float32)
    with pytest.raises(KeyError, match=r"info without 'cost'.*CostWrapper"):
        buffer.add(obs, obs, np.zeros((1, 1)), np.zeros(1), np.zeros(1), [{"crashed": False}])
    assert buffer.pos == 0 and buffer.size() == 0


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "high", None])
def test_non_finite_cost_is_rejected(bad) -> None:
    with pytest.raises(ValueError, match="info\\['cost'\\] of env 0 must be a finite number"):
        costs_from_infos([{"cost": bad}], 1)


def test_costs_from_infos_accepts_numpy_scalars() -> None:
    np.testing.assert_array_equal(
        costs_from_infos([{"cost": np.float64(2.0)}, {"cost": np.array([1])}], 2), [2.0, 1.0]
    )
