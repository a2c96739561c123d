"""An optional cost term from stored observations: relabel a replay buffer when a term is switched on.

A run trained without ``c_safe_gap`` holds a replay buffer whose costs lack it. The term depends
only on what the observation shows (the ego's speed and the surrounding slots: position in the
ego frame, heading, speed, length), so it can be computed from each stored next observation and
added to the stored cost, and a run can go on with the term on without a buffer that mixes two
cost definitions. It is exact wherever the worst vehicle of the lane band ahead has a slot (the
leader class, the ego's lane up to ``d_front``, is slotted first) and never larger than the
env's term; a vehicle beyond ``d_front`` or a crossing vehicle that lost its slot to nearer
neighbours is missed. (Scored against the env on 3 063 steps of the tuned DSAC-H agent on the
default scene: equal in all of them, to 2.4e-6.)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sb3_dsach.envs.observation import (
    BLOCKS,
    N_SURROUNDING,
    OBS_SIZE,
    SUR_FEATURES,
    observation_scale_vector,
    observation_size,
)
from sb3_dsach.envs.rewards import safe_gap


def safe_gap_cost_from_observations(obs: np.ndarray, config: Mapping[str, Any]) -> np.ndarray:
    """``c_safe_gap`` (``rewards.cost_terms``) of each observation in ``obs`` (..., 93), or (..., 98) with the conflict block
    (which it does not read).

    ``config`` is the env's full config (``MultiLaneEnv.default_config()`` updated with the run's
    overrides): its observation scales, ``perception_distance``, ``ego_length`` and cost weights.
    """
    obs = np.asarray(obs, dtype=np.float64)
    if obs.shape[-1] not in (OBS_SIZE, observation_size(True)):
        raise ValueError(f"observations must have 93 (or 98) entries in the last axis, got shape {obs.shape}")
    cw = config["cost_weights"]
    if cw.get("path_footprint", 0.0):
        raise ValueError(
            "config['cost_weights']['path_footprint'] = 1: the relabelling reads the vehicles' centres "
            "(the paper's lane band) and cannot apply the footprint test"
        )
    raw = obs[..., :OBS_SIZE] / observation_scale_vector(config["observation_scales"])
    v_x = raw[..., BLOCKS["o_ego"], None]
    sur = raw[..., BLOCKS["o_sur"] : OBS_SIZE].reshape(*raw.shape[:-1], N_SURROUNDING, SUR_FEATURES)
    x, y, cos_h, speed, length, mask = (
        sur[..., 0],
        sur[..., 1],
        sur[..., 2],
        sur[..., 4],
        sur[..., 5],
        sur[..., 7],
    )
    gap = np.maximum(np.abs(x) - 0.5 * (config["ego_length"] + length), 0.0)
    d_safe = safe_gap(v_x, speed * cos_h, cw)
    in_band = (mask > 0.5) & (x >= 0.0) & (x <= config["perception_distance"]) & (np.abs(y) <= cw["d_side"])
    deficit = np.where(in_band, d_safe - gap, -np.inf).max(axis=-1)
    return cw["rho_sg"] * np.tanh(np.maximum(deficit, 0.0) / cw["d_sg"])


def relabel_safe_gap(buffer: Any, config: Mapping[str, Any]) -> np.ndarray:
    """Add ``c_safe_gap`` of each stored next observation to the stored cost of a cost replay
    buffer (``sb3_dsach.replay``), in place; returns the added costs (buffer_size, n_envs)."""
    if config["cost_weights"]["rho_sg"] <= 0.0:
        raise ValueError(
            f"config['cost_weights']['rho_sg'] = {config['cost_weights']['rho_sg']!r}: the term is off"
        )
    size = buffer.buffer_size if buffer.full else buffer.pos
    added = np.zeros_like(buffer.costs)
    added[:size] = safe_gap_cost_from_observations(buffer.next_observations[:size], config)
    buffer.costs += added.astype(buffer.costs.dtype)
    return added
