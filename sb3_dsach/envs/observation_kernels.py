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

from sb3_dsach.envs.observation import (
    N_SURROUNDING,
    PRIORITY_CROSSING,
    PRIORITY_LEADER,
    PRIORITY_NEIGHBOUR,
    PRIORITY_OTHER,
    SUR_FEATURES,
)
from sb3_dsach.envs.traffic import CBX, CBY, CDX, CDY, CHEAD, CLEN, CS, CV, CWID, DIR, LEN, VY, WID, V, X, Y


@njit(cache=True, error_model="numpy", inline="always")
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


@njit(cache=True, error_model="numpy")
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
            pending[q] = (
                C[CS, c] - 0.5 * C[CLEN, c] < j_exit[k, c_j[c], c_lane[c]] and j_box[k, c_j[c], 1] > ego_x[k]
            )
            q += 1
    return scene[:q], xs[:q], ys[:q], hs[:q], vs[:q], ls[:q], ws[:q], direction[:q], pending[:q]


@njit(cache=True, error_model="numpy")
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
    t_sg,
    b_ego,
    b_lead,
    s_sg,
):
    """Per scene, from the vehicles near each ego (``BatchedTraffic.vehicles_near``, scene-sorted):

    ``(crashed, o_sur, front_gap, x_front, y_min, ttc_rear, ttc_front, deficit)``: a collision; the
    ``N_SURROUNDING`` observation slots (by priority class, then nearest, ties in the given
    order); in the front area the smallest bumper gap and the nearest centre; the smallest
    lateral distance alongside in the adjacent lanes; the smallest time to collision of a
    vehicle closing from behind in the ego's lane, and of one the ego closes on in the front
    area (inf where none); the largest safe-gap deficit ``rewards.safe_gap - gap`` of the
    vehicles in the lane band ahead up to ``perception`` (-inf where none).
    """
    n = x.size
    crashed = np.zeros(n, np.bool_)
    o_sur = np.zeros((n, N_SURROUNDING, SUR_FEATURES))
    front_gap = np.full(n, np.inf)
    x_front = np.full(n, np.inf)
    y_min = np.full(n, np.inf)
    ttc_rear = np.full(n, np.inf)
    ttc_front = np.full(n, np.inf)
    deficit = np.full(n, -np.inf)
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
            v_along = vs[q] * math.cos(h_rel)  # speed along the ego's heading
            closing = v_along - u[k]
            if same_direction and lane_offset == 0 and xq < 0.0 and xq >= -d_rear and closing > 0.0:
                ttc_rear[k] = min(ttc_rear[k], gap_x / closing)
            if front and -closing > 0.0:
                ttc_front[k] = min(ttc_front[k], gap_x / -closing)
            if xq >= 0.0 and xq <= perception and abs(yq) <= d_side:
                v_e = max(u[k], 0.0)
                v_l = max(v_along, 0.0)
                d_safe = v_e * t_sg + v_e * v_e / (2.0 * b_ego) - v_l * v_l / (2.0 * b_lead) + s_sg
                deficit[k] = max(deficit[k], d_safe - gap_x)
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
    return crashed, o_sur, front_gap, x_front, y_min, ttc_rear, ttc_front, deficit


@njit(cache=True, error_model="numpy", inline="always")
def _huber(x):
    """``rewards.huber`` (delta 1)."""
    a = abs(x)
    return 0.5 * a * a if a <= 1.0 else a - 0.5


@njit(cache=True, error_model="numpy", inline="always")
def _bounded(rho, value, scale):
    """``rho (1 - tanh(value / scale))`` where ``value`` is finite, else 0 (no such vehicle)."""
    return rho * (1.0 - math.tanh(value / scale)) if math.isfinite(value) else 0.0


@njit(cache=True, error_model="numpy")
def scene_outputs(
    crashed,
    front_gap,
    x_front,
    y_min,
    ttc_rear,
    ttc_front,
    deficit,
    o_sur,
    state,
    a_x,
    delta,
    a_x_prev,
    delta_prev,
    d_a_x,
    d_delta,
    v_ref,
    ref_lane,
    x_end,
    half_width,
    lane_width,
    ego_width,
    previews,
    scale,
    cost_w,
    reward_w,
):
    """Per scene, from :func:`scene_features`' statistics: the cost terms (``rewards.cost_terms``),
    the reward terms (``rewards.reward_terms``), the reference errors and the scaled observation
    (``observation.assemble``).

    ``cost_w``: v_eps, rho_ft, dt_ft, rho_fs, d_st, rho_ss, d_ss, rho_rt, t_rt, rho_at, t_at,
    rho_b, d_b, collision_penalty, out_of_area_penalty, rho_sg, d_sg; ``reward_w``: rho_y, rho_v,
    rho_phi, rho_acc, rho_delta, rho_r, r_live. Returns ``(obs float32, costs (n, 11): c_front,
    c_space_front, c_space_side, c_space, c_rear, c_approach, c_safe_gap, c_b, collision,
    out_of_area penalty, cost; rewards (n, 5): r_trac, r_act, r_comf, r_live, reward; errors (n, 3): e_y,
    e_phi, e_v; out_of_area; arrived)``.
    """
    n = crashed.size
    v_eps, rho_ft, dt_ft, rho_fs, d_st, rho_ss, d_ss, rho_rt, t_rt, rho_at, t_at = cost_w[:11]
    rho_b, d_b, collision_penalty, out_penalty = cost_w[11], cost_w[12], cost_w[13], cost_w[14]
    rho_sg, d_sg = cost_w[15], cost_w[16]
    rho_y, rho_v, rho_phi, rho_acc, rho_delta, rho_r, r_live = reward_w[:7]
    n_obs = scale.size
    n_prev = previews.size
    obs = np.empty((n, n_obs), np.float32)
    costs = np.empty((n, 11))
    rewards = np.empty((n, 5))
    errors = np.empty((n, 3))
    out_of_area = np.empty(n, np.bool_)
    arrived = np.empty(n, np.bool_)
    vec = np.empty(n_obs)
    for k in range(n):
        x, y, phi, u, v, w = state[0, k], state[1, k], state[2, k], state[3, k], state[4, k], state[5, k]
        d_left, d_right = -y, y + half_width
        out = d_left < 0.0 or d_right < 0.0
        out_of_area[k] = out
        arrived[k] = not crashed[k] and not out and x >= x_end[k]
        # costs
        v_safe = max(u, v_eps)
        c_front = _bounded(rho_ft, front_gap[k], v_safe * dt_ft)
        c_space_front = _bounded(rho_fs, x_front[k], d_st) if math.isfinite(front_gap[k]) else 0.0
        c_space_side = _bounded(rho_ss, y_min[k], d_ss)
        c_rear = _bounded(rho_rt, ttc_rear[k], t_rt)
        c_approach = _bounded(rho_at, ttc_front[k], t_at) if rho_at > 0.0 else 0.0
        c_safe_gap = 0.0
        if rho_sg > 0.0 and math.isfinite(deficit[k]):
            c_safe_gap = rho_sg * math.tanh(max(deficit[k], 0.0) / d_sg)
        g_b = max(min(d_left, d_right) - 0.5 * ego_width, 0.0)
        c_b = rho_b * (1.0 - math.tanh(g_b / d_b))
        c_space = c_space_front + c_space_side
        collision = collision_penalty if crashed[k] else 0.0
        out_pen = out_penalty if out else 0.0
        costs[k, 0] = c_front
        costs[k, 1] = c_space_front
        costs[k, 2] = c_space_side
        costs[k, 3] = c_space
        costs[k, 4] = c_rear
        costs[k, 5] = c_approach
        costs[k, 6] = c_safe_gap
        costs[k, 7] = c_b
        costs[k, 8] = collision
        costs[k, 9] = out_pen
        costs[k, 10] = c_front + c_space + c_rear + c_b + collision + out_pen + c_approach + c_safe_gap
        # reward and reference errors
        y_ref = -(ref_lane[k] + 0.5) * lane_width
        e_y = y - y_ref
        e_phi = (phi + math.pi) % (2.0 * math.pi) - math.pi
        e_v = u - v_ref[k]
        errors[k, 0] = e_y
        errors[k, 1] = e_phi
        errors[k, 2] = e_v
        r_trac = -rho_y * _huber(e_y) - rho_v * _huber(e_v) - rho_phi * _huber(e_phi)
        r_act = -rho_acc * a_x[k] * a_x[k] - rho_delta * delta[k] * delta[k]
        r_comf = -rho_r * _huber(w) - rho_acc * d_a_x[k] * d_a_x[k] - rho_delta * d_delta[k] * d_delta[k]
        rewards[k, 0] = r_trac
        rewards[k, 1] = r_act
        rewards[k, 2] = r_comf
        rewards[k, 3] = r_live
        rewards[k, 4] = r_trac + r_act + r_comf + r_live
        # observation
        vec[0] = d_left
        vec[1] = d_right
        vec[2] = u
        vec[3] = v
        vec[4] = w
        vec[5] = delta[k]
        vec[6] = a_x[k]
        vec[7] = delta_prev[k]
        vec[8] = a_x_prev[k]
        c_e, s_e = math.cos(e_phi), math.sin(e_phi)
        for p in range(n_prev):
            b = 9 + 5 * p
            vec[b] = -v_ref[k] * previews[p]
            vec[b + 1] = e_y
            vec[b + 2] = c_e
            vec[b + 3] = s_e
            vec[b + 4] = e_v
        b = 9 + 5 * n_prev
        for r in range(N_SURROUNDING):
            for f in range(SUR_FEATURES):
                vec[b] = o_sur[k, r, f]
                b += 1
        for i in range(n_obs):
            obs[k, i] = vec[i] * scale[i]
    return obs, costs, rewards, errors, out_of_area, arrived
