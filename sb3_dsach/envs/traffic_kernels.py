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
  leaders by binary search, IDM, lane-change aborts, MOBIL, ``advance_main``) of every scene;
* :func:`step_crossing_roads` -- ``Traffic._step_crossing`` without its rng parts (junctions
  entering the window, arrivals: Python, in ``BatchedTraffic``): leaders, gap acceptance and
  holds against ``Traffic._stream_entries``, IDM, and ``Traffic._crossing_obstacles``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sb3_dsach.envs.dynamics import AX_MAX
from sb3_dsach.envs.traffic import (
    _K,
    _SQRT_AB,
    ACC_MAX,
    CBY,
    CCOMMIT,
    CDY,
    CHOLD,
    CLEN,
    COMFORT_ACC_MAX,
    COMMIT_DISTANCE,
    CS,
    CSTOP,
    CV,
    CVDES,
    CWID,
    DIR,
    DISTANCE_WANTED,
    EGO_YIELD_BRAKING,
    JUNCTION_DECISION_STEPS,
    LANE_CHANGE_DELAY,
    LANE_CHANGE_MAX_BRAKING_IMPOSED,
    LANE_CHANGE_MIN_ACC_GAIN,
    LEN,
    MOBIL_CHECK_STEPS,
    NO_LANE_CHANGE_DISTANCE,
    OFF,
    STOP_ROOM,
    STREAM_RANGE,
    TIME_WANTED,
    TIMER,
    VDES,
    VY,
    YIELD_BRAKING,
    V,
    X,
    Y,
)

_INV_SQRT_AB = 1.0 / _SQRT_AB  # as idm_interaction's (1.0 / _SQRT_AB)


@njit(cache=True, error_model="numpy", inline="always")
def _idm_free(v, v_des):
    """``traffic.idm_free`` of one vehicle."""
    r = v / max(v_des, 0.01)
    r *= r
    r *= r
    return COMFORT_ACC_MAX - COMFORT_ACC_MAX * r


@njit(cache=True, error_model="numpy", inline="always")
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


@njit(cache=True, error_model="numpy", inline="always")
def _lane_now(M, c, n, inv_lane_width):
    """``Traffic._lane_now`` of main-road vehicle ``c``: the lane its y is in, within its direction's lanes."""
    d = M[DIR, c]
    ln = min(max(int(math.floor(M[Y, c] * d * inv_lane_width)), 0), n - 1)
    return ln + n if d < 0.0 else ln


@njit(cache=True, error_model="numpy", inline="always")
def _ego_lanes(ey, ego_half_width, lane_width, n):
    """The lanes (first, last) the ego's footprint plus its margin overlaps (``Traffic._entries``)."""
    k_lo = max(int(math.floor(-(ey + ego_half_width) / lane_width)), 0)
    k_hi = min(int(math.floor(-(ey - ego_half_width) / lane_width)), n - 1)
    return k_lo, k_hi


@njit(cache=True, error_model="numpy", inline="always")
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


@njit(cache=True, error_model="numpy")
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
            ln = _lane_now(M, c, n, inv_lane_width)
            lane_now[i] = ln
            s[i] = M[X, c] * M[DIR, c]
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
            k_lo, k_hi = _ego_lanes(ego_y[k], ego_half_width, lane_width, n)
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
                if not (
                    x_i < j_box[k, j, 0] - NO_LANE_CHANGE_DISTANCE
                    or x_i > j_box[k, j, 1] + NO_LANE_CHANGE_DISTANCE
                ):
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


@njit(cache=True, error_model="numpy", inline="always")
def _travel_time(distance, v0, acc, v_max):
    """``traffic.travel_time`` of one (distance, vehicle) pair."""
    v0 = max(v0, 0.0)
    v_top = max(v_max, v0)
    d_acc = (v_top * v_top - v0 * v0) / (2.0 * acc)
    t_acc = (math.sqrt(v0 * v0 + 2.0 * acc * min(distance, d_acc)) - v0) / acc
    rest = max(distance - d_acc, 0.0)
    t_cruise = rest / v_top if rest > 0.0 else 0.0
    return t_acc + t_cruise


@njit(cache=True, error_model="numpy", inline="always")
def _lane_interval(C, c, ml, j_sin, j_abs_cos, lane_y, lane_width):
    """``Traffic._lane_intervals`` of crossing vehicle ``c`` and main lane ``ml``: (lo, hi)."""
    ext = 0.5 * C[CLEN, c] * j_sin + 0.5 * C[CWID, c] * j_abs_cos + 0.5 * lane_width
    sigma = C[CDY, c]
    rel = lane_y[ml] - C[CBY, c]
    a = (rel - ext) / sigma
    b = (rel + ext) / sigma
    return min(a, b), max(a, b)


@njit(cache=True, error_model="numpy")
def step_crossing_roads(
    C,
    c_j,
    c_lane,
    c_starts,
    act,
    steps,
    crossings,
    M,
    m_lane,
    m_starts,
    ego_x,
    ego_y,
    ego_v,
    ego_len,
    ego_vdes,
    ego_in,
    j_x,
    j_sin,
    j_abs_cos,
    j_exit,
    pair_lo,
    pair_hi,
    lane_lo,
    lane_hi,
    lane_y,
    n,
    inv_lane_width,
    lane_width,
    ego_half_width,
    dt,
    gap_margin,
    cross_acc,
    main_acc,
    obstacle_lookahead,
):
    """``Traffic._step_crossing`` between its junction update and its arrivals, for the scenes
    ``act`` (``C`` in place; ``crossings`` counts the vehicles that clear the main road):
    leaders, gap acceptance and holds (every ``JUNCTION_DECISION_STEPS``), IDM, and the
    crossing obstacles of every scene, returned as (global lane ``scene * 2n + lane``, s).

    ``C`` is in ``Traffic._sort_cross``'s order within every scene (column range
    ``c_starts[k]:c_starts[k + 1]``); ``M`` (scene ranges ``m_starts``) is the main road
    before its step.
    """
    n_sc = c_starts.size - 1
    L = 2 * n
    n_j = j_x.shape[1]
    cap_m = 0
    cap_c = 1
    n_obs_cap = 0
    for k in range(n_sc):
        cap_m = max(cap_m, m_starts[k + 1] - m_starts[k])
        cap_c = max(cap_c, c_starts[k + 1] - c_starts[k])
        n_obs_cap += (c_starts[k + 1] - c_starts[k]) * L + n_j * L
    cap_e = 2 * cap_m + L
    # the stream entries of one junction (Traffic._stream_entries)
    e_lane = np.empty(cap_e, np.int64)
    e_x = np.empty(cap_e)
    e_len = np.empty(cap_e)
    e_v = np.empty(cap_e)
    e_vmax = np.empty(cap_e)
    e_dir = np.empty(cap_e)
    e_brake = np.empty(cap_e)
    e_acc = np.empty(cap_e)
    inter = np.empty(cap_c)
    near = np.empty(cap_c, np.bool_)
    on_road = np.empty(cap_c, np.bool_)
    not_cleared = np.empty(cap_c, np.bool_)
    t_in = np.empty(L)
    t_out = np.empty(L)
    s_lo = np.empty(L)
    s_hi = np.empty(L)
    band = np.empty(L, np.bool_)
    obs_lane = np.empty(n_obs_cap, np.int64)
    obs_s = np.empty(n_obs_cap)
    n_obs = 0
    for k in range(n_sc):
        if not act[k]:
            continue
        a = c_starts[k]
        nc = c_starts[k + 1] - a
        if nc == 0:
            continue
        # ---- leaders (the next vehicle of the same crossing lane), candidates
        for i in range(nc):
            c = a + i
            lead_ok = i + 1 < nc and c_j[c + 1] == c_j[c] and c_lane[c + 1] == c_lane[c]
            ld = c + 1 if i + 1 < nc else c
            length = C[CLEN, c]
            s = C[CS, c]
            if lead_ok:
                inter[i] = _idm_interaction(C[CV, c], C[CS, ld] - s, C[CV, ld], 0.5 * (C[CLEN, ld] + length))
            else:
                inter[i] = 0.0
            uncommitted = C[CCOMMIT, c] == 0.0
            nr = uncommitted and s + 0.5 * length >= C[CSTOP, c] - COMMIT_DISTANCE
            near[i] = nr and (not lead_ok or C[CCOMMIT, ld] != 0.0)
            nclr = s - 0.5 * length < j_exit[k, c_j[c], c_lane[c]]
            not_cleared[i] = nclr
            on_road[i] = not uncommitted and nclr
        # ---- decisions, junction by junction (their vehicles are independent)
        if steps[k] % JUNCTION_DECISION_STEPS == 0:
            ma = m_starts[k]
            nv = m_starts[k + 1] - ma
            for j in range(n_j):
                needed = False
                for i in range(nc):
                    if (near[i] or on_road[i]) and c_j[a + i] == j:
                        needed = True
                        break
                if not needed:
                    continue
                lo = j_x[k, j] - STREAM_RANGE
                hi = j_x[k, j] + STREAM_RANGE
                ne = 0
                for copy in range(
                    2
                ):  # the vehicles in their present lane, then the copies of lane-changing ones
                    for i in range(nv):
                        c = ma + i
                        xv = M[X, c]
                        if not (xv > lo and xv < hi):
                            continue
                        ln = _lane_now(M, c, n, inv_lane_width)
                        if copy == 1:
                            if ln == m_lane[c]:
                                continue
                            ln = m_lane[c]
                        e_lane[ne] = ln
                        e_x[ne] = xv
                        e_len[ne] = M[LEN, c]
                        e_v[ne] = M[V, c]
                        e_vmax[ne] = max(M[VDES, c], M[V, c])
                        e_dir[ne] = M[DIR, c]
                        e_brake[ne] = YIELD_BRAKING
                        e_acc[ne] = COMFORT_ACC_MAX
                        ne += 1
                ex = ego_x[k]
                if ego_in[k] and ex > lo and ex < hi:
                    k_lo, k_hi = _ego_lanes(ego_y[k], ego_half_width, lane_width, n)
                    for ln in range(k_lo, k_hi + 1):
                        e_lane[ne] = ln
                        e_x[ne] = ex
                        e_len[ne] = ego_len[k]
                        e_v[ne] = max(ego_v[k], 0.0)
                        e_vmax[ne] = max(ego_v[k], ego_vdes[k])
                        e_dir[ne] = 1.0
                        e_brake[ne] = EGO_YIELD_BRAKING
                        e_acc[ne] = AX_MAX
                        ne += 1
                for i in range(nc):
                    c = a + i
                    if not ((near[i] or on_road[i]) and c_j[c] == j):
                        continue
                    if ne == 0:  # no stream near the junction
                        if near[i]:
                            C[CCOMMIT, c] = 1.0
                        C[CHOLD, c] = np.inf
                        continue
                    # Traffic._conflict_times of this vehicle against every entry
                    s = C[CS, c]
                    v = C[CV, c]
                    v_des = C[CVDES, c]
                    lc = c_lane[c]
                    for ml in range(L):
                        lo_l, hi_l = _lane_interval(
                            C, c, ml, j_sin[k, j], j_abs_cos[k, j], lane_y, lane_width
                        )
                        s_lo[ml] = lo_l
                        s_hi[ml] = hi_l
                        t_in[ml] = _travel_time(max(lo_l - s, 0.0), v, COMFORT_ACC_MAX, v_des)
                        t_out[ml] = _travel_time(max(hi_l - s, 0.0), v, cross_acc, v_des)
                    held = math.isfinite(C[CHOLD, c])
                    mm = gap_margin if held else 0.5 * gap_margin
                    accepts = True
                    hold = np.inf
                    for e in range(ne):
                        el = e_lane[e]
                        d_out = s_hi[el] - s
                        p_lo = pair_lo[k, j, lc, el]
                        p_hi = pair_hi[k, j, lc, el]
                        half = 0.5 * e_len[e]
                        if e_dir[e] > 0.0:
                            a_in = p_lo - (e_x[e] + half)
                            a_out = p_hi - (e_x[e] - half)
                        else:
                            a_in = (e_x[e] - half) - p_hi
                            a_out = (e_x[e] + half) - p_lo
                        ev = e_v[e]
                        ratio = ev / max(e_vmax[e], 0.01)
                        ratio *= ratio
                        acc = max(e_acc[e] * (1.0 - ratio * ratio), min(main_acc, e_acc[e]))
                        t_arr = _travel_time(max(a_in, 0.0), ev, acc, e_vmax[e])
                        t_clear = max(a_out, 0.0) / max(ev, 0.5) if ev > 0.5 else np.inf
                        relevant = d_out > 0.0 and a_out > 0.0
                        if near[i]:  # Traffic._accepts_gap
                            ok = (
                                t_arr >= t_out[el] + gap_margin
                                or t_clear <= t_in[el] - gap_margin
                                or not relevant
                            )
                            accepts = accepts and ok
                        else:  # Traffic._update_holds
                            can_stop = a_in > ev * ev / (2.0 * e_brake[e]) + STOP_ROOM
                            if (
                                relevant
                                and s_lo[el] > s - 0.5
                                and t_arr < t_out[el] + mm
                                and t_clear > t_in[el] - mm
                                and not can_stop
                            ):
                                hold = min(hold, s_lo[el])
                    if near[i]:
                        if accepts:
                            C[CCOMMIT, c] = 1.0
                    elif held and math.isfinite(hold):
                        C[CHOLD, c] = min(C[CHOLD, c], hold)
                    else:
                        C[CHOLD, c] = hold
        # ---- stop lines, holds, IDM
        for i in range(nc):
            c = a + i
            v = C[CV, c]
            s = C[CS, c]
            length = C[CLEN, c]
            it = inter[i]
            if C[CCOMMIT, c] == 0.0:  # the stop line is a standing leader
                it = max(it, _idm_interaction(v, C[CSTOP, c] + DISTANCE_WANTED - s, 0.0, 0.5 * length))
            elif math.isfinite(C[CHOLD, c]):  # a committed vehicle waits before a lane it cannot enter safely
                d_hold = C[CHOLD, c] - s + DISTANCE_WANTED + 0.5 * length
                it = max(it, _idm_interaction(v, d_hold, 0.0, 0.5 * length))
            inter[i] = it
        for i in range(nc):
            c = a + i
            length = C[CLEN, c]
            ac = _idm_free(C[CV, c], C[CVDES, c]) - inter[i]
            ac = min(max(ac, -ACC_MAX), ACC_MAX)
            v_new = max(C[CV, c] + ac * dt, 0.0)
            C[CV, c] = v_new
            C[CS, c] += v_new * dt
            if not_cleared[i] and C[CS, c] - 0.5 * length >= j_exit[k, c_j[c], c_lane[c]]:
                crossings[k] += 1
            if C[CS, c] + 0.5 * length > C[CSTOP, c] + 1.0:  # overran the line
                C[CCOMMIT, c] = 1.0
        # ---- Traffic._crossing_obstacles: the lane bands busy vehicles are (about to be) in,
        # and each one's own crossing lane's conflict area in them
        for j in range(n_j):
            for ml in range(L):
                band[ml] = False
            for i in range(nc):
                c = a + i
                if c_j[c] != j or not (C[CCOMMIT, c] > 0.0):
                    continue
                s = C[CS, c]
                if not (s - 0.5 * C[CLEN, c] < j_exit[k, j, c_lane[c]]):
                    continue
                reach = min(s + C[CV, c] * obstacle_lookahead + 1.0, C[CHOLD, c])
                lc = c_lane[c]
                for ml in range(L):
                    lo_l, hi_l = _lane_interval(C, c, ml, j_sin[k, j], j_abs_cos[k, j], lane_y, lane_width)
                    if reach > lo_l and s < hi_l:
                        band[ml] = True
                        obs_lane[n_obs] = k * L + ml
                        obs_s[n_obs] = pair_lo[k, j, lc, ml] if ml < n else -pair_hi[k, j, lc, ml]
                        n_obs += 1
            for ml in range(L):
                if band[ml]:
                    obs_lane[n_obs] = k * L + ml
                    obs_s[n_obs] = lane_lo[k, j, ml] if ml < n else -lane_hi[k, j, ml]
                    n_obs += 1
    return obs_lane[:n_obs].copy(), obs_s[:n_obs].copy()


@njit(cache=True, error_model="numpy", inline="always")
def _window_stat(g, xv, vv, has, x_min, v_min, x_max, v_max):
    """One entry of a (scene, lane) group: the smallest / largest x, the speed at the first of each."""
    if not has[g]:
        has[g] = True
        x_min[g] = x_max[g] = xv
        v_min[g] = v_max[g] = vv
        return
    if xv < x_min[g]:
        x_min[g] = xv
        v_min[g] = vv
    if xv > x_max[g]:
        x_max[g] = xv
        v_max[g] = vv


@njit(cache=True, error_model="numpy")
def stream_window(
    M, m_lane, starts, phase, ego_x, ego_y, ego_v, ego_in, behind, ahead, n, inv_lane_width, lane_width
):
    """The bookkeeping of ``Traffic._stream`` for the scenes ``phase``, before any rng call.

    Returns ``(out, has, x_min, v_min, x_max, v_max)``: the vehicles that left the window
    (to remove), and per (scene, lane) group (flattened ``scene * 2n + lane``) whether it has
    an entry (a vehicle in its target or present lane, the ego in its lane), the smallest and
    largest x and the speed of the first entry (vehicles in storage order, then the ego) at each.
    """
    n_sc = starts.size - 1
    L = 2 * n
    out = np.zeros(M.shape[1], np.bool_)
    has = np.zeros(n_sc * L, np.bool_)
    x_min = np.full(n_sc * L, np.inf)
    x_max = np.full(n_sc * L, -np.inf)
    v_min = np.zeros(n_sc * L)
    v_max = np.zeros(n_sc * L)
    for k in range(n_sc):
        if not phase[k]:
            continue
        lo = ego_x[k] - behind
        hi = ego_x[k] + ahead
        for c in range(starts[k], starts[k + 1]):
            xv = M[X, c]
            if xv < lo or xv > hi:
                out[c] = True
                continue
            ln = _lane_now(M, c, n, inv_lane_width)
            lt = m_lane[c]
            _window_stat(k * L + lt, xv, M[V, c], has, x_min, v_min, x_max, v_max)
            if ln != lt:
                _window_stat(k * L + ln, xv, M[V, c], has, x_min, v_min, x_max, v_max)
        if ego_in[k]:
            ln = min(max(int(math.floor(-ego_y[k] / lane_width)), 0), n - 1)
            _window_stat(k * L + ln, ego_x[k], ego_v[k], has, x_min, v_min, x_max, v_max)
    return out, has, x_min, v_min, x_max, v_max
