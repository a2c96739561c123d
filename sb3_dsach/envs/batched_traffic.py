"""The traffic of N independent multilane-v0 scenes, stepped in one pass.

Two implementations of the per-vehicle work, the same traffic bit for bit: ``backend="numba"``
(the default) runs it compiled, scene by scene (:mod:`sb3_dsach.envs.traffic_kernels`: the
single-scene ``Traffic`` arithmetic as loops); ``backend="numpy"`` (described below) runs it as
vectorised numpy over all scenes at once. What draws random numbers (spawning, arrivals,
junctions entering the window) is Python in both, in ``Traffic``'s order of rng calls.

:class:`BatchedTraffic` takes N :class:`~sb3_dsach.envs.traffic.Traffic` objects (built and
populated by ``MultiLaneEnv._reset``, all from the same config) and keeps the vehicles of
all scenes in one set of arrays: main-road vehicles ``M`` (rows as ``Traffic.main``) with
their scene ``m_sc`` and target lane ``m_lane``, crossing vehicles ``C`` (rows as
``Traffic.cross``) with ``c_sc``, ``c_j``, ``c_lane``. Both are scene-major, and within a
scene in the storage order of that scene's ``Traffic``, so every per-scene view is a
contiguous slice in the order ``Traffic`` would give.

Each step is bit-for-bit what ``Traffic.step`` does for every scene (same formulas on the
same numbers, element by element):

* neighbour search: one sort of the main-road entries of all scenes (vehicles, the copies of
  lane-changing vehicles, the egos, the crossing obstacles) by ``(scene * n_lanes + lane) * K
  + s``, accepted when it is strictly increasing in (scene, ``Traffic``'s key ``lane * K + s``)
  (then it is exactly ``Traffic``'s order in every scene, and leaders never cross scenes);
  otherwise (repeated or too close keys) a stable sort by the complex key
  ``scene + 1j * (lane * K + s)`` (numpy orders complex numbers lexicographically). A
  vehicle's leader is the next entry of the sorted order; MOBIL's queries use
  ``searchsorted`` with the complex keys;
* per-scene phases (MOBIL every ``MOBIL_CHECK_STEPS``, junction decisions every
  ``JUNCTION_DECISION_STEPS``, spawn checks every ``spawn_check_interval``) are gathered per
  vehicle from each scene's step counter;
* junction decisions: every deciding crossing vehicle is paired with the stream entries of
  its own (scene, junction) (entries sorted by group, pairs by ``repeat``), the per-pair
  conflict times are ``Traffic._conflict_times``'s formulas, and the per-vehicle "every
  pair accepts" / "smallest hold" reductions are ``bincount`` / ``minimum.at``;
* crossing obstacles for all busy crossing vehicles at once.

Randomness stays per scene and in ``Traffic``'s order: each scene's rng (and its batch of
drawn vehicles ``_draws``) lives in its ``Traffic`` object; a vectorised pre-check decides
which scenes / lanes / junction lanes need a draw this step (a pending vehicle enters, a
lane is empty, a crossing arrival is due, a junction enters or leaves the window), and only
those run Python code, with the same sequence of rng calls as ``Traffic``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sb3_dsach.envs.dynamics import AX_MAX
from sb3_dsach.envs.observation_kernels import vehicles_near as _vehicles_near_kernel
from sb3_dsach.envs.traffic import (
    _K,
    ACC_MAX,
    CBX,
    CBY,
    CCOMMIT,
    CDX,
    CDY,
    CHEAD,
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
    JUNCTION_WINDOW_MARGIN,
    LANE_CHANGE_DELAY,
    LANE_CHANGE_MAX_BRAKING_IMPOSED,
    LANE_CHANGE_MIN_ACC_GAIN,
    LEN,
    MOBIL_CHECK_STEPS,
    N_CROSS_FIELDS,
    N_MAIN_FIELDS,
    NO_LANE_CHANGE_DISTANCE,
    OFF,
    STOP_ROOM,
    STREAM_RANGE,
    TIMER,
    VDES,
    VY,
    WID,
    YIELD_BRAKING,
    Traffic,
    V,
    X,
    Y,
    advance_main,
    crossing_row,
    idm_acceleration,
    idm_free,
    idm_interaction,
)
from sb3_dsach.envs.traffic_kernels import step_crossing_roads, step_main_road, stream_window

_any = np.logical_or.reduce
_NO_INT = np.zeros(0, dtype=np.int64)
_NO_FLOAT = np.zeros(0)

# config-derived attributes that must be equal in all scenes
_SHARED = (
    "dt",
    "n_lanes",
    "behind",
    "ahead",
    "spawn_interval",
    "lat_speed",
    "lat_tau",
    "gap_margin",
    "cross_acc",
    "main_acc",
    "obstacle_lookahead",
    "ego_half_width",
    "cross_length",
)


_ZERO = np.zeros(1, dtype=np.int64)

#: the implementations of the per-vehicle loops (see ``BatchedTraffic``'s ``backend``)
BACKENDS = ("numba", "numpy")


def _group_firsts(groups: np.ndarray) -> np.ndarray:
    """Start positions of the runs of equal values of a sorted array."""
    if not groups.size:
        return _NO_INT
    return np.concatenate((_ZERO, np.flatnonzero(groups[1:] != groups[:-1]) + 1))


class BatchedTraffic:
    """Main-road and crossing traffic of N scenes in one set of arrays (see the module doc).

    :param scenes: N freshly built and populated ``Traffic`` objects of the same config; this
        object takes ownership of their state (their rng, drawn vehicles, flows, junctions).
    :param backend: ``"numba"`` (default): the per-vehicle loops compiled
        (:mod:`sb3_dsach.envs.traffic_kernels`); ``"numpy"``: the vectorised reference. Both
        give the same traffic bit for bit.
    """

    #: always take the slower exact path of the main-road sort (the complex key; tests)
    exact_sort_only = False
    #: steps whose main-road sort took the exact path (diagnostics)
    n_exact_sorts = 0

    def __init__(self, scenes: Sequence[Traffic], backend: str = "numba") -> None:
        scenes = list(scenes)
        if not scenes:
            raise ValueError("BatchedTraffic needs at least one scene")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        t0 = scenes[0]
        for name in _SHARED:
            setattr(self, name, getattr(t0, name))
        g0 = t0.geometry
        self.lanes = g0.lanes
        self.lane_width = g0.lane_width
        self.half_width = g0.half_width
        self.lane_y = t0.lane_y.copy()
        self.lane_dir = t0.lane_dir.copy()
        self._lane_dir_list = self.lane_dir.tolist()
        self.n_junctions = len(g0.junctions)
        self.n_scenes = n_sc = len(scenes)
        self._scene_bounds = np.arange(n_sc + 1)
        self._io_acc = np.array([COMFORT_ACC_MAX, self.cross_acc])[:, None]
        L, J = self.n_lanes, self.n_junctions
        self._tr: list[Traffic] = [t0] * n_sc
        self.flow = np.zeros((n_sc, L))
        self.cross_flow = np.zeros((n_sc, J, L))
        self.next_arrival = np.zeros((n_sc, J, L))
        self.active = np.zeros((n_sc, J), dtype=bool)
        self.j_x = np.zeros((n_sc, J))
        self.j_sin = np.zeros((n_sc, J))
        self.j_abs_cos = np.zeros((n_sc, J))
        self.j_exit = np.zeros((n_sc, J, L))
        self.j_box = np.zeros((n_sc, J, 2))
        self.pair_lo = np.zeros((n_sc, J, L, L))
        self.pair_hi = np.zeros((n_sc, J, L, L))
        self.lane_lo = np.zeros((n_sc, J, L))
        self.lane_hi = np.zeros((n_sc, J, L))
        self.crossing_enabled = np.zeros(n_sc, dtype=bool)
        self.streaming = np.zeros(n_sc, dtype=bool)
        self.time = np.zeros(n_sc)
        self.steps = np.zeros(n_sc, dtype=np.int64)
        self._crossings = np.zeros(n_sc, dtype=np.int64)
        self.ego_y = np.zeros(n_sc)
        self.ego_v = np.zeros(n_sc)
        self.ego_in = np.zeros(n_sc, dtype=bool)
        # mirror of each scene's Traffic._next (the vehicle waiting at each (lane, edge)): its spacing
        self.pend_sp = np.zeros((n_sc, L, 2))
        self.pend_ok = np.zeros((n_sc, L, 2), dtype=bool)
        self.cdirty = np.zeros(n_sc, dtype=bool)
        self._obs = (_NO_INT, _NO_FLOAT)  # crossing obstacles: (global lane, s)
        mains, crosses = [], []
        for k, tr in enumerate(scenes):
            mains.append(self._import(k, tr))
            crosses.append(self._import_cross(k, tr))
        self.M = np.concatenate([m for m, _ in mains], axis=1)
        self.m_lane = np.concatenate([lane for _, lane in mains])
        self.m_sc = np.concatenate([np.full(m.shape[1], k, dtype=np.int64) for k, (m, _) in enumerate(mains)])
        self.C = np.concatenate([c[0] for c in crosses], axis=1)
        self.c_j = np.concatenate([c[1] for c in crosses])
        self.c_lane = np.concatenate([c[2] for c in crosses])
        self.c_sc = np.concatenate([np.full(c[0].shape[1], k, dtype=np.int64) for k, c in enumerate(crosses)])

    # ------------------------------------------------------------------ scene import / export
    def _import(self, k: int, tr: Traffic) -> tuple[np.ndarray, np.ndarray]:
        """Per-scene bookkeeping of ``tr`` into row ``k``; returns its main-road arrays."""
        for name in _SHARED:
            if getattr(tr, name) != getattr(self, name):
                raise ValueError(
                    f"scene {k}: {name} = {getattr(tr, name)!r} differs from {getattr(self, name)!r}"
                )
        g = tr.geometry
        if (g.lanes, g.lane_width, len(g.junctions)) != (self.lanes, self.lane_width, self.n_junctions):
            raise ValueError(f"scene {k}: lanes, lane width or junction count differs from scene 0")
        self._tr[k] = tr
        self.flow[k] = tr.flow
        self.cross_flow[k] = tr.cross_flow
        self.next_arrival[k] = tr.next_arrival
        self.active[k] = tr.active
        js = g.junctions
        J_ = len(js)
        if js:
            self.j_x[k] = [jn.x for jn in js]
            self.j_sin[k] = [jn.sin for jn in js]
            self.j_abs_cos[k] = [abs(jn.cos) for jn in js]
            self.j_exit[k] = tr._j_exit
            self.j_box[k] = tr._j_box
            self.pair_lo[k] = [jn.pair_conflict_lo for jn in js]
            self.pair_hi[k] = [jn.pair_conflict_hi for jn in js]
            self.lane_lo[k] = [jn.lane_conflict_lo for jn in js]
            self.lane_hi[k] = [jn.lane_conflict_hi for jn in js]
        self.crossing_enabled[k] = tr.crossing_enabled
        self.streaming[k] = tr.streaming
        self.time[k] = tr.time
        self.steps[k] = tr.steps
        self._crossings[k] = tr.crossings
        self.ego_y[k] = tr._ego_y
        self.ego_v[k] = tr._ego_v
        self.ego_in[k] = tr._ego_in_lanes
        self._mirror_pending(k, tr)
        self.cdirty[k] = tr._cross_dirty
        # along the entry's travel: a main lane k >= n is oncoming, its conflict areas mirrored
        # (lo, hi) -> (-hi, -lo), so that a_in = lo' - front' and a_out = hi' - rear' in every lane
        back = np.arange(self.n_lanes) >= self.lanes
        self._pair_lo_d = np.where(back, -self.pair_hi, self.pair_lo).ravel()
        pair_hi_d = np.where(back, -self.pair_lo, self.pair_hi)
        self._pair_hi_d = pair_hi_d.ravel()
        self._pair_hi_d_max = (pair_hi_d.max(axis=2) if J_ else pair_hi_d.sum(axis=2)).ravel()
        if tr.crossing_enabled and tr._obstacles[0].size:
            raise ValueError(
                f"scene {k}: a Traffic with crossing obstacles already computed is not supported"
            )
        return tr.main.copy(), tr.lane.copy()

    @staticmethod
    def _import_cross(k: int, tr: Traffic) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return tr.cross.copy(), tr.cross_j.copy(), tr.cross_lane.copy()

    def _seg(self, sc: np.ndarray, k: int) -> slice:
        return slice(int(sc.searchsorted(k, side="left")), int(sc.searchsorted(k, side="right")))

    def _set_cross_segment(self, k: int, cross: np.ndarray, cj: np.ndarray, cl: np.ndarray) -> None:
        seg = self._seg(self.c_sc, k)
        a, b = seg.start, seg.stop
        self.C = np.concatenate([self.C[:, :a], cross, self.C[:, b:]], axis=1)
        self.c_j = np.concatenate([self.c_j[:a], cj, self.c_j[b:]])
        self.c_lane = np.concatenate([self.c_lane[:a], cl, self.c_lane[b:]])
        self.c_sc = np.concatenate([self.c_sc[:a], np.full(cross.shape[1], k, dtype=np.int64), self.c_sc[b:]])

    def _export_cross(self, k: int, tr: Traffic) -> None:
        seg = self._seg(self.c_sc, k)
        tr.cross = self.C[:, seg].copy()
        tr.cross_j = self.c_j[seg].copy()
        tr.cross_lane = self.c_lane[seg].copy()
        tr._cross_dirty = bool(self.cdirty[k])
        tr.active = self.active[k].copy()
        tr.next_arrival = self.next_arrival[k].copy()
        tr.time = float(self.time[k])
        tr.steps = int(self.steps[k])

    def replace(self, k: int, traffic: Traffic) -> None:
        """Scene ``k`` starts a new episode with ``traffic`` (freshly built and populated)."""
        main, lane = self._import(k, traffic)
        seg = self._seg(self.m_sc, k)
        a, b = seg.start, seg.stop
        self.M = np.concatenate([self.M[:, :a], main, self.M[:, b:]], axis=1)
        self.m_lane = np.concatenate([self.m_lane[:a], lane, self.m_lane[b:]])
        self.m_sc = np.concatenate([self.m_sc[:a], np.full(main.shape[1], k, dtype=np.int64), self.m_sc[b:]])
        self._set_cross_segment(k, *self._import_cross(k, traffic))
        lanes, s = self._obs
        keep = lanes // self.n_lanes != k
        self._obs = (lanes[keep], s[keep])

    def scene(self, k: int) -> Traffic:
        """Scene ``k``'s ``Traffic`` object with its current state written back (copies of the arrays)."""
        tr = self._tr[k]
        seg = self._seg(self.m_sc, k)
        tr.main = self.M[:, seg].copy()
        tr.lane = self.m_lane[seg].copy()
        self._export_cross(k, tr)
        if not tr._cross_dirty:
            lane_id = tr.cross_j * self.n_lanes + tr.cross_lane
            tr._cross_lead = np.minimum(np.arange(1, lane_id.size + 1), max(lane_id.size - 1, 0))
            tr._cross_lead_ok = np.append(lane_id[1:] == lane_id[:-1], False)
        tr.crossings = int(self._crossings[k])
        tr._ego_y = float(self.ego_y[k])
        tr._ego_v = float(self.ego_v[k])
        tr._ego_in_lanes = bool(self.ego_in[k])
        lanes, s = self._obs
        mine = lanes // self.n_lanes == k
        tr._obstacles = (lanes[mine] - k * self.n_lanes, s[mine])
        return tr

    # ------------------------------------------------------------------ sizes / views
    def n_vehicles(self) -> np.ndarray:
        n = self.n_scenes
        return np.bincount(self.m_sc, minlength=n) + np.bincount(self.c_sc, minlength=n)

    def crossings(self) -> np.ndarray:
        return self._crossings.copy()

    def vehicles_near(self, ego_x: np.ndarray, radius: float) -> tuple[np.ndarray, ...]:
        """(scene, x, y, heading, speed, length, width, direction, pending) of the traffic within
        ``radius`` of each scene's ``ego_x`` (as ``Traffic.vehicles((x - r, x + r), kinds_for_ego_x=x)``),
        all scenes concatenated in scene order."""
        ego_x = np.asarray(ego_x, dtype=np.float64)
        lo, hi = ego_x - radius, ego_x + radius
        M, sc = self.M, self.m_sc
        x = M[X]
        msel = (x > lo[sc]) & (x < hi[sc])
        mm = M[:, msel]
        msc = sc[msel]
        heading = np.arctan2(mm[VY], mm[V] * mm[DIR])
        speed = np.hypot(mm[V], mm[VY])
        C = self.C
        if not C.shape[1]:
            return (
                msc,
                mm[X],
                mm[Y],
                heading,
                speed,
                mm[LEN],
                mm[WID],
                mm[DIR],
                np.zeros(msc.size, dtype=bool),
            )
        cx = C[CBX] + C[CS] * C[CDX]
        csc_all = self.c_sc
        csel = (cx > lo[csc_all]) & (cx < hi[csc_all])
        cc = C[:, csel]
        csc, cj, cl = csc_all[csel], self.c_j[csel], self.c_lane[csel]
        cy = cc[CBY] + cc[CS] * cc[CDY]
        pending = (cc[CS] - 0.5 * cc[CLEN] < self.j_exit[csc, cj, cl]) & (self.j_box[csc, cj, 1] > ego_x[csc])
        scene = np.concatenate([msc, csc])
        order = scene.argsort(kind="stable")
        return (
            scene[order],
            np.concatenate([mm[X], cx[csel]])[order],
            np.concatenate([mm[Y], cy])[order],
            np.concatenate([heading, cc[CHEAD]])[order],
            np.concatenate([speed, cc[CV]])[order],
            np.concatenate([mm[LEN], cc[CLEN]])[order],
            np.concatenate([mm[WID], cc[CWID]])[order],
            np.concatenate([mm[DIR], np.zeros(csc.size)])[order],
            np.concatenate([np.zeros(msc.size, dtype=bool), pending])[order],
        )

    def vehicles_near_compiled(self, ego_x: np.ndarray, radius: float) -> tuple[np.ndarray, ...]:
        """:meth:`vehicles_near` by :func:`~sb3_dsach.envs.observation_kernels.vehicles_near`
        (``math.atan2`` / ``math.hypot`` for the main road's headings and speeds: equal to numpy's
        or one bit apart)."""
        bounds = self._scene_bounds
        return _vehicles_near_kernel(
            np.ascontiguousarray(self.M), self.m_sc.searchsorted(bounds), np.ascontiguousarray(self.C),
            self.c_j, self.c_lane, self.c_sc.searchsorted(bounds), self.j_exit, self.j_box,
            np.asarray(ego_x, dtype=np.float64), float(radius),
        )  # fmt: skip

    # ------------------------------------------------------------------ stepping
    def step(self, x, y, v_along, u, length, v_des) -> None:
        """Advance every scene by dt: for scene k ``set_ego(y[k], u[k]); step((x[k], y[k], v_along[k], length[k], v_des[k]))``."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        v_along = np.asarray(v_along, dtype=np.float64)
        length = np.asarray(length, dtype=np.float64)
        v_des = np.asarray(v_des, dtype=np.float64)
        # set_ego
        self.ego_y = y.copy()
        self.ego_v = np.array(u, dtype=np.float64)
        self.ego_in = ego_in = (-self.half_width <= y) & (y <= 0.0)
        self.time += self.dt
        self.steps += 1
        phase = self.streaming & (self.steps % self.spawn_interval == 0)
        if self.backend == "numba":
            if not self.M.flags.c_contiguous:  # fancy-indexed columns can come out F-ordered
                self.M = np.ascontiguousarray(self.M)
            ego = (x, y, v_along, length, v_des, ego_in)
            if _any(self.crossing_enabled):
                self._step_crossing(x, phase, None, ego)
            if self.M.shape[1]:
                self._step_main_compiled(*ego)
        else:
            pool = self._pool(x, y, v_along, length, v_des, ego_in)
            if _any(self.crossing_enabled):
                self._step_crossing(x, phase, pool)
            if self.M.shape[1]:
                self._step_main(pool)
        if _any(phase):
            self._stream(x, phase)

    def _pool(self, x, y, v_along, length, v_des, ego_in):
        """Main-road entries of all scenes (Traffic._entries without the obstacles, which come later
        in the step): every vehicle in its present lane, a lane-changing one also in its target lane,
        the ego in every lane its footprint (plus a margin) overlaps, scene by scene in Traffic's order."""
        m = self.M
        sc = self.m_sc
        n = self.lanes
        lane_t = self.m_lane
        direction = m[DIR]
        lane_now = np.floor(m[Y] * direction * (-1.0 / self.lane_width)).astype(np.int64)
        np.minimum(np.maximum(lane_now, 0, out=lane_now), n - 1, out=lane_now)
        lane_now += (direction < 0.0) * n
        ch = (lane_now != lane_t).nonzero()[0]
        xm, v, length_m, vdes_m = m[X], m[V], m[LEN], m[VDES]
        ego_sc = ego_in.nonzero()[0]
        if ego_sc.size:
            w, hw = self.lane_width, self.ego_half_width
            ys = y[ego_sc]
            k_lo = np.maximum(np.floor(-(ys + hw) / w).astype(np.int64), 0)
            k_hi = np.minimum(np.floor(-(ys - hw) / w).astype(np.int64), n - 1)
            count = k_hi - k_lo + 1
            rows = np.repeat(np.arange(count.size), count)
            start = np.cumsum(count) - count
            e_k = ego_sc[rows]
            p_sc = np.concatenate([sc, sc[ch], e_k])
            p_lane = np.concatenate([lane_now, lane_t[ch], k_lo[rows] + (np.arange(rows.size) - start[rows])])
            p_x = np.concatenate([xm, xm[ch], x[e_k]])
            p_v = np.concatenate([v, v[ch], v_along[e_k]])
            p_len = np.concatenate([length_m, length_m[ch], length[e_k]])
            p_vdes = np.concatenate([vdes_m, vdes_m[ch], v_des[e_k]])
            p_dir = np.concatenate([direction, direction[ch], np.ones(rows.size)])
        else:
            p_sc = np.concatenate([sc, sc[ch]])
            p_lane = np.concatenate([lane_now, lane_t[ch]])
            p_x = np.concatenate([xm, xm[ch]])
            p_v = np.concatenate([v, v[ch]])
            p_len = np.concatenate([length_m, length_m[ch]])
            p_vdes = np.concatenate([vdes_m, vdes_m[ch]])
            p_dir = np.concatenate([direction, direction[ch]])
        n_veh = sc.size
        return {
            "lane_now": lane_now,
            "ch": ch,
            "n_veh": n_veh,
            "sc": p_sc,
            "lane": p_lane,
            "x": p_x,
            "v": p_v,
            "len": p_len,
            "vdes": p_vdes,
            "dir": p_dir,
            "ego_from": n_veh + ch.size,
        }

    # ------------------------------------------------------------------ main road
    def _step_main_compiled(self, x, y, v_along, length, v_des, ego_in) -> None:
        """``_step_main`` by :func:`~sb3_dsach.envs.traffic_kernels.step_main_road` (scene by scene)."""
        obs_lane, obs_s = self._obs
        step_main_road(
            self.M,
            self.m_lane,
            self.m_sc.searchsorted(self._scene_bounds),
            self.steps,
            x,
            y,
            v_along,
            length,
            v_des,
            ego_in,
            obs_lane,
            obs_s,
            self.j_box,
            self.lane_y,
            self.lanes,
            -1.0 / self.lane_width,
            self.lane_width,
            self.ego_half_width,
            self.dt,
            self.lat_speed,
            1.0 / self.lat_tau,
        )

    def _step_main(self, pool) -> None:
        m = self.M
        dt = self.dt
        L = self.n_lanes
        sc = self.m_sc
        lane_now, ch, nv = pool["lane_now"], pool["ch"], pool["n_veh"]
        direction = m[DIR]
        s = m[X] * direction
        v, v_des_m, length_m = m[V], m[VDES], m[LEN]
        n_real = pool["sc"].size
        obs_lane, obs_s = self._obs
        if obs_s.size:
            zeros = np.zeros(obs_s.size)
            e_sc = np.concatenate([pool["sc"], obs_lane // L])
            e_loc = np.concatenate([pool["lane"], obs_lane % L])
            e_s = np.concatenate([pool["x"] * pool["dir"], obs_s])
            e_v = np.concatenate([pool["v"], zeros])
            e_len = np.concatenate([pool["len"], zeros])
            e_vdes = np.concatenate([pool["vdes"], zeros])
        else:
            e_sc, e_loc, e_v, e_len, e_vdes = pool["sc"], pool["lane"], pool["v"], pool["len"], pool["vdes"]
            e_s = pool["x"] * pool["dir"]
        e_lane = e_sc * L + e_loc
        n_e = e_sc.size
        # Traffic sorts each scene's entries by its key lane * K + s (stable); here the scenes are
        # sorted at once by a float key (global lane) * K + s, accepted when the order it gives is
        # strictly increasing in (scene, Traffic's key): then it is the only such order. Otherwise
        # (keys that are equal, or too close for the coarser float key) a stable sort by the complex
        # key scene + 1j * (Traffic's key), which numpy orders lexicographically.
        l_key = e_loc * _K + e_s
        order = (e_lane * _K + e_s).argsort()
        ls = l_key[order]
        ss = e_sc[order]
        unique = not self.exact_sort_only and bool(
            np.logical_and.reduce((ls[1:] > ls[:-1]) | (ss[1:] != ss[:-1]))
        )
        sorted_key = None
        if not unique:
            self.n_exact_sorts += 1
            key = np.empty(n_e, dtype=np.complex128)
            key.real = e_sc
            key.imag = l_key
            order = key.argsort(kind="stable")
            sorted_key = key[order]

        def leader(q_sc: np.ndarray, q_lane: np.ndarray, q_s: np.ndarray):
            nonlocal sorted_key
            if sorted_key is None:
                sorted_key = np.empty(n_e, dtype=np.complex128)
                sorted_key.real = ss
                sorted_key.imag = ls
            q = np.empty(q_sc.size, dtype=np.complex128)
            q.real = q_sc
            q.imag = q_lane * _K + q_s
            idx = sorted_key.searchsorted(q, side="right")
            ok = idx < n_e
            lead = order[np.minimum(idx, n_e - 1)]
            ok &= e_lane[lead] == q_sc * L + q_lane
            return lead, ok, idx

        # every vehicle (and the copy of a lane-changing one) is an entry with its query's key: with
        # no repeated keys its leader is the next entry in the sorted order
        nch = ch.size
        if unique:
            inv = np.empty(n_e, dtype=np.int64)
            inv[order] = np.arange(n_e)
            idx_all = inv[: nv + nch] + 1
        else:
            q = np.empty(nv + nch, dtype=np.complex128)
            q.real = e_sc[: nv + nch]
            q.imag = l_key[: nv + nch]
            idx_all = sorted_key.searchsorted(q, side="right")
        lead_all = order[np.minimum(idx_all, n_e - 1)]
        ok_all = (idx_all < n_e) & (e_lane[lead_all] == e_lane[: nv + nch])
        lead, ok = lead_all[:nv], ok_all[:nv]
        inter = idm_interaction(v, e_s[lead] - s, e_v[lead], 0.5 * (e_len[lead] + length_m))
        inter *= ok
        if nch:
            # while changing lane: the leaders of both lanes count (the smaller acceleration)
            lead_t, ok_t, idx_t = lead_all[nv:], ok_all[nv:], idx_all[nv:]
            s_c, len_c = s[ch], length_m[ch]
            hl_t = 0.5 * (e_len[lead_t] + len_c)
            d_t = e_s[lead_t] - s_c
            inter_t = idm_interaction(v[ch], d_t, e_v[lead_t], hl_t)
            inter_t *= ok_t
            inter[ch] = np.maximum(inter[ch], inter_t)
            # abort a lane change that would end overlapping a vehicle of the target lane
            fpos = idx_t - 2
            fol_t = order[np.maximum(fpos, 0)]
            fol_ok = (fpos >= 0) & (e_lane[fol_t] == e_lane[nv : nv + nch]) & (fol_t < n_real)
            abort = (ok_t & (d_t < hl_t)) | (fol_ok & (s_c - e_s[fol_t] < 0.5 * (e_len[fol_t] + len_c)))
            if _any(abort):
                ab = ch[abort]
                self.m_lane[ab] = lane_now[ab]

        acc = idm_free(v, v_des_m)
        acc -= inter
        m[TIMER] += dt
        mobil_now = self.steps % MOBIL_CHECK_STEPS == 0
        if _any(mobil_now):
            changing = np.zeros(nv, dtype=bool)
            changing[ch] = True
            fire = mobil_now[sc] & (m[TIMER] > LANE_CHANGE_DELAY) & ~changing
            if _any(fire):
                m[TIMER, fire] = 0.0
                fire &= v >= 1.0
                if self.n_junctions:
                    idx = fire.nonzero()[0]
                    xb = m[X, idx][:, None]
                    box = self.j_box[sc[idx]]
                    away = (xb < box[:, :, 0] - NO_LANE_CHANGE_DISTANCE) | (
                        xb > box[:, :, 1] + NO_LANE_CHANGE_DISTANCE
                    )
                    fire[idx] = np.logical_and.reduce(away, axis=1)
                if _any(fire):
                    self._mobil(
                        fire.nonzero()[0],
                        acc,
                        lane_now,
                        s,
                        e_lane,
                        e_s,
                        e_v,
                        e_len,
                        e_vdes,
                        n_real,
                        order,
                        leader,
                    )

        advance_main(m, acc, self.lane_y[self.m_lane], dt, self.lat_speed, self.lat_tau)

    def _mobil(self, idx, acc, lane_now, s, e_lane, e_s, e_v, e_len, e_vdes, n_real, order, leader) -> None:
        n, L = self.lanes, self.n_lanes
        m = self.M
        sc_i = self.m_sc[idx]
        cur = lane_now[idx]
        base = np.where(cur >= n, n, 0)
        s_i = s[idx]
        v_i = m[V, idx]
        vdes_i = m[VDES, idx]
        len_i = m[LEN, idx]
        a_cur = acc[idx]
        # both sides in one pass: rows 0 .. k-1 the left neighbour lane (side -1), then the right one
        k = idx.size
        cur2 = np.concatenate([cur, cur])
        cand = cur2 + np.repeat([-1, 1], k)
        base2 = np.concatenate([base, base])
        valid = (cand >= base2) & (cand < base2 + n)
        cand_c = np.where(valid, cand, cur2)
        sc2 = np.concatenate([sc_i, sc_i])
        s2 = np.concatenate([s_i, s_i])
        v2 = np.concatenate([v_i, v_i])
        len2 = np.concatenate([len_i, len_i])
        pre, pre_ok, pos = leader(sc2, cand_c, s2)
        fol_pos = pos - 1
        fol = order[np.maximum(fol_pos, 0)]
        fol_ok = (fol_pos >= 0) & (e_lane[fol] == sc2 * L + cand_c) & (fol < n_real)
        # safety: the new follower must not brake harder than the limit
        hl_f = 0.5 * (len2 + e_len[fol])
        d_f = s2 - e_s[fol]
        a_fol = idm_acceleration(e_v[fol], e_vdes[fol], d_f, v2, True, hl_f)
        safe = ~fol_ok | (a_fol >= -LANE_CHANGE_MAX_BRAKING_IMPOSED)
        # no overlap with the new leader
        hl_p = 0.5 * (len2 + e_len[pre])
        d_p = e_s[pre] - s2
        safe &= ~pre_ok | (d_p > hl_p)
        safe &= ~fol_ok | (d_f > hl_f)
        a_new = idm_acceleration(v2, np.concatenate([vdes_i, vdes_i]), d_p, e_v[pre], pre_ok, hl_p)
        gain = a_new - np.concatenate([a_cur, a_cur])
        take = valid & safe & (gain >= LANE_CHANGE_MIN_ACC_GAIN)
        take_l, take_r = take[:k], take[k:]
        take_r &= ~take_l | (gain[k:] > gain[:k])  # the right lane only with a strictly larger gain
        self.m_lane[idx] = np.where(take_r, cand[k:], np.where(take_l, cand[:k], cur))

    # ------------------------------------------------------------------ crossing traffic
    def _step_crossing(self, x, phase, pool, ego=None) -> None:
        """Crossing traffic of all scenes; ``pool`` (numpy backend) or ``ego`` = (x, y, v_along,
        length, v_des, in_lanes) arrays (numba backend)."""
        L, J = self.n_lanes, self.n_junctions
        enabled = self.crossing_enabled
        upd = enabled & phase
        if J and _any(upd):
            lo, hi = x - self.behind, x + self.ahead
            box = self.j_box
            inside = ((lo + JUNCTION_WINDOW_MARGIN)[:, None] <= box[:, :, 0]) & (
                box[:, :, 1] <= (hi - JUNCTION_WINDOW_MARGIN)[:, None]
            )
            change = upd[:, None] & (inside != self.active)
            for k in np.flatnonzero(_any(change, axis=1)):
                self._py_update_junctions(int(k), float(x[k]))
        act = enabled & _any(self.active, axis=1) if J else np.zeros_like(enabled)
        if not _any(act):
            self._obs = (_NO_INT, _NO_FLOAT)
            return
        dirty = self.cdirty & act
        if _any(dirty):
            self._sort_cross(dirty)
        c = self.C
        nc = c.shape[1]
        if nc and ego is not None:
            if not c.flags.c_contiguous:
                self.C = c = np.ascontiguousarray(c)
            ex, ey, ev, elen, evdes, ein = ego
            bounds = self._scene_bounds
            self._obs = step_crossing_roads(
                c,
                self.c_j,
                self.c_lane,
                self.c_sc.searchsorted(bounds),
                act,
                self.steps,
                self._crossings,
                self.M,
                self.m_lane,
                self.m_sc.searchsorted(bounds),
                ex,
                ey,
                ev,
                elen,
                evdes,
                ein,
                self.j_x,
                self.j_sin,
                self.j_abs_cos,
                self.j_exit,
                self.pair_lo,
                self.pair_hi,
                self.lane_lo,
                self.lane_hi,
                self.lane_y,
                self.lanes,
                -1.0 / self.lane_width,
                self.lane_width,
                self.ego_half_width,
                self.dt,
                self.gap_margin,
                self.cross_acc,
                self.main_acc,
                self.obstacle_lookahead,
            )
            lid = (self.c_sc * J + self.c_j) * L + self.c_lane
        elif nc:
            dt = self.dt
            csc, cj, cl = self.c_sc, self.c_j, self.c_lane
            lid = (csc * J + cj) * L + cl
            lead = np.minimum(np.arange(1, nc + 1), nc - 1)
            lead_ok = np.zeros(nc, dtype=bool)
            np.equal(lid[1:], lid[:-1], out=lead_ok[:-1])
            s, v, v_des_c, length_c = c[CS], c[CV], c[CVDES], c[CLEN]
            inter = idm_interaction(v, s[lead] - s, v[lead], 0.5 * (length_c[lead] + length_c))
            inter *= lead_ok
            stop = c[CSTOP]
            front = s + 0.5 * length_c
            uncommitted = c[CCOMMIT] == 0.0
            near = uncommitted & (front >= stop - COMMIT_DISTANCE)
            near &= ~lead_ok | ~uncommitted[lead]
            exit_s = self.j_exit[csc, cj, cl]
            not_cleared = s - 0.5 * length_c < exit_s
            on_road = ~uncommitted & not_cleared
            decide = self.steps % JUNCTION_DECISION_STEPS == 0
            cand = (near | on_road) & decide[csc]
            if _any(cand):
                self._decide(cand.nonzero()[0], near, on_road, pool)
            hold = c[CHOLD]
            uncommitted = c[CCOMMIT] == 0.0
            if _any(uncommitted):
                inter_stop = idm_interaction(v, stop + DISTANCE_WANTED - s, 0.0, 0.5 * length_c)
                inter_stop *= uncommitted
                np.maximum(inter, inter_stop, out=inter)
            held = np.isfinite(hold) & (c[CCOMMIT] > 0.0)
            if _any(held):
                d_hold = np.where(held, hold - s + DISTANCE_WANTED + 0.5 * length_c, 1e9)
                inter_hold = idm_interaction(v, d_hold, 0.0, 0.5 * length_c)
                inter_hold *= held
                np.maximum(inter, inter_hold, out=inter)
            acc = idm_free(v, v_des_c)
            acc -= inter
            np.minimum(np.maximum(acc, -ACC_MAX, out=acc), ACC_MAX, out=acc)
            v_new = np.maximum(v + acc * dt, 0.0)
            c[CV] = v_new
            c[CS] += v_new * dt
            cleared = not_cleared & (c[CS] - 0.5 * length_c >= exit_s)
            if _any(cleared):
                self._crossings += np.bincount(csc[cleared], minlength=self.n_scenes)
            commit = c[CCOMMIT]
            commit[c[CS] + 0.5 * length_c > stop + 1.0] = 1.0  # overran the line
            self._obs = self._crossing_obstacles(exit_s)
        else:
            lid = _NO_INT
            self._obs = (_NO_INT, _NO_FLOAT)
        spawn = phase & act
        if _any(spawn):
            self._stream_crossing(spawn, lid)

    def _py_update_junctions(self, k: int, ego_x: float) -> None:
        """A junction of scene k enters or leaves the window: ``Traffic._update_junctions`` (and
        ``_fill_crossing``, same rng calls) on the batch's arrays."""
        tr = self._tr[k]
        lo, hi = ego_x - self.behind, ego_x + self.ahead
        rows: list[tuple] = []
        rows_j: list[int] = []
        rows_lane: list[int] = []
        drop: list[int] = []
        for j, jn in enumerate(tr.geometry.junctions):
            inside = lo + JUNCTION_WINDOW_MARGIN <= jn.box_lo and jn.box_hi <= hi - JUNCTION_WINDOW_MARGIN
            if inside and not self.active[k, j]:
                self.active[k, j] = True
                self._fill_crossing(k, tr, j, jn, rows, rows_j, rows_lane)
            elif not inside and self.active[k, j]:
                self.active[k, j] = False
                drop.append(j)
        if not rows and not drop:
            return
        seg = self._seg(self.c_sc, k)
        cross, cj, cl = self.C[:, seg], self.c_j[seg], self.c_lane[seg]
        if drop:
            keep = ~np.isin(cj, drop)
            cross, cj, cl = cross[:, keep], cj[keep], cl[keep]
        if rows:
            cross = np.concatenate([cross, np.array(rows).T], axis=1)
            cj = np.concatenate([cj, np.array(rows_j, dtype=np.int64)])
            cl = np.concatenate([cl, np.array(rows_lane, dtype=np.int64)])
        self._set_cross_segment(k, cross, cj, cl)
        self.cdirty[k] = True

    def _fill_crossing(self, k, tr, j, jn, rows, rows_j, rows_lane) -> None:
        """``Traffic._fill_crossing`` of scene k's junction j: the new vehicles as rows."""
        r = self.cross_length
        rng = tr.rng
        for c in range(self.n_lanes):
            flow = self.cross_flow[k, j, c]
            self.next_arrival[k, j, c] = float(self.time[k]) + tr._headway(flow) if flow > 0 else math.inf
            if flow <= 0:
                continue
            for a, b in ((-r, float(jn.s_stop[c]) - 3.0), (float(jn.s_exit[c]) + 3.0, r)):
                v_des, length, width, off = tr._draw_vehicle()
                s = a + rng.uniform(0.0, 1.0) * tr._spacing(v_des, length, flow) + length / 2
                placed = []
                while s + length / 2 <= b:
                    placed.append((s, v_des, length, width, off))
                    v_des, length, width, off = tr._draw_vehicle()
                    s += tr._spacing(v_des, length, flow)
                v_lead = math.inf
                for s_i, vd, length, width, off in placed[::-1]:
                    v0 = min(vd, v_lead)
                    if b < 0.0:  # on the approach: slow enough to stop at the stop line (2 m/s^2)
                        v0 = min(v0, math.sqrt(4.0 * max(b + 3.0 - s_i - length / 2, 0.0)))
                    rows.append(crossing_row(jn, c, s_i, v0, vd, length, width, off))
                    rows_j.append(j)
                    rows_lane.append(c)
                    v_lead = v0

    def _sort_cross(self, dirty: np.ndarray) -> None:
        """``Traffic._sort_cross`` in the dirty scenes (the others keep their order)."""
        self.cdirty[dirty] = False
        n = self.C.shape[1]
        if not n:
            return
        lane_id = self.c_j * self.n_lanes + self.c_lane
        sec = np.where(dirty[self.c_sc], lane_id * _K + self.C[CS], np.arange(n, dtype=np.float64))
        order = np.lexsort((sec, self.c_sc))
        self.C = self.C[:, order]
        self.c_j = self.c_j[order]
        self.c_lane = self.c_lane[order]
        self.c_sc = self.c_sc[order]

    def _lane_intervals(
        self, sel: np.ndarray, csc: np.ndarray, cj: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``Traffic._lane_intervals`` for crossing vehicles ``sel`` (of scenes ``csc``, junctions ``cj``)."""
        c = self.C
        ext = (
            0.5 * c[CLEN, sel] * self.j_sin[csc, cj]
            + 0.5 * c[CWID, sel] * self.j_abs_cos[csc, cj]
            + 0.5 * self.lane_width
        )
        sigma = c[CDY, sel][:, None]
        rel = self.lane_y[None, :] - c[CBY, sel][:, None]
        a = (rel - ext[:, None]) / sigma
        b = (rel + ext[:, None]) / sigma
        return np.minimum(a, b), np.maximum(a, b)

    def _decide(self, sel, near, on_road, pool) -> None:
        """Gap acceptance (commit) and holds of crossing vehicles ``sel`` of all deciding scenes at once."""
        L, J = self.n_lanes, self.n_junctions
        c = self.C
        n_groups = self.n_scenes * J
        sel_sc, sel_j = self.c_sc[sel], self.c_j[sel]
        g_sel = sel_sc * J + sel_j
        needed = np.zeros(n_groups, dtype=bool)
        needed[g_sel] = True
        # stream entries (Traffic._stream_entries) of every needed (scene, junction): the main-road
        # entries (a lane-changing vehicle in both lanes, the ego in its lanes) near the junction
        p_sc, p_x = pool["sc"], pool["x"]
        jx = self.j_x[p_sc]
        gp = p_sc[:, None] * J + np.arange(J)
        px = p_x[:, None]
        inr = (px > jx - STREAM_RANGE) & (px < jx + STREAM_RANGE) & needed[gp]
        pi_, pj = inr.nonzero()
        e_g = gp[pi_, pj]
        e_lane = pool["lane"][pi_]
        e_x = p_x[pi_]
        e_len = pool["len"][pi_]
        ev_raw = pool["v"][pi_]
        e_v = np.maximum(ev_raw, 0.0)
        e_vmax = np.maximum(pool["vdes"][pi_], ev_raw)
        fwd = pool["dir"][pi_] > 0.0
        # the entry's front / rear along its travel (mirrored for oncoming entries); an entry already
        # past every conflict area of its lane (a_out <= 0 for every crossing lane, rounding being
        # monotone) is never relevant: dropped
        half = 0.5 * e_len
        front, rear = e_x + half, e_x - half
        f_d = np.where(fwd, front, -rear)
        r_d = np.where(fwd, rear, -front)
        keep = (self._pair_hi_d_max[e_g * L + e_lane] - r_d > 0.0).nonzero()[0]
        e_g, e_lane, f_d, r_d = e_g[keep], e_lane[keep], f_d[keep], r_d[keep]
        e_v, e_vmax, pi_ = e_v[keep], e_vmax[keep], pi_[keep]
        is_ego = pi_ >= pool["ego_from"]
        e_brake = np.where(is_ego, EGO_YIELD_BRAKING, YIELD_BRAKING)
        e_acc = np.where(is_ego, AX_MAX, COMFORT_ACC_MAX)
        # per entry: Traffic._conflict_times's entry terms (and travel_time's) before the pairing
        ratio = e_v / np.maximum(e_vmax, 0.01)
        ratio *= ratio
        acc_e = np.maximum(e_acc * (1.0 - ratio * ratio), np.minimum(self.main_acc, e_acc))
        v0 = np.maximum(e_v, 0.0)
        v_top = np.maximum(e_vmax, v0)
        v0sq = v0 * v0
        two_acc = 2.0 * acc_e
        d_acc = (v_top * v_top - v0sq) / (2.0 * acc_e)
        ev_c = np.maximum(e_v, 0.5)
        stop_d = e_v * e_v / (2.0 * e_brake) + STOP_ROOM
        fast = e_v > 0.5
        # pairs (deciding crossing vehicle, entry of its own scene and junction)
        order = e_g.argsort(kind="stable")
        cnt_e = np.bincount(e_g, minlength=n_groups)
        start_e = np.cumsum(cnt_e) - cnt_e
        npair = cnt_e[g_sel]
        pi = np.repeat(np.arange(sel.size), npair)
        pstart = np.cumsum(npair) - npair
        pe = order[np.arange(pi.size) - pstart[pi] + start_e[g_sel][pi]]
        # per crossing vehicle and main lane (Traffic._conflict_times): t_in (at IDM's a_max) and
        # t_out (at crossing_acceleration), travel_time on both at once; then per pair
        s, v, vd = c[CS, sel], c[CV, sel], c[CVDES, sel]
        lane_lo, lane_hi = self._lane_intervals(sel, sel_sc, sel_j)
        cv0 = np.maximum(v, 0.0)
        cv_top = np.maximum(vd, cv0)
        cv0sq = cv0 * cv0
        io_acc = self._io_acc  # (2, 1)
        c_dacc = ((cv_top * cv_top - cv0sq) / (2.0 * io_acc))[:, :, None]
        dist = np.maximum(np.stack([lane_lo, lane_hi]) - s[:, None], 0.0)
        t_io = (
            np.sqrt(cv0sq[:, None] + (2.0 * io_acc)[:, :, None] * np.minimum(dist, c_dacc)) - cv0[:, None]
        ) / io_acc[:, :, None]
        rest = np.maximum(dist - c_dacc, 0.0)
        t_io += np.where(rest > 0.0, rest / cv_top[:, None], 0.0)  # v_des > 0: no division by zero
        pl = e_lane[pe]
        flat = pi * L + pl
        t_io = t_io.reshape(2, -1)
        t_in = t_io[0][flat]
        t_out = t_io[1][flat]
        s_lo = lane_lo.ravel()[flat]
        s_p = s[pi]
        d_out = lane_hi.ravel()[flat] - s_p
        pair_idx = (g_sel * L + self.c_lane[sel])[pi] * L + pl
        a_in = self._pair_lo_d[pair_idx] - f_d[pe]
        a_out = self._pair_hi_d[pair_idx] - r_d[pe]
        # travel_time(max(a_in, 0), v, acc, v_max) of the entry (v_max > 0: no division by zero)
        dist = np.maximum(a_in, 0.0)
        d_acc_p = d_acc[pe]
        t_arr = (np.sqrt(v0sq[pe] + two_acc[pe] * np.minimum(dist, d_acc_p)) - v0[pe]) / acc_e[pe]
        rest = np.maximum(dist - d_acc_p, 0.0)
        t_arr += np.where(rest > 0.0, rest / v_top[pe], 0.0)
        t_clear = np.where(fast[pe], np.maximum(a_out, 0.0) / ev_c[pe], np.inf)
        relevant = (d_out > 0.0) & (a_out > 0.0)
        gm_ = self.gap_margin
        # commits: a vehicle near its stop line with the gap in every stream
        cand = near[sel]
        if _any(cand):
            ok = (t_arr >= t_out + gm_) | (t_clear <= t_in - gm_) | ~relevant
            fails = np.bincount(pi[~ok], minlength=sel.size)
            c[CCOMMIT, sel[cand & (fails == 0)]] = 1.0
        moving = on_road[sel]
        if _any(moving):
            hold_old = c[CHOLD, sel]
            held = np.isfinite(hold_old)
            mm_ = np.where(held, gm_, 0.5 * gm_)[pi]
            conflict = relevant & moving[pi] & (s_lo > s_p - 0.5)
            conflict &= (t_arr < t_out + mm_) & (t_clear > t_in - mm_)
            conflict &= ~(a_in > stop_d[pe])  # no room to stop for the crossing vehicle
            hold = np.full(sel.size, np.inf)
            np.minimum.at(hold, pi[conflict], s_lo[conflict])
            new = np.where(held & np.isfinite(hold), np.minimum(hold_old, hold), hold)
            mi = moving.nonzero()[0]
            c[CHOLD, sel[mi]] = new[mi]

    def _crossing_obstacles(self, exit_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``Traffic._crossing_obstacles`` of all scenes: (global lane ``scene * n_lanes + lane``, s)."""
        c = self.C
        if not c.shape[1]:
            return _NO_INT, _NO_FLOAT
        L, J, n = self.n_lanes, self.n_junctions, self.lanes
        csc, cj, cl = self.c_sc, self.c_j, self.c_lane
        busy = (c[CCOMMIT] > 0.0) & (c[CS] - 0.5 * c[CLEN] < exit_s)
        if not _any(busy):
            return _NO_INT, _NO_FLOAT
        bi = busy.nonzero()[0]
        b_sc, b_j = csc[bi], cj[bi]
        s_lo, s_hi = self._lane_intervals(bi, b_sc, b_j)
        s = c[CS, bi][:, None]
        reach = s + c[CV, bi][:, None] * self.obstacle_lookahead + 1.0
        reach = np.minimum(reach, c[CHOLD, bi][:, None])
        inside = (reach > s_lo) & (s < s_hi)
        rows, pair_lanes = inside.nonzero()
        if not rows.size:
            return _NO_INT, _NO_FLOAT
        g = b_sc * J + b_j
        # every lane band a busy vehicle of the junction is (about to be) in ...
        flag = np.zeros(self.n_scenes * J * L, dtype=bool)
        flag[g[rows] * L + pair_lanes] = True
        gl = flag.nonzero()[0]
        g_l, lanes = gl // L, gl % L
        lane_s = np.where(lanes < n, self.lane_lo.ravel()[gl], -self.lane_hi.ravel()[gl])
        # ... and each crossing lane's own conflict area in it
        pidx = (g[rows] * L + cl[bi][rows]) * L + pair_lanes
        pair_s = np.where(pair_lanes < n, self.pair_lo.ravel()[pidx], -self.pair_hi.ravel()[pidx])
        glanes = np.concatenate([(g_l // J) * L + lanes, b_sc[rows] * L + pair_lanes])
        return glanes, np.concatenate([lane_s, pair_s])

    def _stream_crossing(self, spawn: np.ndarray, lid: np.ndarray) -> None:
        """``Traffic._stream_crossing`` of the scenes ``spawn``: arrivals (Python, rng) only where due."""
        r = self.cross_length
        due = (self.time[:, None, None] >= self.next_arrival) & (self.active & spawn[:, None])[:, :, None]
        new: list[tuple[int, np.ndarray, int, int]] = []
        touched = np.zeros(self.n_scenes, dtype=bool)
        if _any(due.ravel()):
            c = self.C
            rear_all = c[CS] - 0.5 * c[CLEN]
            nj, nl = self.n_junctions, self.n_lanes
            for k, j, lane in zip(*(a.tolist() for a in due.nonzero())):
                tr = self._tr[k]
                v_des, length, width, off = tr._draw_vehicle()
                s0 = -r + length / 2
                v0 = v_des
                sel = (lid == (k * nj + j) * nl + lane).nonzero()[0]
                if sel.size:
                    rear = rear_all[sel]
                    i = int(rear.argmin())
                    if rear[i] - length < s0 + DISTANCE_WANTED:
                        continue
                    v0 = min(v_des, float(c[CV, sel[i]]))
                jn = tr.geometry.junctions[j]
                new.append((k, crossing_row(jn, lane, s0, v0, v_des, length, width, off), j, lane))
                self.next_arrival[k, j, lane] += tr._headway(tr.cross_flow[j, lane])
                touched[k] = True
        c = self.C
        gone = spawn[self.c_sc] & (c[CS] - 0.5 * c[CLEN] > r)
        if _any(gone):
            touched[self.c_sc[gone]] = True
        if new or _any(gone):
            keep = ~gone
            if new:
                self.C = np.concatenate([c[:, keep], np.array([row for _, row, _, _ in new]).T], axis=1)
            else:
                self.C = c[:, keep]
            self.c_j = np.concatenate([self.c_j[keep], np.array([j for _, _, j, _ in new], dtype=np.int64)])
            self.c_lane = np.concatenate(
                [self.c_lane[keep], np.array([ln for _, _, _, ln in new], dtype=np.int64)]
            )
            c_sc = np.concatenate([self.c_sc[keep], np.array([k for k, _, _, _ in new], dtype=np.int64)])
            if new:
                order = c_sc.argsort(kind="stable")
                self.C = self.C[:, order]
                self.c_j = self.c_j[order]
                self.c_lane = self.c_lane[order]
                c_sc = c_sc[order]
            self.c_sc = c_sc
            self.cdirty |= touched

    # ------------------------------------------------------------------ streaming window
    def _mirror_pending(self, k: int, tr: Traffic) -> None:
        """Refresh the vectorised mirror of scene k's pending table (``Traffic._next``)."""
        self.pend_ok[k] = False
        for (lane, edge), cand in tr._next.items():
            self.pend_sp[k, lane, edge] = cand[4]
            self.pend_ok[k, lane, edge] = True

    def _stream(self, x: np.ndarray, phase: np.ndarray) -> None:
        L, n_sc = self.n_lanes, self.n_scenes
        lo, hi = x - self.behind, x + self.ahead
        if self.backend == "numba":
            out, has, x_min, v_min, x_max, v_max = stream_window(
                self.M, self.m_lane, self.m_sc.searchsorted(self._scene_bounds), phase, x, self.ego_y,
                self.ego_v, self.ego_in, self.behind, self.ahead, self.lanes, -1.0 / self.lane_width,
                self.lane_width,
            )  # fmt: skip
            if _any(out):
                keep = ~out
                self.M = self.M[:, keep]
                self.m_lane = self.m_lane[keep]
                self.m_sc = self.m_sc[keep]
            has, x_min, x_max = has.reshape(n_sc, L), x_min.reshape(n_sc, L), x_max.reshape(n_sc, L)
            v_min, v_max = v_min.reshape(n_sc, L), v_max.reshape(n_sc, L)
            need = self._spawn_need(phase, lo, hi, has, x_min, x_max)
            if _any(need.ravel()):
                self._spawn(need, lo, hi, has, x_min, v_min, x_max, v_max)
            return
        m = self.M
        sc = self.m_sc
        if m.shape[1]:
            out = phase[sc] & ((m[X] < lo[sc]) | (m[X] > hi[sc]))
            if _any(out):
                keep = ~out
                self.M = m = m[:, keep]
                self.m_lane = self.m_lane[keep]
                self.m_sc = sc = sc[keep]
        nm = m.shape[1]
        # per (scene, lane) group: the vehicles in it (target or present lane) and the ego in its lane
        vi = phase[sc].nonzero()[0]
        n = self.lanes
        d_v = m[DIR, vi]
        lane_now = np.floor(m[Y, vi] * d_v * (-1.0 / self.lane_width)).astype(np.int64)
        np.minimum(np.maximum(lane_now, 0, out=lane_now), n - 1, out=lane_now)
        lane_now += (d_v < 0.0) * n
        lt = self.m_lane[vi]
        chg = (lane_now != lt).nonzero()[0]
        base = sc[vi] * L
        x_v = m[X, vi]
        ek = (phase & self.ego_in).nonzero()[0]
        ego_lane = np.minimum(
            np.maximum(np.floor(-self.ego_y[ek] / self.lane_width).astype(np.int64), 0), n - 1
        )
        gi = np.concatenate([base + lt, base[chg] + lane_now[chg], ek * L + ego_lane])
        ii = np.concatenate([vi, vi[chg], np.full(ek.size, nm, dtype=np.int64)])  # the ego: index nm
        xs = np.concatenate([x_v, x_v[chg], x[ek]])
        n_g = n_sc * L
        x_min = np.full(n_g, np.inf)
        np.minimum.at(x_min, gi, xs)
        x_max = np.full(n_g, -np.inf)
        np.maximum.at(x_max, gi, xs)
        has = (np.bincount(gi, minlength=n_g) > 0).reshape(n_sc, L)
        x_min, x_max = x_min.reshape(n_sc, L), x_max.reshape(n_sc, L)
        need = self._spawn_need(phase, lo, hi, has, x_min, x_max)
        if not _any(need.ravel()):
            return
        # the lanes that spawn or draw, in Traffic._stream's order (per scene; scenes are independent)
        # the speeds at the first (smallest index, the ego last) argmin / argmax of x of the lanes that spawn
        in_need = need.ravel()[gi]
        v_min = np.zeros(n_g)
        v_max = np.zeros(n_g)
        ego_v_of = np.zeros(n_sc)
        ego_v_of[ek] = self.ego_v[ek]
        v_all = np.append(m[V], 0.0)
        for stat, vout in ((x_min, v_min), (x_max, v_max)):
            at = in_need & (xs == stat.ravel()[gi])
            first = np.full(n_g, nm + 1)
            np.minimum.at(first, gi[at], ii[at])
            g_at = (first <= nm).nonzero()[0]
            f = first[g_at]
            vout[g_at] = np.where(f == nm, ego_v_of[g_at // L], v_all[np.minimum(f, nm)])
        v_min, v_max = v_min.reshape(n_sc, L), v_max.reshape(n_sc, L)
        self._spawn(need, lo, hi, has, x_min, v_min, x_max, v_max)

    def _spawn_need(self, phase, lo, hi, has, x_min, x_max) -> np.ndarray:
        """(scene, lane) groups of ``Traffic._stream`` that spawn or draw: empty, no pending vehicle
        at an edge, or a gap to an edge at least the pending vehicle's spacing."""
        ok = self.pend_ok
        need = ~has | ~ok[:, :, 0] | ~ok[:, :, 1]
        need |= x_min - self.pend_sp[:, :, 0] >= lo[:, None]
        need |= x_max + self.pend_sp[:, :, 1] <= hi[:, None]
        need &= phase[:, None] & (self.flow > 0)
        return need

    def _spawn(self, need, lo, hi, has, x_min, v_min, x_max, v_max) -> None:
        """The lanes ``need`` spawn or draw (Python, each scene's rng in ``Traffic._stream``'s order)."""
        n_sc = self.n_scenes
        rows: list[tuple] = []
        row_lane: list[int] = []
        row_sc: list[int] = []
        scenes = np.flatnonzero(_any(need, axis=1)).tolist()
        # (Python lists once: the per-scene loop below reads single elements)
        need_l, lo_l, hi_l, has_l = need.tolist(), lo.tolist(), hi.tolist(), has.tolist()
        x_min_l, v_min_l, x_max_l, v_max_l = x_min.tolist(), v_min.tolist(), x_max.tolist(), v_max.tolist()
        pend_ok, pend_sp = self.pend_ok, self.pend_sp
        for k in scenes:
            n0 = len(rows)
            lanes_k = [lane for lane, flag in enumerate(need_l[k]) if flag]
            self._spawn_scene(
                k,
                lanes_k,
                lo_l[k],
                hi_l[k],
                has_l[k],
                x_min_l[k],
                v_min_l[k],
                x_max_l[k],
                v_max_l[k],
                rows,
                row_lane,
            )
            row_sc += [k] * (len(rows) - n0)
            nxt = self._tr[k]._next
            for lane in lanes_k:
                for edge in (0, 1):
                    cand = nxt.get((lane, edge))
                    pend_ok[k, lane, edge] = cand is not None
                    if cand is not None:
                        pend_sp[k, lane, edge] = cand[4]
        if not rows:
            return
        cols = np.zeros((N_MAIN_FIELDS, len(rows)))
        cols[[X, Y, V, VDES, LEN, WID, OFF]] = np.array(rows).T
        lanes = np.array(row_lane, dtype=np.int64)
        r_sc = np.array(row_sc, dtype=np.int64)
        # never spawn onto or just before a simulated junction
        if self.n_junctions:
            act = self.active[r_sc]
            box = self.j_box[r_sc]
            xn = cols[X][:, None]
            away = (xn < box[:, :, 0] - JUNCTION_WINDOW_MARGIN) | (xn > box[:, :, 1] + JUNCTION_WINDOW_MARGIN)
            keep = np.logical_and.reduce(away | ~act, axis=1)
            if not keep.all():
                cols, lanes, r_sc = cols[:, keep], lanes[keep], r_sc[keep]
        if not r_sc.size:
            return
        cols[Y] = self.lane_y[lanes] + cols[OFF]
        cols[DIR] = self.lane_dir[lanes]
        counts = np.bincount(r_sc, minlength=n_sc).tolist()
        a = 0
        for k in scenes:  # the timer draw of Traffic._stream, after the lane loop, per scene
            if counts[k]:  # (the rows of a scene are contiguous)
                cols[TIMER, a : a + counts[k]] = self._tr[k].rng.uniform(
                    0.0, LANE_CHANGE_DELAY, size=counts[k]
                )
                a += counts[k]
        M = np.concatenate([self.M, cols], axis=1)
        m_lane = np.concatenate([self.m_lane, lanes])
        m_sc = np.concatenate([self.m_sc, r_sc])
        order = m_sc.argsort(kind="stable")
        self.M, self.m_lane, self.m_sc = M[:, order], m_lane[order], m_sc[order]

    def _lane_now_at(self, idx: np.ndarray) -> np.ndarray:
        m = self.M[:, idx]
        n = self.lanes
        k_now = np.floor(m[Y] * m[DIR] * (-1.0 / self.lane_width)).astype(np.int64)
        np.minimum(np.maximum(k_now, 0, out=k_now), n - 1, out=k_now)
        k_now += (m[DIR] < 0.0) * n
        return k_now

    def _spawn_scene(
        self, k, lanes_needed, lo, hi, has, x_min_a, v_min_a, x_max_a, v_max_a, new, new_lane
    ) -> None:
        """The body of ``Traffic._stream``'s lane loop for the lanes of scene ``k`` that spawn or draw
        (the other lanes make no rng call there); appends the new rows to ``new`` / ``new_lane``."""
        tr = self._tr[k]
        rng = tr.rng
        pending = tr._pending
        nxt = tr._next
        lane_dir = self._lane_dir_list
        for lane in lanes_needed:
            forward = lane_dir[lane] > 0
            if not has[lane]:
                v_des, length, width, off, spacing = pending(lane, 0)
                del nxt[(lane, 0)]
                x = lo + rng.uniform(0.0, 1.0) * spacing
                new.append((x, 0.0, v_des, v_des, length, width, off))
                new_lane.append(lane)
                x_min = x_max = x
                v_min = v_max = v_des
            else:
                x_min, v_min = x_min_a[lane], v_min_a[lane]
                x_max, v_max = x_max_a[lane], v_max_a[lane]
            while True:  # rear edge
                v_des, length, width, off, spacing = pending(lane, 0)
                x = x_min - spacing
                if x < lo:
                    break
                del nxt[(lane, 0)]
                v0 = min(v_des, v_min) if forward else v_des
                new.append((x, 0.0, v0, v_des, length, width, off))
                new_lane.append(lane)
                x_min, v_min = x, v0
            while True:  # front edge
                v_des, length, width, off, spacing = pending(lane, 1)
                x = x_max + spacing
                if x > hi:
                    break
                del nxt[(lane, 1)]
                v0 = v_des if forward else min(v_des, v_max)
                new.append((x, 0.0, v0, v_des, length, width, off))
                new_lane.append(lane)
                x_max, v_max = x, v0


assert N_CROSS_FIELDS == 13  # the crossing rows used above
