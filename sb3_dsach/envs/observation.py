"""The 93-float observation (pure functions).

Order: ``o_b`` (2) | ``o_ego`` (7) | ``o_ref`` (4 previews x 5) | ``o_sur`` (M = 8 slots x 8),
and with ``config["conflict_observation"]`` on, ``o_conf`` (5, :func:`sb3_dsach.envs.conflicts.conflict_block`)
after them (98 floats). Every feature is multiplied by a fixed scale from
``config["observation_scales"]`` (:func:`observation_scale_vector`); dividing by that vector
gives SI values back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from sb3_dsach.envs.conflicts import CONFLICT_FEATURES

N_SURROUNDING = 8
SUR_FEATURES = 8
OBS_SIZE = 2 + 7 + 4 * 5 + N_SURROUNDING * SUR_FEATURES  # 93

#: Start index of each block in the observation vector.
BLOCKS = {"o_b": 0, "o_ego": 2, "o_ref": 9, "o_sur": 29, "o_conf": OBS_SIZE}


def observation_size(conflict: bool = False) -> int:
    """Length of the observation: 93, or 98 with the conflict block."""
    return OBS_SIZE + (CONFLICT_FEATURES if conflict else 0)


def observation_scale_vector(scales: Mapping[str, float], conflict: bool = False) -> np.ndarray:
    """The per-feature scale of each of the 93 entries (98 with ``conflict``)."""
    o_b = [scales["d"]] * 2
    o_ego = [
        scales["v_x"],
        scales["v_y"],
        scales["r"],
        scales["delta"],
        scales["a_x"],
        scales["delta"],
        scales["a_x"],
    ]
    o_ref = [scales["ref_x"], scales["ref_y"], scales["ref_trig"], scales["ref_trig"], scales["ref_v"]] * 4
    o_sur = [
        scales["sur_x"],
        scales["sur_y"],
        scales["sur_trig"],
        scales["sur_trig"],
        scales["sur_v"],
        scales["sur_size"],
        scales["sur_size"],
        scales["mask"],
    ] * N_SURROUNDING
    o_conf = [scales["mask"], scales["conflict_d"], scales["conflict_d"], scales["conflict_t"], scales["conflict_t"]]
    vec = np.array(o_b + o_ego + o_ref + o_sur + (o_conf if conflict else []), dtype=np.float64)
    assert vec.size == observation_size(conflict)
    return vec


def wrap_to_pi(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def reference_errors(
    y: float, phi: float, u: float, y_ref: float, v_ref: float, previews: Sequence[float]
) -> list[float]:
    """``o_ref`` for a straight reference lane (heading 0, centre ``y_ref``) driven at ``v_ref``.

    The preview-0 reference point is the ego's projection on the lane; the point at
    preview time t is ``v_ref t`` further along. For each preview: the ego's position in
    that point's Frenet frame (x along, y across), cos / sin of the heading error, and
    the speed error ``u - v_ref``.
    """
    e_y = y - y_ref
    e_phi = wrap_to_pi(phi)
    c, s = math.cos(e_phi), math.sin(e_phi)
    e_v = u - v_ref
    out: list[float] = []
    for t in previews:
        out += [-v_ref * t, e_y, c, s, e_v]
    return out


def to_ego_frame(
    dx: np.ndarray, dy: np.ndarray, heading: np.ndarray, phi: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World offsets and headings -> ego-frame (x forward, y left) and relative heading."""
    c, s = math.cos(phi), math.sin(phi)
    return dx * c + dy * s, -dx * s + dy * c, heading - phi


#: Slot priority classes (lower first), see :func:`slot_priority`.
PRIORITY_LEADER, PRIORITY_NEIGHBOUR, PRIORITY_CROSSING, PRIORITY_OTHER = range(4)


def slot_priority(
    dx: np.ndarray,
    lane_offset: np.ndarray,
    same_direction: np.ndarray,
    crossing_on_path: np.ndarray,
    d_front: float,
    d_behind: float,
) -> np.ndarray:
    """Priority class of each vehicle for the observation slots.

    ``dx``: longitudinal distance ahead of the ego (world x); ``lane_offset``: the vehicle's
    lane band relative to the ego's lane (0 same lane, +-1 adjacent, larger otherwise, for
    any vehicle whose footprint is inside the ego's direction); ``same_direction``: a
    main-road vehicle of the ego's direction; ``crossing_on_path``: a crossing vehicle that
    approaches or is inside a conflict area ahead of the ego.

    0: anything in the ego's lane ahead within ``d_front``; 1: same-direction vehicles in the
    ego's lane behind within ``d_behind`` and in the adjacent lanes from ``d_behind`` behind to
    ``d_front`` ahead; 2: crossing vehicles on the ego's path; 3: everything else.
    """
    out = np.full(dx.shape, PRIORITY_OTHER, dtype=np.int64)
    out[crossing_on_path] = PRIORITY_CROSSING
    window = (dx >= -d_behind) & (dx <= d_front)
    neighbour = same_direction & window & (np.abs(lane_offset) <= 1)
    out[neighbour] = PRIORITY_NEIGHBOUR
    out[(lane_offset == 0) & (dx >= 0.0) & (dx <= d_front)] = PRIORITY_LEADER
    return out


def surrounding_block(
    x_e: np.ndarray,
    y_e: np.ndarray,
    h_rel: np.ndarray,
    speed: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    perception: float,
    m: int = N_SURROUNDING,
    priority: np.ndarray | None = None,
) -> np.ndarray:
    """``o_sur``: ``m`` vehicles within ``perception`` (centre distance).

    Ordered by ``priority`` class (:func:`slot_priority`; all equal if None), then nearest
    first. Each slot is ``x, y, cos, sin, speed, length, width, mask``; empty slots are zeros.
    """
    out = np.zeros((m, SUR_FEATURES))
    if x_e.size:
        d2 = x_e * x_e + y_e * y_e
        idx = (d2 <= perception * perception).nonzero()[0]
        if idx.size:
            key = d2[idx] if priority is None else priority[idx] * 1.0e9 + d2[idx]
            idx = idx[key.argsort(kind="stable")[:m]]
            k = idx.size
            h = h_rel[idx]
            out[:k, 0] = x_e[idx]
            out[:k, 1] = y_e[idx]
            out[:k, 2] = np.cos(h)
            out[:k, 3] = np.sin(h)
            out[:k, 4] = speed[idx]
            out[:k, 5] = length[idx]
            out[:k, 6] = width[idx]
            out[:k, 7] = 1.0
    return out.reshape(-1)


def assemble(
    o_b: Sequence[float],
    o_ego: Sequence[float],
    o_ref: Sequence[float],
    o_sur: np.ndarray,
    scale: np.ndarray,
    o_conf: Sequence[float] | None = None,
) -> np.ndarray:
    """Concatenate the blocks and apply the scales -> float32 vector of 93 (98 with ``o_conf``)."""
    vec = np.empty(observation_size(o_conf is not None))
    vec[0:2] = o_b
    vec[2:9] = o_ego
    vec[9:29] = o_ref
    vec[29:OBS_SIZE] = o_sur
    if o_conf is not None:
        vec[OBS_SIZE:] = o_conf
    vec *= scale
    return vec.astype(np.float32)
