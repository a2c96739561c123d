"""Crossing vehicles on the ego's path at a junction (pure functions).

:func:`crossing_occupancy` predicts, for the committed crossing vehicles of one junction, when
each enters and leaves a y interval of the main road (the ego's path) and the x range it covers
there. The rule-based driver (:mod:`sb3_dsach.envs.scripted`) yields with it, and the optional
*conflict observation* (``config["conflict_observation"]``, :func:`conflict_block`) hands the
same prediction to the learner: five floats appended to the 93 of
:mod:`sb3_dsach.envs.observation`; the optional cost ``c_yield`` (``cost_weights["rho_yd"]``,
:func:`yield_need`) charges the deceleration the driver's yielding rule needs.
"""

from __future__ import annotations

import math

import numpy as np

from sb3_dsach.envs.traffic import CBX, CBY, CCOMMIT, CDX, CDY, CHOLD, CLEN, CS, CV, CVDES, CWID

#: Length of the conflict block: present, d_in, d_out, t_in, t_out (see :func:`conflict_block`).
CONFLICT_FEATURES = 5
#: Times in the conflict block are clipped to this horizon [s]; "no vehicle" reads as the horizon.
CONFLICT_HORIZON = 10.0
#: Lateral margin around the ego's body for the conflict block's path [m] (the driver's default).
CONFLICT_PATH_MARGIN = 0.5
#: [m] the driver yields with its front this far before a conflict area's entry (its rule 4)
YIELD_STOP_MARGIN = 2.0

__all__ = [
    "CONFLICT_FEATURES",
    "CONFLICT_HORIZON",
    "CONFLICT_PATH_MARGIN",
    "block_of",
    "conflict_block",
    "crossing_occupancy",
    "ego_path",
    "next_conflict",
    "passage_clashes",
    "travel_time",
    "YIELD_STOP_MARGIN",
    "yield_charge",
    "yield_clash",
    "yield_need",
]


def travel_time(distance: float, v0: float, acc: float, v_max: float) -> float:
    """Time to cover ``distance`` from speed ``v0`` accelerating at ``acc`` up to ``v_max``.

    ``inf`` when the distance is never covered (no speed and no acceleration).
    """
    if distance <= 0.0:
        return 0.0
    v0 = max(v0, 0.0)
    if acc <= 0.0 or v0 >= v_max:
        return distance / v0 if v0 > 1e-6 else math.inf
    t1 = (v_max - v0) / acc
    d1 = v0 * t1 + 0.5 * acc * t1 * t1
    if distance <= d1:
        return (math.sqrt(v0 * v0 + 2.0 * acc * distance) - v0) / acc
    return t1 + (distance - d1) / v_max


def ego_path(y: float, lane_centre: float, ego_width: float, margin: float) -> tuple[float, float]:
    """World y interval the ego's body sweeps, now (at ``y``) and centred in its lane, + ``margin``."""
    hw = 0.5 * ego_width + margin
    return min(lane_centre, y) - hw, max(lane_centre, y) + hw


def crossing_occupancy(cross: np.ndarray, junction, y_lo: float, y_hi: float) -> dict[str, np.ndarray]:
    """Per committed crossing vehicle of one junction that still matters to the y interval [y_lo, y_hi].

    :param cross: the junction's columns of ``Traffic.cross`` (rows CS, CV, ...)
    :param junction: its :class:`~sb3_dsach.envs.road.Junction` (``sin``, ``cos``)
    :return: ``idx`` (columns of ``cross`` kept), ``c_in`` / ``c_out``: when each enters / leaves
        the interval from now [s] (arrival predicted at 3 m/s^2, departure at 1 m/s^2, both up to
        its desired speed; ``c_out`` is inf for a vehicle that will wait, ``CHOLD``, inside it),
        ``x_lo`` / ``x_hi``: the main-road x range its footprint covers while inside. Vehicles not
        committed, past the interval, or waiting before it are left out.
    """
    c = cross
    s, v = c[CS], c[CV]
    v_max = np.maximum(np.maximum(c[CVDES], 1.0), v)
    # the vehicle's own line (its lateral offset included): y = CBY + s CDY, x = CBX + s CDX
    ext_y = 0.5 * c[CLEN] * junction.sin + 0.5 * c[CWID] * abs(junction.cos)
    s_a = (y_lo - ext_y - c[CBY]) / c[CDY]
    s_b = (y_hi + ext_y - c[CBY]) / c[CDY]
    s_enter, s_leave = np.minimum(s_a, s_b), np.maximum(s_a, s_b)
    hold = c[CHOLD]
    # a held vehicle stops with its centre at CHOLD (where its footprint would enter a lane)
    waits_before = np.isfinite(hold) & (hold <= s_enter + 0.5) & (v * v <= 10.0 * (hold - s + 0.5))
    keep = (c[CCOMMIT] > 0.0) & (s < s_leave) & ~waits_before
    idx = np.flatnonzero(keep)
    c_in, c_out = np.zeros(idx.size), np.zeros(idx.size)
    for n, k in enumerate(idx):
        vk, vm = float(v[k]), float(v_max[k])
        c_in[n] = travel_time(float(s_enter[k] - s[k]), vk, 3.0, vm)
        if math.isfinite(hold[k]) and hold[k] < s_leave[k]:
            c_out[n] = math.inf  # it will wait inside the interval
        else:
            c_out[n] = travel_time(float(s_leave[k] - s[k]), vk, 1.0, vm)
    ext_x = 0.5 * c[CLEN, idx] * abs(junction.cos) + 0.5 * c[CWID, idx] * junction.sin
    xa = c[CBX, idx] + s_enter[idx] * c[CDX, idx]
    xb = c[CBX, idx] + np.maximum(s_leave[idx], s[idx]) * c[CDX, idx]
    x_now = c[CBX, idx] + s[idx] * c[CDX, idx]
    inside = s[idx] >= s_enter[idx]
    xa = np.where(inside, x_now, xa)
    return {
        "idx": idx,
        "c_in": c_in,
        "c_out": c_out,
        "x_lo": np.minimum(xa, xb) - ext_x,
        "x_hi": np.maximum(xa, xb) + ext_x,
    }


def next_conflict(
    geometry, traffic, x: float, y: float, ego_length: float, ego_width: float, reach: float, margin: float
) -> tuple[float, float, dict[str, np.ndarray]] | None:
    """The next conflict area of the ego's lane (the first junction whose area the ego's rear has not
    left, entry within ``reach`` of its front bumper): ``(lo, hi, occupancy)``, the area's x range and
    :func:`crossing_occupancy` of that junction's committed crossing vehicles on the ego's path
    (:func:`ego_path` with ``margin``); None when there is none."""
    front, rear = x + 0.5 * ego_length, x - 0.5 * ego_length
    lane = geometry.ego_lane_of(y)
    best = None
    for ji, jn in enumerate(geometry.junctions):
        lo, hi = float(jn.lane_conflict_lo[lane]), float(jn.lane_conflict_hi[lane])
        if rear <= hi and lo - front <= reach and (best is None or lo < best[1]):
            best = (ji, lo, hi, jn)
    if best is None:
        return None
    ji, lo, hi, jn = best
    y_lo, y_hi = ego_path(y, geometry.lane_centre(lane), ego_width, margin)
    return lo, hi, crossing_occupancy(traffic.cross[:, traffic.cross_j == ji], jn, y_lo, y_hi)


def conflict_block(
    geometry,
    traffic,
    x: float,
    y: float,
    ego_length: float,
    ego_width: float,
    reach: float,
    horizon: float = CONFLICT_HORIZON,
    margin: float = CONFLICT_PATH_MARGIN,
) -> np.ndarray:
    """The conflict observation in SI units: ``present, d_in, d_out, t_in, t_out``.

    For the next conflict area of the ego's lane (``lane_conflict_lo`` / ``_hi`` of the first
    junction whose area the ego's rear has not left) within ``reach`` of its front bumper:
    ``present`` 1, ``d_in`` the front bumper's distance to the area's entry (negative inside),
    ``d_out`` the rear bumper's distance to its exit; ``t_in`` the earliest time a committed
    crossing vehicle enters the ego's path there (:func:`crossing_occupancy`, :func:`ego_path`)
    and ``t_out`` when that vehicle leaves it, both clipped to ``[0, horizon]`` (``horizon``
    when there is none, or it will wait on the path). No area within ``reach``: ``0, reach,
    reach, horizon, horizon``.
    """
    nxt = next_conflict(geometry, traffic, x, y, ego_length, ego_width, reach, margin)
    return block_of(nxt, x + 0.5 * ego_length, x - 0.5 * ego_length, reach, horizon)


def block_of(
    nxt: tuple[float, float, dict[str, np.ndarray]] | None,
    front: float,
    rear: float,
    reach: float,
    horizon: float = CONFLICT_HORIZON,
) -> np.ndarray:
    """:func:`conflict_block` from :func:`next_conflict`'s answer and the ego's bumpers' x."""
    if nxt is None:
        return np.array([0.0, reach, reach, horizon, horizon])
    lo, hi, occ = nxt
    t_in = t_out = horizon
    if occ["c_in"].size:
        k = int(np.argmin(occ["c_in"]))
        t_in = min(max(float(occ["c_in"][k]), 0.0), horizon)
        t_out = min(max(float(occ["c_out"][k]), 0.0), horizon)
    return np.array([1.0, lo - front, hi - rear, t_in, t_out])


def yield_need(
    occupancy: dict[str, np.ndarray],
    d_entry: float,
    front: float,
    rear: float,
    u: float,
    v_ref: float,
    a_enter: float,
    a_leave: float,
    time_margin: float = 1.0,
    stop_margin: float = YIELD_STOP_MARGIN,
) -> float:
    """The deceleration [m/s^2] the ego needs to yield at a conflict area (the driver's rule 4).

    ``occupancy``: :func:`crossing_occupancy` of the area's committed crossing vehicles on the
    ego's path; ``d_entry``: the ego's front bumper to the area's entry. For each vehicle the ego
    would cover its x range (``x_lo`` .. ``x_hi``) from ``t_e_in`` to ``t_e_out`` (its front
    reaching ``x_lo`` at ``a_enter``, its rear leaving ``x_hi`` at ``a_leave``, up to ``v_ref``);
    if that overlaps the vehicle's ``c_in`` .. ``c_out`` (widened by ``time_margin``) the ego has to
    stop ``stop_margin`` before the entry: the need is ``u^2 / (2 (d_entry - stop_margin))``. 0
    without such a clash, when the ego stands before the area, and once it is within
    ``stop_margin`` of the entry or inside (committed: the driver goes on there too).
    """
    room = d_entry - stop_margin
    if room <= 0.0 or u < 0.3 or not occupancy["c_in"].size:
        return 0.0
    if yield_clash(occupancy, front, rear, u, v_ref, a_enter, a_leave, time_margin):
        return u * u / (2.0 * max(room, 0.1))
    return 0.0


def yield_clash(
    occupancy: dict[str, np.ndarray],
    front: float,
    rear: float,
    u: float,
    v_ref: float,
    a_enter: float,
    a_leave: float,
    time_margin: float = 1.0,
) -> bool:
    """Whether the ego's passage through a conflict area overlaps a committed crossing vehicle's.

    The test of :func:`yield_need`: :func:`passage_clashes` for any vehicle of ``occupancy``, the
    ego's speed capped at ``max(v_ref, 1)``.
    """
    clash, _, _ = passage_clashes(occupancy, front, rear, u, max(v_ref, 1.0), a_enter, a_leave, time_margin)
    return bool(clash.any())


def passage_clashes(
    occupancy: dict[str, np.ndarray],
    front: float,
    rear: float,
    u: float,
    v_max: float,
    a_enter: float,
    a_leave: float,
    time_margin: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per vehicle of ``occupancy``: does the ego's passage of its x range overlap its occupation?

    The ego covers the vehicle's x range (``x_lo`` .. ``x_hi``) from ``t_e_in`` (its front reaching
    ``x_lo`` at ``a_enter``; 0 once there) to ``t_e_out`` (its rear leaving ``x_hi`` at
    ``a_leave``), both up to ``v_max``; a clash is ``c_in < t_e_out + time_margin`` and ``c_out >
    t_e_in - time_margin``. The rule-based driver's rule 4 and :func:`yield_clash` share it.

    :return: ``clash`` (bool), ``t_e_in``, ``t_e_out`` [s], one entry per vehicle
    """
    t_in = np.array([travel_time(float(a) - front, u, a_enter, v_max) for a in occupancy["x_lo"]], dtype=float)
    t_out = np.array([travel_time(float(b) - rear, u, a_leave, v_max) for b in occupancy["x_hi"]], dtype=float)
    clash = (occupancy["c_in"] < t_out + time_margin) & (occupancy["c_out"] > t_in - time_margin)
    return clash, t_in, t_out


def yield_charge(need: float, committed_clash: bool, rho: float, b_yd: float, b_ego: float, s_yd: float) -> float:
    """``c_yield`` from :func:`yield_need`'s deceleration ``need`` [m/s^2].

    ``s_yd`` = 0 (the first form): ``rho clip((need - b_yd) / (b_ego - b_yd), 0, 1)``, 0 once the
    ego is committed. ``s_yd`` > 0 (the second form): ``rho tanh(max(need - b_yd, 0) / s_yd)``,
    which keeps growing past ``b_ego``, and ``rho`` while ``committed_clash`` (the ego, moving within
    the stop margin of the entry or inside the area, has a passage that overlaps a crossing
    vehicle's: :func:`yield_clash`).
    """
    if s_yd <= 0.0:
        return rho * min(max((need - b_yd) / (b_ego - b_yd), 0.0), 1.0)
    if committed_clash:
        return rho
    return rho * math.tanh(max(need - b_yd, 0.0) / s_yd)
