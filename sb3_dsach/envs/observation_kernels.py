"""Compiled (numba) per-vehicle part of ``MultiLaneVecEnv._evaluate``: the vehicles near each
ego (:func:`vehicles_near`), then the ego frame, the collision test, the observation slots
and the cost terms' nearest-vehicle statistics of N scenes in one loop (:func:`scene_features`).

The formulas are those of :mod:`sb3_dsach.envs.observation` (``to_ego_frame``,
``slot_priority``, ``surrounding_block``) and :mod:`sb3_dsach.envs.rewards`
(``rectangles_overlap``, ``cost_terms``); ``MultiLaneVecEnv``'s numpy backend computes the
same with arrays. Trigonometric functions come from the C library here and from numpy there,
which may differ in the last bit; ``tests/test_env_vec.py`` holds both backends to the single
env (1e-9 on infos, 1e-6 on the float32 observation).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sb3_dsach.envs.traffic import CBX, CBY, CDX, CDY, CHEAD, CLEN, CS, CV, CWID, DIR, LEN, VY, WID, V, X, Y
from sb3_dsach.envs.observation import (
    N_SURROUNDING,
    PRIORITY_CROSSING,
    PRIORITY_LEADER,
    PRIORITY_NEIGHBOUR,
    PRIORITY_OTHER,
    SUR_FEATURES,
)


@njit(cache=True, inline="always")
def _overlap(x_e, y_e, h_rel, length, width, ego_length, ego_width):
    """``rewards.rectangles_overlap`` of one vehicle."""
    cr, sr = math.cos(h_rel), math.sin(h_rel)
    c, s = abs(cr), abs(sr)
    hl, hw, el, ew = 0.5 * length, 0.5 * width, 0.5 * ego_length, 0.5 * ego_width
    return (
        abs(x_e) < el + hl * c + hw * s
        and abs(y_e) < ew + hl * s + hw * c
        and abs(x_e * cr + y_e * sr) < el * c + ew * s + hl
        and abs(-x_e * sr + y_e * cr) < el * s + ew * c + hw
    )


@njit(cache=True)
def vehicles_near(M, m_starts, C, c_j, c_lane, c_starts, j_exit, j_box, ego_x, radius):
    """``BatchedTraffic.vehicles_near``: (scene, x, y, heading, speed, length, width, direction,
    pending) of the traffic within ``radius`` of each ego, scene by scene (main road, then crossing)."""
    n_sc = m_starts.size - 1
    cap = M.shape[1] + C.shape[1]
    scene = np.empty(cap, np.int64)
    xs = np.empty(cap)
    ys = np.empty(cap)
    hs = np.empty(cap)
    vs = np.empty(cap)
    ls = np.empty(cap)
    ws = np.empty(cap)
    direction = np.empty(cap)
    pending = np.empty(cap, np.bool_)
    q = 0
    for k in range(n_sc):
        lo, hi = ego_x[k] - radius, ego_x[k] + radius
        for c in range(m_starts[k], m_starts[k + 1]):
            xv = M[X, c]
            if not (xv > lo and xv < hi):
                continue
            scene[q] = k
            xs[q] = xv
            ys[q] = M[Y, c]
            hs[q] = math.atan2(M[VY, c], M[V, c] * M[DIR, c])
            vs[q] = math.hypot(M[V, c], M[VY, c])
            ls[q] = M[LEN, c]
            ws[q] = M[WID, c]
            direction[q] = M[DIR, c]
            pending[q] = False
            q += 1
        for c in range(c_starts[k], c_starts[k + 1]):
            xv = C[CBX, c] + C[CS, c] * C[CDX, c]
            if not (xv > lo and xv < hi):
                continue
            scene[q] = k
            xs[q] = xv
            ys[q] = C[CBY, c] + C[CS, c] * C[CDY, c]
            hs[q] = C[CHEAD, c]
            vs[q] = C[CV, c]
            ls[q] = C[CLEN, c]
            ws[q] = C[CWID, c]
            direction[q] = 0.0
            pending[q] = C[CS, c] - 0.5 * C[CLEN, c] < j_exit[k, c_j[c], c_lane[c]] and j_box[k, c_j[c], 1] > ego_x[k]
            q += 1
    return scene[:q], xs[:q], ys[:q], hs[:q], vs[:q], ls[:q], ws[:q], direction[:q], pending[:q]


@njit(cache=True)
def scene_features(
    scene,
    xs,
    ys,
    hs,
    vs,
    ls,
    ws,
    direction,
    pending,
    x,
    y,
    phi,
    cos_phi,
    sin_phi,
    u,
    ego_lane,
    ego_length,
    ego_width,
    half_width,
    lane_width,
    perception,
    obs_behind,
    d_front,
    d_side,
    d_side_window,
    d_rear,
):
    """Per scene, from the vehicles near each ego (``BatchedTraffic.vehicles_near``, scene-sorted):

    ``(crashed, o_sur, front_gap, x_front, y_min, ttc_rear, ttc_front)``: a collision; the
    ``N_SURROUNDING`` observation slots (by priority class, then nearest, ties in the given
    order); in the front area the smallest bumper gap and the nearest centre; the smallest
    lateral distance alongside in the adjacent lanes; the smallest time to collision of a
    vehicle closing from behind in the ego's lane, and of one the ego closes on in the front
    area (inf where none).
    """
    n = x.size
    crashed = np.zeros(n, np.bool_)
    o_sur = np.zeros((n, N_SURROUNDING, SUR_FEATURES))
    front_gap = np.full(n, np.inf)
    x_front = np.full(n, np.inf)
    y_min = np.full(n, np.inf)
    ttc_rear = np.full(n, np.inf)
    ttc_front = np.full(n, np.inf)
    nv = scene.size
    x_e = np.empty(nv)
    y_e = np.empty(nv)
    key = np.empty(nv)
    reach_ego = 0.5 * math.hypot(ego_length, ego_width)
    perception2 = perception * perception
    i = 0
    while i < nv:
        k = scene[i]
        b = i
        while b < nv and scene[b] == k:
            b += 1
        c, s = cos_phi[k], sin_phi[k]
        n_cand = 0
        for q in range(i, b):
            dx, dy = xs[q] - x[k], ys[q] - y[k]
            xq = dx * c + dy * s
            yq = -dx * s + dy * c
            x_e[q] = xq
            y_e[q] = yq
            h_rel = hs[q] - phi[k]
            d2 = xq * xq + yq * yq
            reach = reach_ego + 0.5 * math.hypot(ls[q], ws[q])
            if d2 < reach * reach and _overlap(xq, yq, h_rel, ls[q], ws[q], ego_length, ego_width):
                crashed[k] = True
            in_lanes = ys[q] >= -half_width and ys[q] <= 0.0
            lane_offset = math.floor(-ys[q] / lane_width) - ego_lane[k] if in_lanes else 99.0
            same_direction = direction[q] > 0.0
            # slot_priority
            dxw = xs[q] - x[k]
            prio = PRIORITY_OTHER
            if pending[q]:
                prio = PRIORITY_CROSSING
            if same_direction and dxw >= -obs_behind and dxw <= d_front and abs(lane_offset) <= 1:
                prio = PRIORITY_NEIGHBOUR
            if lane_offset == 0 and dxw >= 0.0 and dxw <= d_front:
                prio = PRIORITY_LEADER
            if d2 <= perception2:
                key[n_cand] = prio * 1.0e9 + d2
                n_cand += 1
            # cost statistics (rewards.cost_terms)
            half_l = 0.5 * (ego_length + ls[q])
            gap_x = max(abs(xq) - half_l, 0.0)
            front = xq >= 0.0 and xq <= d_front and abs(yq) <= d_side
            if front:
                front_gap[k] = min(front_gap[k], gap_x)
                x_front[k] = min(x_front[k], xq)
            if same_direction and abs(lane_offset) == 1 and abs(xq) < half_l + d_side_window:
                y_min[k] = min(y_min[k], abs(yq))
            closing = vs[q] * math.cos(h_rel) - u[k]
            if same_direction and lane_offset == 0 and xq < 0.0 and xq >= -d_rear and closing > 0.0:
                ttc_rear[k] = min(ttc_rear[k], gap_x / closing)
            if front and -closing > 0.0:
                ttc_front[k] = min(ttc_front[k], gap_x / -closing)
        # surrounding_block: the candidates of this scene by key (stable), the first N_SURROUNDING
        if n_cand:
            cand = np.empty(n_cand, np.int64)
            m = 0
            for q in range(i, b):
                if x_e[q] * x_e[q] + y_e[q] * y_e[q] <= perception2:
                    cand[m] = q
                    m += 1
            order = np.argsort(key[:n_cand], kind="mergesort")
            for r in range(min(n_cand, N_SURROUNDING)):
                q = cand[order[r]]
                h = hs[q] - phi[k]
                o_sur[k, r, 0] = x_e[q]
                o_sur[k, r, 1] = y_e[q]
                o_sur[k, r, 2] = math.cos(h)
                o_sur[k, r, 3] = math.sin(h)
                o_sur[k, r, 4] = vs[q]
                o_sur[k, r, 5] = ls[q]
                o_sur[k, r, 6] = ws[q]
                o_sur[k, r, 7] = 1.0
        i = b
    return crashed, o_sur, front_gap, x_front, y_min, ttc_rear, ttc_front
