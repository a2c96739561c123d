"""Compiled (numba) kernels of the batched traffic step: the per-vehicle loops of
:class:`~sb3_dsach.envs.batched_traffic.BatchedTraffic`, scene by scene.

Each kernel runs, for every scene, exactly the arithmetic of the single-scene
:class:`~sb3_dsach.envs.traffic.Traffic` (the same formulas on the same float64 numbers in
the same order, no fast-math, no fused multiply-adds), so the batched env stays equal to N
single envs bit for bit; ``tests/test_env_batched_traffic.py`` checks it for both backends.
The numpy backend of ``BatchedTraffic`` is the readable reference; these loops remove its
per-call overhead (a batched step of 20 scenes is ~1,000 small numpy calls).

Kernels:

* :func:`step_main_road` -- ``Traffic._step_main`` (entries, stable sort by ``lane * K + s``,
  leaders by binary search, IDM, lane-change aborts, MOBIL, ``advance_main``) of every scene.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sb3_dsach.envs.traffic import (
    _K,
    _SQRT_AB,
    ACC_MAX,
    COMFORT_ACC_MAX,
    DISTANCE_WANTED,
    DIR,
    LANE_CHANGE_DELAY,
    LANE_CHANGE_MAX_BRAKING_IMPOSED,
    LANE_CHANGE_MIN_ACC_GAIN,
    LEN,
    MOBIL_CHECK_STEPS,
    NO_LANE_CHANGE_DISTANCE,
    OFF,
    TIME_WANTED,
    TIMER,
    VDES,
    VY,
    V,
    X,
    Y,
)

_INV_SQRT_AB = 1.0 / _SQRT_AB  # as idm_interaction's (1.0 / _SQRT_AB)


@njit(cache=True, inline="always")
def _idm_free(v, v_des):
    """``traffic.idm_free`` of one vehicle."""
    r = v / max(v_des, 0.01)
    r *= r
    r *= r
    return COMFORT_ACC_MAX - COMFORT_ACC_MAX * r


@njit(cache=True, inline="always")
def _idm_interaction(v, distance, v_lead, half_lengths):
    """``traffic.idm_interaction`` of one vehicle."""
    d_star = v * (TIME_WANTED + (v - v_lead) * _INV_SQRT_AB)
    if d_star < 0.0:
        d_star = 0.0
    d_star += DISTANCE_WANTED
    d_star += half_lengths
    d_star /= max(distance, 0.01)
    d_star *= d_star
    d_star *= COMFORT_ACC_MAX
    return d_star


@njit(cache=True, inline="always")
def _bisect_right(a, n, q):
    """``np.searchsorted(a[:n], q, side="right")``."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) >> 1
        if q < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(cache=True)
def step_main_road(
    M,
    m_lane,
    starts,
    steps,
    ego_x,
    ego_y,
    ego_v,
    ego_len,
    ego_vdes,
    ego_in,
    obs_lane,
    obs_s,
    j_box,
    lane_y,
    n,
    inv_lane_width,
    lane_width,
    ego_half_width,
    dt,
    lat_speed,
    inv_lat_tau,
):
    """Advance the main-road vehicles of every scene by dt (``M`` and ``m_lane`` in place).

    ``M`` (fields x vehicles) and ``m_lane`` are scene-major; scene ``k`` is the column range
    ``starts[k]:starts[k + 1]``. ``obs_lane`` holds global lanes ``scene * 2n + lane``.
    """
    n_sc = starts.size - 1
    L = 2 * n
    n_j = j_box.shape[1]
    cap = 0
    for k in range(n_sc):
        cap = max(cap, starts[k + 1] - starts[k])
    cap = 2 * cap + L + obs_s.size
    e_lane = np.empty(cap, np.int64)
    e_s = np.empty(cap)
    e_v = np.empty(cap)
    e_len = np.empty(cap)
    e_vdes = np.empty(cap)
    key = np.empty(cap)
    sk = np.empty(cap)
    nv_cap = max(cap, 1)
    lane_now = np.empty(nv_cap, np.int64)
    s = np.empty(nv_cap)
    acc = np.empty(nv_cap)
    changing = np.empty(nv_cap, np.bool_)
    for k in range(n_sc):
        a = starts[k]
        nv = starts[k + 1] - a
        if nv == 0:
            continue
        # ---- entries (Traffic._entries): vehicles, copies of lane-changing ones, the ego, obstacles
        nch = 0
        for i in range(nv):
            c = a + i
            d = M[DIR, c]
            ln = int(math.floor(M[Y, c] * d * inv_lane_width))
            ln = min(max(ln, 0), n - 1)
            if d < 0.0:
                ln += n
            lane_now[i] = ln
            s[i] = M[X, c] * d
            changing[i] = ln != m_lane[c]
            e_lane[i] = ln
            e_s[i] = s[i]
            e_v[i] = M[V, c]
            e_len[i] = M[LEN, c]
            e_vdes[i] = M[VDES, c]
        q = nv
        for i in range(nv):
            if changing[i]:
                c = a + i
                e_lane[q] = m_lane[c]
                e_s[q] = s[i]
                e_v[q] = M[V, c]
                e_len[q] = M[LEN, c]
                e_vdes[q] = M[VDES, c]
                q += 1
                nch += 1
        if ego_in[k]:
            ey = ego_y[k]
            k_lo = max(int(math.floor(-(ey + ego_half_width) / lane_width)), 0)
            k_hi = min(int(math.floor(-(ey - ego_half_width) / lane_width)), n - 1)
            for ln in range(k_lo, k_hi + 1):
                e_lane[q] = ln
                e_s[q] = ego_x[k]
                e_v[q] = ego_v[k]
                e_len[q] = ego_len[k]
                e_vdes[q] = ego_vdes[k]
                q += 1
        n_real = q
        for o in range(obs_s.size):
            if obs_lane[o] // L == k:
                e_lane[q] = obs_lane[o] - k * L
                e_s[q] = obs_s[o]
                e_v[q] = 0.0
                e_len[q] = 0.0
                e_vdes[q] = 0.0
                q += 1
        n_e = q
        for e in range(n_e):
            key[e] = e_lane[e] * _K + e_s[e]
        order = np.argsort(key[:n_e], kind="mergesort")
        for e in range(n_e):
            sk[e] = key[order[e]]
        # ---- IDM behind the leader(s), lane-change aborts
        for i in range(nv):
            c = a + i
            v = M[V, c]
            length = M[LEN, c]
            ln = lane_now[i]
            idx = _bisect_right(sk, n_e, ln * _K + s[i])
            inter = 0.0
            if idx < n_e:
                ld = order[idx]
                if e_lane[ld] == ln:
                    inter = _idm_interaction(v, e_s[ld] - s[i], e_v[ld], 0.5 * (e_len[ld] + length))
            if changing[i]:
                lt = m_lane[c]
                idx_t = _bisect_right(sk, n_e, lt * _K + s[i])
                ld = order[min(idx_t, n_e - 1)]
                ok_t = idx_t < n_e and e_lane[ld] == lt
                hl_t = 0.5 * (e_len[ld] + length)
                d_t = e_s[ld] - s[i]
                if ok_t:
                    inter = max(inter, _idm_interaction(v, d_t, e_v[ld], hl_t))
                fpos = idx_t - 2
                fol = order[max(fpos, 0)]
                fol_ok = fpos >= 0 and e_lane[fol] == lt and fol < n_real
                if (ok_t and d_t < hl_t) or (fol_ok and s[i] - e_s[fol] < 0.5 * (e_len[fol] + length)):
                    m_lane[c] = ln
            acc[i] = _idm_free(v, M[VDES, c]) - inter
        # ---- MOBIL, once per LANE_CHANGE_DELAY per vehicle
        mobil_now = steps[k] % MOBIL_CHECK_STEPS == 0
        for i in range(nv):
            c = a + i
            M[TIMER, c] += dt
            if not mobil_now or changing[i] or not M[TIMER, c] > LANE_CHANGE_DELAY:
                continue
            M[TIMER, c] = 0.0
            v_i = M[V, c]
            if not v_i >= 1.0:
                continue
            x_i = M[X, c]
            away = True
            for j in range(n_j):
                if not (x_i < j_box[k, j, 0] - NO_LANE_CHANGE_DISTANCE or x_i > j_box[k, j, 1] + NO_LANE_CHANGE_DISTANCE):
                    away = False
            if not away:
                continue
            cur = lane_now[i]
            base = n if cur >= n else 0
            s_i = s[i]
            vdes_i = M[VDES, c]
            len_i = M[LEN, c]
            best_gain = -np.inf
            best_lane = cur
            for side in (-1, 1):
                cand = cur + side
                if not (cand >= base and cand < base + n):
                    continue
                pos = _bisect_right(sk, n_e, cand * _K + s_i)
                pre = order[min(pos, n_e - 1)]
                pre_ok = pos < n_e and e_lane[pre] == cand
                fol_pos = pos - 1
                fol = order[max(fol_pos, 0)]
                fol_ok = fol_pos >= 0 and e_lane[fol] == cand and fol < n_real
                # safety: the new follower must not brake harder than the limit
                hl_f = 0.5 * (len_i + e_len[fol])
                d_f = s_i - e_s[fol]
                a_fol = _idm_free(e_v[fol], e_vdes[fol]) - _idm_interaction(e_v[fol], d_f, v_i, hl_f)
                safe = not fol_ok or a_fol >= -LANE_CHANGE_MAX_BRAKING_IMPOSED
                hl_p = 0.5 * (len_i + e_len[pre])
                d_p = e_s[pre] - s_i
                safe = safe and (not pre_ok or d_p > hl_p)
                safe = safe and (not fol_ok or d_f > hl_f)
                a_new = _idm_free(v_i, vdes_i)
                if pre_ok:
                    a_new = a_new - _idm_interaction(v_i, d_p, e_v[pre], hl_p)
                gain = a_new - acc[i]
                if safe and gain >= LANE_CHANGE_MIN_ACC_GAIN and gain > best_gain:
                    best_gain = gain
                    best_lane = cand
            m_lane[c] = best_lane
        # ---- advance_main
        for i in range(nv):
            c = a + i
            ac = min(max(acc[i], -ACC_MAX), ACC_MAX)
            v_new = max(M[V, c] + ac * dt, 0.0)
            M[V, c] = v_new
            M[X, c] += M[DIR, c] * v_new * dt
            y_target = lane_y[m_lane[c]] + M[OFF, c]
            vy_max = min(0.25 * v_new, lat_speed)
            vy = min(max((y_target - M[Y, c]) * inv_lat_tau, -vy_max), vy_max)
            M[VY, c] = vy
            M[Y, c] += vy * dt
