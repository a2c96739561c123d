"""Vectorised traffic: IDM/MOBIL main-road streams and gap-accepting junction crossing traffic.

All traffic state lives in numpy arrays (one column per vehicle); nothing here creates
highway-env objects. Neighbours are found per lane with one ``argsort`` of
``lane * K + s`` and ``searchsorted`` queries, so a step costs O(n log n) numpy work with
a small constant, independent of the route length (traffic exists only in a window
around the ego, refilled at its edges).

Main road: each vehicle follows IDM (highway-env ``IDMVehicle`` parameters and formula)
behind its leader in its current lane and, while changing lane, also in its target lane
(the smaller acceleration wins, as in highway-env); a vehicle changing lane occupies both
lanes for its neighbours and aborts when it would overlap its new leader. Lane changes
follow MOBIL (politeness 0, ``LANE_CHANGE_MIN_ACC_GAIN`` 0.2 m/s^2,
``LANE_CHANGE_MAX_BRAKING_IMPOSED`` 2 m/s^2, decided once per ``LANE_CHANGE_DELAY`` = 1 s
per vehicle, evaluated every ``MOBIL_CHECK_STEPS``); the lateral motion is a first-order
approach to the target lane centre plus the vehicle's offset, with a lateral speed
bounded by ``lane_change_speed`` and by 0.25 v. The ego is a leader / follower like any
vehicle.

Crossing roads: vehicles follow IDM along their lane and stop with their front at the
stop line. The first vehicle of a queue within ``COMMIT_DISTANCE`` of its line commits
when it has a gap in every main-road stream it will cross (gap acceptance: each vehicle
of each lane, the ego included, reaches this crossing lane's conflict area
``crossing_gap_margin`` after the crossing vehicle has cleared the lane, or has left it
before the crossing vehicle enters). Main-road traffic does not yield to waiting crossing
vehicles; a committed one inside a main lane (or ``crossing_obstacle_lookahead`` from it)
is an obstacle to that lane. A committed vehicle waits before a lane whose vehicles could
no longer stop for it, until the rest of its path has a gap again. No main-road vehicle
starts a lane change or is spawned within ``NO_LANE_CHANGE_DISTANCE`` /
``JUNCTION_WINDOW_MARGIN`` of a junction, and a junction is simulated only while its
conflict area is well inside the window. Decisions are taken every
``JUNCTION_DECISION_STEPS`` steps.

Spawning keeps the flow: in every lane the gap between a window edge and the nearest
vehicle never exceeds the next spacing ``v h`` of the headway process
``h = h_min + Exp(3600 / q - h_min)``, so the density is q / v whatever the relative
motion of the window; crossing roads have a Poisson-like arrival process at their entry.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sb3_dsach.envs.dynamics import AX_MAX
from sb3_dsach.envs.road import RoadGeometry

_any = np.logical_or.reduce  # faster than ndarray.any() on small arrays

# highway-env IDMVehicle defaults (its DISTANCE_WANTED = 5 m + LENGTH: jam distance 5 m + half lengths here)
ACC_MAX = 6.0
COMFORT_ACC_MAX = 3.0
COMFORT_ACC_MIN = -5.0
DISTANCE_WANTED = 5.0
TIME_WANTED = 1.5
DELTA = 4.0
LANE_CHANGE_MIN_ACC_GAIN = 0.2
LANE_CHANGE_MAX_BRAKING_IMPOSED = 2.0
LANE_CHANGE_DELAY = 1.0
COMMIT_DISTANCE = 10.0  # [m] a crossing vehicle this close to its stop line commits when it has the gap
JUNCTION_WINDOW_MARGIN = 40.0  # [m] a junction is simulated while its conflict area is this far inside the window
YIELD_BRAKING = 4.0  # [m/s^2] main-road traffic stops for a crossing vehicle in its lane at most this hard
EGO_YIELD_BRAKING = 1.0  # [m/s^2] ... and the ego (actuator limit 1.5 m/s^2, reached after 0.6 s)
STOP_ROOM = 3.0  # [m] ... ending this far before the conflict area
JUNCTION_DECISION_STEPS = 2  # crossing vehicles decide (commit, wait, go on) every 0.2 s
STREAM_RANGE = 150.0  # [m] main-road vehicles farther from a junction are ignored by its gap acceptance
NO_LANE_CHANGE_DISTANCE = 40.0  # [m] main-road traffic does not start lane changes this close to a junction
MOBIL_CHECK_STEPS = 5  # MOBIL runs every 5 steps for the vehicles whose LANE_CHANGE_DELAY timer expired
_SQRT_AB = 2.0 * math.sqrt(-COMFORT_ACC_MAX * COMFORT_ACC_MIN)
_K = 1.0e7  # lane key stride: |s| < 5e6 m always holds

# main-road fields (rows of Traffic.main)
X, Y, V, VDES, LEN, WID, OFF, TIMER, VY, DIR = range(10)  # DIR: +1 ego direction, -1 oncoming
N_MAIN_FIELDS = 10
# crossing fields (rows of Traffic.cross)
CS, CV, CVDES, CLEN, CWID, CBX, CBY, CDX, CDY, CHEAD, CCOMMIT, CSTOP, CHOLD = range(13)
N_CROSS_FIELDS = 13  # CHOLD: arc length a committed vehicle waits before (inf: none)
_VIEW_ROWS = [X, Y, VY, V, LEN, WID]  # rows 2, 3 are overwritten with heading, speed
_CROSS_VIEW_ROWS = [CS, CS, CHEAD, CV, CLEN, CWID]  # rows 0, 1 are overwritten with x, y


def idm_free(v: np.ndarray, v_des: np.ndarray) -> np.ndarray:
    """Free-road IDM term ``a_max (1 - (v / v_des)^4)``."""
    r = v / np.maximum(v_des, 0.01)
    r *= r
    r *= r
    return COMFORT_ACC_MAX - COMFORT_ACC_MAX * r


def idm_interaction(
    v: np.ndarray, distance: np.ndarray, v_lead: np.ndarray | float, half_lengths: np.ndarray | float
) -> np.ndarray:
    """IDM interaction term ``a_max (d* / d)^2`` as in highway-env's ``IDMVehicle``.

    ``d`` is the centre-to-centre distance to the leader, ``half_lengths`` = (L + L_lead) / 2
    and ``d* = s0 + half_lengths + max(0, v T + v (v - v_lead) / (2 sqrt(a b)))``; for 5 m
    cars the jam distance s0 + 5 m is highway-env's ``DISTANCE_WANTED = 5 + LENGTH``.
    """
    d_star = v * (TIME_WANTED + (v - v_lead) * (1.0 / _SQRT_AB))
    np.maximum(d_star, 0.0, out=d_star)
    d_star += DISTANCE_WANTED
    d_star += half_lengths
    d_star /= np.maximum(distance, 0.01)
    d_star *= d_star
    d_star *= COMFORT_ACC_MAX
    return d_star


def idm_acceleration(
    v: np.ndarray,
    v_des: np.ndarray,
    distance: np.ndarray,
    v_lead: np.ndarray | float,
    has_lead: np.ndarray | bool,
    half_lengths: np.ndarray | float,
) -> np.ndarray:
    """IDM acceleration with highway-env's ``IDMVehicle`` parameters and formula.

    ``a = a_max (1 - (v / v_des)^4) - a_max (d* / d)^2`` (see :func:`idm_interaction`), the
    interaction term only where ``has_lead``. Not clipped (callers clip to +-ACC_MAX).
    Several leaders (current and target lane, a stop line): subtract the largest
    interaction term, which equals the minimum of the accelerations.
    """
    return idm_free(v, v_des) - idm_interaction(v, distance, v_lead, half_lengths) * has_lead


def travel_time(distance: np.ndarray, v0: np.ndarray, acc: float | np.ndarray, v_max: np.ndarray) -> np.ndarray:
    """Time to cover ``distance`` >= 0 from speed ``v0``, accelerating at ``acc`` up to ``v_max``.

    Broadcasts; a vehicle that cannot move (v0 = v_max = 0) never arrives (inf).
    """
    v0 = np.maximum(v0, 0.0)
    v_top = np.maximum(v_max, v0)
    d_acc = (v_top * v_top - v0 * v0) / (2.0 * acc)
    t_acc = (np.sqrt(v0 * v0 + 2.0 * acc * np.minimum(distance, d_acc)) - v0) / acc
    rest = np.maximum(distance - d_acc, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cruise = np.where(rest > 0.0, rest / v_top, 0.0)
    return t_acc + t_cruise


def crossing_column(
    jn, lane: int, s: float, speed: float, v_des: float, length: float, width: float, offset: float
) -> np.ndarray:
    """The (N_CROSS_FIELDS, 1) column of a new crossing vehicle on junction ``jn``'s lane ``lane``."""
    col = np.zeros((N_CROSS_FIELDS, 1))
    col[:, 0] = crossing_row(jn, lane, s, speed, v_des, length, width, offset)
    return col


def crossing_row(
    jn, lane: int, s: float, speed: float, v_des: float, length: float, width: float, offset: float
) -> tuple:
    """The N_CROSS_FIELDS values of a new crossing vehicle on junction ``jn``'s lane ``lane``."""
    sign = jn.cross_sign[lane]
    off = jn.cross_offset[lane] + offset
    return (
        s,
        speed,
        v_des,
        length,
        width,
        jn.x + off * jn.nx,
        off * jn.ny,
        sign * jn.ux,
        sign * jn.uy,
        jn.theta if sign > 0 else jn.theta - math.pi,
        1.0 if s + length / 2 > jn.s_stop[lane] else 0.0,
        jn.s_stop[lane],
        math.inf,
    )


def advance_main(
    m: np.ndarray, acc: np.ndarray, lane_y_target: np.ndarray, dt: float, lat_speed: float, lat_tau: float
) -> None:
    """Integrate main-road vehicles (rows of ``m``, in place) over dt with accelerations ``acc``.

    ``acc`` is clipped to +-ACC_MAX (in place); speeds stay >= 0; the lateral motion is a
    first-order approach to the target lane centre ``lane_y_target`` plus the vehicle's offset,
    with a lateral speed bounded by ``lat_speed`` and by 0.25 v (no sideways motion without
    forward motion).
    """
    np.minimum(np.maximum(acc, -ACC_MAX, out=acc), ACC_MAX, out=acc)
    v_new = np.maximum(m[V] + acc * dt, 0.0)
    m[V] = v_new
    m[X] += m[DIR] * v_new * dt
    y_target = lane_y_target + m[OFF]
    vy_max = np.minimum(0.25 * v_new, lat_speed)
    vy = np.minimum(np.maximum((y_target - m[Y]) * (1.0 / lat_tau), -vy_max), vy_max)
    m[VY] = vy
    m[Y] += vy * dt


class Traffic:
    """Main-road and crossing traffic of one episode, as arrays.

    :param geometry: road geometry of the episode
    :param config: the env config (validated)
    :param rng: the env's random generator (all randomness comes from it)
    """

    def __init__(self, geometry: RoadGeometry, config: dict[str, Any], rng: np.random.Generator) -> None:
        self.geometry = geometry
        self.rng = rng
        self.dt = 1.0 / float(config["policy_frequency"])
        n = geometry.lanes
        self.n_lanes = 2 * n
        self.lane_y = geometry.lane_centres()
        self.lane_dir = np.array([1.0] * n + [-1.0] * n)
        scale = float(config["traffic_density_scale"])
        self.flow = rng.uniform(*config["flow_range"], size=2 * n) * scale  # veh/h per lane
        self.speed_range = tuple(config["traffic_speed_range"])
        self.length_range = tuple(config["vehicle_length_range"])
        self.width_range = tuple(config["vehicle_width_range"])
        self.offset_range = tuple(config["lateral_offset_range"])
        self.h_min = float(config["min_time_headway"])
        self.lat_speed = float(config["lane_change_speed"])
        self.lat_tau = float(config["lane_change_time_constant"])
        self.behind = float(config["window_behind"])
        self.ahead = float(config["window_ahead"])
        self.spawn_interval = int(config["spawn_check_interval"])
        self.crossing_enabled = bool(config["crossing_traffic"]) and len(geometry.junctions) > 0
        self.cross_length = float(config["crossing_road_length"])
        self.gap_margin = float(config["crossing_gap_margin"])
        self.cross_acc = float(config["crossing_acceleration"])
        self.main_acc = float(config["crossing_main_acceleration"])
        self.obstacle_lookahead = float(config["crossing_obstacle_lookahead"])
        self.ego_half_width = 0.5 * float(config["ego_width"]) + 0.3
        j = len(geometry.junctions)
        self.cross_flow = rng.uniform(*config["crossing_flow_range"], size=(j, 2 * n)) * scale
        self.next_arrival = np.zeros((j, 2 * n))
        self.active = np.zeros(j, dtype=bool)
        self.streaming = True  # False in scripted scenes: no spawning / removal
        self._draws: list[tuple[float, float, float, float]] = []
        self._next: dict[tuple[int, int], tuple[float, float, float, float, float]] = {}
        self.time = 0.0
        self.steps = 0
        self.crossings = 0  # crossing vehicles that have cleared the main road so far
        self.main = np.zeros((N_MAIN_FIELDS, 0))
        self.lane = np.zeros(0, dtype=np.int64)  # target lane of each main-road vehicle
        self.cross = np.zeros((N_CROSS_FIELDS, 0))
        self.cross_j = np.zeros(0, dtype=np.int64)
        self.cross_lane = np.zeros(0, dtype=np.int64)
        self._cross_dirty = True
        self._obstacles: tuple[np.ndarray, np.ndarray] = (np.zeros(0, dtype=np.int64), np.zeros(0))
        # per junction, as arrays for the vectorised crossing step
        js = geometry.junctions
        self._j_exit = np.array([jn.s_exit for jn in js]).reshape(j, 2 * n)
        self._j_box = np.array([(jn.box_lo, jn.box_hi) for jn in js]).reshape(j, 2)

    # ------------------------------------------------------------------ sizes
    @property
    def n_main(self) -> int:
        return self.main.shape[1]

    @property
    def n_cross(self) -> int:
        return self.cross.shape[1]

    @property
    def n_vehicles(self) -> int:
        return self.main.shape[1] + self.cross.shape[1]

    # ------------------------------------------------------------------ random draws
    def _draw_vehicle(self) -> tuple[float, float, float, float]:
        """(v_des, length, width, lateral offset) of a new vehicle (drawn in batches of 64)."""
        if not self._draws:
            rng, k = self.rng, 64
            self._draws = list(
                zip(
                    rng.uniform(*self.speed_range, size=k).tolist(),
                    rng.uniform(*self.length_range, size=k).tolist(),
                    rng.uniform(*self.width_range, size=k).tolist(),
                    rng.uniform(*self.offset_range, size=k).tolist(),
                )
            )[::-1]
        return self._draws.pop()

    def _pending(self, lane: int, edge: int) -> tuple[float, float, float, float, float]:
        """The next vehicle (and its spacing) waiting to enter ``lane`` at window edge ``edge`` (0 rear, 1 front)."""
        key = (lane, edge)
        cand = self._next.get(key)
        if cand is None:
            v_des, length, width, off = self._draw_vehicle()
            cand = (v_des, length, width, off, self._spacing(v_des, length, self.flow[lane]))
            self._next[key] = cand
        return cand

    def _headway(self, flow: float) -> float:
        mean = 3600.0 / max(flow, 1e-6)
        return self.h_min + self.rng.exponential(mean - self.h_min)

    def _spacing(self, v: float, length: float, flow: float) -> float:
        return max(v * self._headway(flow), v * self.h_min + DISTANCE_WANTED + length)

    # ------------------------------------------------------------------ editing
    def add_main(
        self,
        x: float,
        lane: int,
        speed: float,
        v_des: float | None = None,
        length: float = 4.8,
        width: float = 1.9,
        offset: float = 0.0,
        y: float | None = None,
    ) -> int:
        """Append a main-road vehicle; returns its column index."""
        if not 0 <= lane < self.n_lanes:
            raise ValueError(f"lane must be in [0, {self.n_lanes - 1}], got {lane!r}")
        y = float(self.lane_y[lane] + offset) if y is None else float(y)
        col = np.zeros((N_MAIN_FIELDS, 1))
        col[:, 0] = (
            x,
            y,
            speed,
            speed if v_des is None else v_des,
            length,
            width,
            offset,
            self.rng.uniform(0, LANE_CHANGE_DELAY),
            0.0,
            self.lane_dir[lane],
        )
        self.main = np.concatenate([self.main, col], axis=1)
        self.lane = np.append(self.lane, lane)
        return self.n_main - 1

    def add_crossing(
        self,
        junction: int,
        lane: int,
        s: float,
        speed: float,
        v_des: float | None = None,
        length: float = 4.8,
        width: float = 1.9,
        offset: float = 0.0,
    ) -> None:
        """Append a crossing vehicle on ``junction``'s lane ``lane`` at arc length ``s``."""
        js = self.geometry.junctions
        if not 0 <= junction < len(js):
            raise ValueError(f"junction must be in [0, {len(js) - 1}], got {junction!r}")
        if not 0 <= lane < self.n_lanes:
            raise ValueError(f"crossing lane must be in [0, {self.n_lanes - 1}], got {lane!r}")
        v_des = speed if v_des is None else v_des
        col = crossing_column(js[junction], lane, s, speed, v_des, length, width, offset)
        self.cross = np.concatenate([self.cross, col], axis=1)
        self.cross_j = np.append(self.cross_j, junction)
        self.cross_lane = np.append(self.cross_lane, lane)
        self._cross_dirty = True

    def _keep_cross(self, keep: np.ndarray) -> None:
        self.cross = self.cross[:, keep]
        self.cross_j = self.cross_j[keep]
        self.cross_lane = self.cross_lane[keep]
        self._cross_dirty = True

    def _sort_cross(self) -> None:
        """Order crossing vehicles by (junction, lane, s): the leader of i is then i + 1 (no overtaking)."""
        lane_id = self.cross_j * self.n_lanes + self.cross_lane
        order = (lane_id * _K + self.cross[CS]).argsort(kind="stable")
        self.cross = self.cross[:, order]
        self.cross_j = self.cross_j[order]
        self.cross_lane = self.cross_lane[order]
        lane_id = lane_id[order]
        self._cross_lead = np.minimum(np.arange(1, lane_id.size + 1), max(lane_id.size - 1, 0))
        self._cross_lead_ok = np.append(lane_id[1:] == lane_id[:-1], False)
        self._cross_dirty = False

    def clear(self) -> None:
        """Remove every vehicle (scripted scenes)."""
        self.main = np.zeros((N_MAIN_FIELDS, 0))
        self.lane = np.zeros(0, dtype=np.int64)
        self.cross = np.zeros((N_CROSS_FIELDS, 0))
        self.cross_j = np.zeros(0, dtype=np.int64)
        self.cross_lane = np.zeros(0, dtype=np.int64)
        self._cross_dirty = True
        self._obstacles = (np.zeros(0, dtype=np.int64), np.zeros(0))

    def remove_main(self, index: int) -> None:
        keep = np.ones(self.n_main, dtype=bool)
        keep[index] = False
        self.main = self.main[:, keep]
        self.lane = self.lane[keep]

    # ------------------------------------------------------------------ initial fill
    def populate_main(self, ego_x: float) -> None:
        """Fill the window around ``ego_x`` with every main-road lane's stream."""
        lo, hi = ego_x - self.behind, ego_x + self.ahead
        cols: list[tuple] = []
        lanes: list[int] = []
        for lane in range(self.n_lanes):
            flow = self.flow[lane]
            if flow <= 0:
                continue
            v_des, length, width, off = self._draw_vehicle()
            x = lo + self.rng.uniform(0.0, 1.0) * self._spacing(v_des, length, flow)
            placed = []
            while x <= hi:
                placed.append((x, v_des, length, width, off))
                v_des, length, width, off = self._draw_vehicle()
                x += self._spacing(v_des, length, flow)
            # a follower never starts faster than its leader
            order = placed if self.lane_dir[lane] < 0 else placed[::-1]
            v_lead = math.inf
            y0, direction = float(self.lane_y[lane]), self.lane_dir[lane]
            for x_i, vd, length, width, off in order:
                v0 = min(vd, v_lead)
                # add_main's column (its timer draw in the same order), appended once per lane
                timer = self.rng.uniform(0, LANE_CHANGE_DELAY)
                cols.append((x_i, float(y0 + off), v0, vd, length, width, off, timer, 0.0, direction))
                lanes.append(lane)
                v_lead = v0
        if cols:
            self.main = np.concatenate([self.main, np.array(cols, dtype=np.float64).T], axis=1)
            self.lane = np.concatenate([self.lane, np.array(lanes, dtype=np.int64)])

    def populate_crossing(self, ego_x: float) -> None:
        """Activate (and fill) the junctions inside the window around ``ego_x``."""
        self._update_junctions(ego_x)

    # ------------------------------------------------------------------ stepping
    def step(self, ego: tuple[float, float, float, float, float]) -> None:
        """Advance all traffic by dt. ``ego = (x, y, speed along x, length, v_des)``."""
        dt = self.dt
        self.time += dt
        self.steps += 1
        if self.crossing_enabled:
            self._step_crossing(ego)
        if self.n_main:
            self._step_main(ego)
        if self.streaming and self.steps % self.spawn_interval == 0:
            self._stream(ego[0])

    def _entries(
        self,
        ego: tuple[float, float, float, float, float],
        lane_now: np.ndarray,
        s: np.ndarray,
        changing: np.ndarray,
    ):
        """Sorted per-lane entries: traffic (a vehicle changing lane occupies both lanes), the ego
        (if in its lanes), then obstacles. Entries below ``n_real`` are vehicles."""
        m = self.main
        g = self.geometry
        ex, ey, ev, elen, evdes = ego
        obs_lane, obs_s = self._obstacles
        ch = changing.nonzero()[0]
        parts_lane = [lane_now, self.lane[ch]]
        parts_s = [s, s[ch]]
        parts_v = [m[V], m[V, ch]]
        parts_len = [m[LEN], m[LEN, ch]]
        parts_vdes = [m[VDES], m[VDES, ch]]
        n_real = lane_now.size + ch.size
        if -g.half_width <= ey <= 0.0:
            # the ego occupies every lane its footprint (plus a margin) overlaps
            w, hw = g.lane_width, self.ego_half_width
            k_lo = max(int(math.floor(-(ey + hw) / w)), 0)
            k_hi = min(int(math.floor(-(ey - hw) / w)), g.lanes - 1)
            k = k_hi - k_lo + 1
            parts_lane.append(list(range(k_lo, k_hi + 1)))
            parts_s.append([ex] * k)
            parts_v.append([ev] * k)
            parts_len.append([elen] * k)
            parts_vdes.append([evdes] * k)
            n_real += k
        if obs_s.size:
            zeros = np.zeros(obs_s.size)
            parts_lane.append(obs_lane)
            parts_s.append(obs_s)
            parts_v.append(zeros)
            parts_len.append(zeros)
            parts_vdes.append(zeros)
        e_lane = np.concatenate(parts_lane)
        e_s = np.concatenate(parts_s)
        key = e_lane * _K + e_s
        order = key.argsort(kind="stable")
        return (
            e_lane,
            e_s,
            np.concatenate(parts_v),
            np.concatenate(parts_len),
            np.concatenate(parts_vdes),
            n_real,
            order,
            key[order],
        )

    def _lane_now(self, idx: np.ndarray | None = None) -> np.ndarray:
        """Lane each main-road vehicle (or those at ``idx``) occupies now (from its y), within its direction's lanes."""
        n = self.geometry.lanes
        m = self.main if idx is None else self.main[:, idx]
        k_now = np.floor(m[Y] * m[DIR] * (-1.0 / self.geometry.lane_width)).astype(np.int64)
        np.minimum(np.maximum(k_now, 0, out=k_now), n - 1, out=k_now)
        k_now += (m[DIR] < 0.0) * n
        return k_now

    def _step_main(self, ego: tuple[float, float, float, float, float]) -> None:
        m = self.main
        dt = self.dt
        lane_t = self.lane
        lane_now = self._lane_now()
        direction = m[DIR]
        s = m[X] * direction
        changing = lane_now != lane_t
        e_lane, e_s, e_v, e_len, e_vdes, n_real, order, sk = self._entries(ego, lane_now, s, changing)
        n_e = e_lane.size
        v, v_des, length = m[V], m[VDES], m[LEN]

        def leader(query_lane: np.ndarray, query_s: np.ndarray):
            idx = sk.searchsorted(query_lane * _K + query_s, side="right")
            ok = idx < n_e
            lead = order[np.minimum(idx, n_e - 1)]
            ok &= e_lane[lead] == query_lane
            return lead, ok, idx

        lead, ok, _ = leader(lane_now, s)
        inter = idm_interaction(v, e_s[lead] - s, e_v[lead], 0.5 * (e_len[lead] + length))
        inter *= ok
        if _any(changing):
            # while changing lane: the leaders of both lanes count (the smaller acceleration)
            lead_t, ok_t, idx_t = leader(lane_t, s)
            hl_t = 0.5 * (e_len[lead_t] + length)
            d_t = e_s[lead_t] - s
            inter_t = idm_interaction(v, d_t, e_v[lead_t], hl_t)
            inter_t *= ok_t & changing
            np.maximum(inter, inter_t, out=inter)
            # abort a lane change that would end overlapping a vehicle of the target lane
            # (its leader, or its follower: the entry before its own copy at idx_t - 1)
            fpos = idx_t - 2
            fol_t = order[np.maximum(fpos, 0)]
            fol_ok = (fpos >= 0) & (e_lane[fol_t] == lane_t) & (fol_t < n_real)
            abort = changing & (
                (ok_t & (d_t < hl_t)) | (fol_ok & (s - e_s[fol_t] < 0.5 * (e_len[fol_t] + length)))
            )
            if _any(abort):
                self.lane[abort] = lane_now[abort]

        acc = idm_free(v, v_des)
        acc -= inter
        # MOBIL, once per LANE_CHANGE_DELAY per vehicle
        m[TIMER] += dt
        if self.steps % MOBIL_CHECK_STEPS == 0:
            fire = (m[TIMER] > LANE_CHANGE_DELAY) & ~changing
        else:
            fire = None
        if fire is not None and _any(fire):
            m[TIMER, fire] = 0.0
            fire &= v >= 1.0
            if self._j_box.size:  # no lane changes at junctions (nor just before them)
                for lo, hi in self._j_box:
                    fire &= (m[X] < lo - NO_LANE_CHANGE_DISTANCE) | (m[X] > hi + NO_LANE_CHANGE_DISTANCE)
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
                    sk,
                    leader,
                )

        advance_main(m, acc, self.lane_y[self.lane], dt, self.lat_speed, self.lat_tau)

    def _mobil(
        self, idx, acc, lane_now, s, e_lane, e_s, e_v, e_len, e_vdes, n_real, order, sk, leader
    ) -> None:
        n = self.geometry.lanes
        cur = lane_now[idx]
        base = np.where(cur >= n, n, 0)
        s_i = s[idx]
        v_i = self.main[V, idx]
        vdes_i = self.main[VDES, idx]
        len_i = self.main[LEN, idx]
        a_cur = acc[idx]
        best_gain = np.full(idx.size, -np.inf)
        best_lane = cur.copy()
        for side in (-1, 1):
            cand = cur + side
            valid = (cand >= base) & (cand < base + n)
            if not _any(valid):
                continue
            cand_c = np.where(valid, cand, cur)
            pre, pre_ok, pos = leader(cand_c, s_i)
            fol_pos = pos - 1
            fol = order[np.maximum(fol_pos, 0)]
            fol_ok = (fol_pos >= 0) & (e_lane[fol] == cand_c) & (fol < n_real)
            # safety: the new follower must not brake harder than the limit
            hl_f = 0.5 * (len_i + e_len[fol])
            d_f = s_i - e_s[fol]
            a_fol = idm_acceleration(e_v[fol], e_vdes[fol], d_f, v_i, True, hl_f)
            safe = ~fol_ok | (a_fol >= -LANE_CHANGE_MAX_BRAKING_IMPOSED)
            # no overlap with the new leader
            hl_p = 0.5 * (len_i + e_len[pre])
            d_p = e_s[pre] - s_i
            safe &= ~pre_ok | (d_p > hl_p)
            safe &= ~fol_ok | (d_f > hl_f)
            a_new = idm_acceleration(v_i, vdes_i, d_p, e_v[pre], pre_ok, hl_p)
            gain = a_new - a_cur
            take = valid & safe & (gain >= LANE_CHANGE_MIN_ACC_GAIN) & (gain > best_gain)
            best_gain = np.where(take, gain, best_gain)
            best_lane = np.where(take, cand, best_lane)
        self.lane[idx] = best_lane

    # ------------------------------------------------------------------ crossing traffic
    def _update_junctions(self, ego_x: float) -> None:
        if not self.crossing_enabled:
            return
        lo, hi = ego_x - self.behind, ego_x + self.ahead
        for j, jn in enumerate(self.geometry.junctions):
            # simulated only while its conflict area is well inside the window, so that no
            # main-road vehicle is spawned near it
            inside = lo + JUNCTION_WINDOW_MARGIN <= jn.box_lo and jn.box_hi <= hi - JUNCTION_WINDOW_MARGIN
            if inside and not self.active[j]:
                self.active[j] = True
                self._fill_crossing(j)
            elif not inside and self.active[j]:
                self.active[j] = False
                self._keep_cross(self.cross_j != j)

    def _fill_crossing(self, j: int) -> None:
        jn = self.geometry.junctions[j]
        r = self.cross_length
        for c in range(self.n_lanes):
            flow = self.cross_flow[j, c]
            self.next_arrival[j, c] = self.time + self._headway(flow) if flow > 0 else math.inf
            if flow <= 0:
                continue
            # approach (before the stop line) and exit (after the main road); never inside
            for a, b in ((-r, float(jn.s_stop[c]) - 3.0), (float(jn.s_exit[c]) + 3.0, r)):
                v_des, length, width, off = self._draw_vehicle()
                s = a + self.rng.uniform(0.0, 1.0) * self._spacing(v_des, length, flow) + length / 2
                placed = []
                while s + length / 2 <= b:
                    placed.append((s, v_des, length, width, off))
                    v_des, length, width, off = self._draw_vehicle()
                    s += self._spacing(v_des, length, flow)
                v_lead = math.inf
                for s_i, vd, length, width, off in placed[::-1]:
                    v0 = min(vd, v_lead)
                    if b < 0.0:  # on the approach: slow enough to stop at the stop line (2 m/s^2)
                        v0 = min(v0, math.sqrt(4.0 * max(b + 3.0 - s_i - length / 2, 0.0)))
                    self.add_crossing(j, c, s_i, v0, vd, length, width, off)
                    v_lead = v0

    def _stream_entries(
        self, ego: tuple[float, float, float, float, float], x_range: tuple[float, float]
    ) -> tuple[np.ndarray, ...]:
        """Main-road streams within ``x_range`` as (lane, x, length, v, v_max, dir, braking,
        acceleration) entries, one per occupied lane.

        A vehicle changing lane is an entry of both lanes; the ego is an entry of every lane
        its footprint overlaps (if it is in its lanes), with ``v_max`` its reference speed.
        ``braking`` is the deceleration the entry can be expected to stop with for a vehicle
        entering its lane (``YIELD_BRAKING`` for traffic, ``EGO_YIELD_BRAKING`` for the ego),
        ``acceleration`` the most it can speed up with (IDM's a_max; the ego's actuator limit).
        """
        m = self.main
        near = ((m[X] > x_range[0]) & (m[X] < x_range[1])).nonzero()[0]
        lane_now = self._lane_now(near)
        lane_t = self.lane[near]
        ch = (lane_now != lane_t).nonzero()[0]
        idx = np.concatenate([near, near[ch]])
        e_lane = np.concatenate([lane_now, lane_t[ch]])
        e_x, e_len, e_v, e_dir = m[X, idx], m[LEN, idx], m[V, idx], m[DIR, idx]
        e_vmax = np.maximum(m[VDES, idx], e_v)
        g = self.geometry
        ex, ey, ev, elen, evdes = ego
        if -g.half_width <= ey <= 0.0 and x_range[0] < ex < x_range[1]:
            w, hw = g.lane_width, self.ego_half_width
            k_lo = max(int(math.floor(-(ey + hw) / w)), 0)
            k_hi = min(int(math.floor(-(ey - hw) / w)), g.lanes - 1)
            k = k_hi - k_lo + 1
            e_lane = np.concatenate([e_lane, np.arange(k_lo, k_hi + 1)])
            e_x = np.concatenate([e_x, np.full(k, ex)])
            e_len = np.concatenate([e_len, np.full(k, elen)])
            e_v = np.concatenate([e_v, np.full(k, max(ev, 0.0))])
            e_vmax = np.concatenate([e_vmax, np.full(k, max(ev, evdes))])
            e_dir = np.concatenate([e_dir, np.ones(k)])
            e_brake = np.concatenate([np.full(idx.size, YIELD_BRAKING), np.full(k, EGO_YIELD_BRAKING)])
            e_acc = np.concatenate([np.full(idx.size, COMFORT_ACC_MAX), np.full(k, AX_MAX)])
        else:
            e_brake = np.full(idx.size, YIELD_BRAKING)
            e_acc = np.full(idx.size, COMFORT_ACC_MAX)
        return e_lane, e_x, e_len, e_v, e_vmax, e_dir, e_brake, e_acc

    def _lane_intervals(self, jn, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre arc lengths (n_sel, 2n) between which crossing vehicles ``sel`` overlap each main lane band."""
        c = self.cross
        ext = 0.5 * c[CLEN, sel] * jn.sin + 0.5 * c[CWID, sel] * abs(jn.cos) + 0.5 * self.geometry.lane_width
        sigma = c[CDY, sel][:, None]  # the vehicle's own line (its lateral offset included)
        rel = self.lane_y[None, :] - c[CBY, sel][:, None]
        a = (rel - ext[:, None]) / sigma
        b = (rel + ext[:, None]) / sigma
        return np.minimum(a, b), np.maximum(a, b)

    def _conflict_times(self, jn, sel: np.ndarray, streams) -> tuple[np.ndarray, ...]:
        """Per crossing vehicle ``sel`` x stream entry: when the crossing vehicle enters / clears
        the entry's lane and when the entry reaches / clears the conflict area of that pair.

        Returns ``(relevant, t_in, t_out, t_arr, t_clear, s_lo)`` of shape (n_sel, n_entries):
        ``relevant`` is False where the crossing vehicle has already cleared the lane or the
        main-road vehicle has passed the conflict area; ``s_lo`` is where the crossing
        vehicle's footprint enters the entry's lane.
        """
        c = self.cross
        e_lane, e_x, e_len, e_v, e_vmax, e_dir, e_brake, e_acc = streams
        s, v, v_des = c[CS, sel][:, None], c[CV, sel][:, None], c[CVDES, sel][:, None]
        lane_lo, lane_hi = self._lane_intervals(jn, sel)  # (n_sel, 2n): per main lane
        # the crossing vehicle enters at the earliest (IDM's a_max) and clears as predicted
        # with crossing_acceleration; computed per lane, then spread over the lane's entries
        t_in = travel_time(np.maximum(lane_lo - s, 0.0), v, COMFORT_ACC_MAX, v_des)[:, e_lane]
        t_out = travel_time(np.maximum(lane_hi - s, 0.0), v, self.cross_acc, v_des)[:, e_lane]
        s_lo = lane_lo[:, e_lane]  # (n_sel, n_entries)
        d_out = lane_hi[:, e_lane] - s
        lane_c = self.cross_lane[sel]
        lo = jn.pair_conflict_lo[lane_c][:, e_lane]
        hi = jn.pair_conflict_hi[lane_c][:, e_lane]
        half = 0.5 * e_len
        fwd = e_dir > 0.0
        # distance of the entry's front to the area and of its rear past it, along its travel
        a_in = np.where(fwd, lo - (e_x + half), (e_x - half) - hi)
        a_out = np.where(fwd, hi - (e_x - half), (e_x + half) - lo)
        # the main-road vehicle arrives at the earliest (speeding up to at most its desired speed) and
        # clears at the latest (at its present speed; never while standing)
        # a slow vehicle may start as IDM does (a_max (1 - (v / v0)^4)), a fast one speed up by main_acc
        ratio = e_v / np.maximum(e_vmax, 0.01)
        ratio *= ratio
        acc = np.maximum(e_acc * (1.0 - ratio * ratio), np.minimum(self.main_acc, e_acc))
        t_arr = travel_time(np.maximum(a_in, 0.0), e_v, acc, e_vmax)
        t_clear = np.where(e_v > 0.5, np.maximum(a_out, 0.0) / np.maximum(e_v, 0.5), np.inf)
        relevant = (d_out > 0.0) & (a_out > 0.0)
        # room to stop (STOP_ROOM before the area) for a crossing vehicle entering its lane now
        can_stop = a_in > e_v * e_v / (2.0 * e_brake) + STOP_ROOM
        return relevant, t_in, t_out, t_arr, t_clear, s_lo, can_stop

    def _accepts_gap(self, times: tuple[np.ndarray, ...]) -> np.ndarray:
        """Gap acceptance of crossing vehicles ``sel`` (bool per vehicle).

        For every main-road stream it will cross (the ego included), each vehicle of that
        stream must either reach the pair's conflict area ``crossing_gap_margin`` after the
        crossing vehicle has cleared the lane, or have left it ``crossing_gap_margin`` before
        the crossing vehicle enters it. Lanes already cleared and vehicles already past the
        area do not count.
        """
        relevant, t_in, t_out, t_arr, t_clear, _, _ = times
        m = self.gap_margin
        ok = (t_arr >= t_out + m) | (t_clear <= t_in - m) | ~relevant
        return np.logical_and.reduce(ok, axis=1)

    def _update_holds(self, sel: np.ndarray, times: tuple[np.ndarray, ...]) -> None:
        """Safety net behind the gap acceptance, for committed crossing vehicles ``sel`` on the road.

        A vehicle waits (``CHOLD`` = the arc length where its footprint would enter the
        lane) before a main lane it has not entered yet while a vehicle of that stream
        occupies the conflict area, or may reach it before the crossing vehicle has cleared
        the lane and could no longer stop for it (at ``YIELD_BRAKING``, the ego at
        ``EGO_YIELD_BRAKING``). A main-road vehicle that can stop does so (the crossing
        vehicle is an obstacle in its lane), so a crossing vehicle is not left standing in the
        lanes it is crossing longer than the passage of a vehicle that cannot.
        """
        c = self.cross
        relevant, t_in, t_out, t_arr, t_clear, s_lo, can_stop = times
        s = c[CS, sel][:, None]
        ahead = s_lo > s - 0.5  # lanes not yet entered (a waiting vehicle stands at s_lo)
        held = np.isfinite(c[CHOLD, sel])
        m = np.where(held, self.gap_margin, 0.5 * self.gap_margin)[:, None]
        conflict = relevant & ahead & (t_arr < t_out + m) & (t_clear > t_in - m) & ~can_stop
        hold = np.where(conflict, s_lo, np.inf).min(axis=1)
        # a waiting vehicle keeps (or moves back) its place until the whole rest of its path is clear
        c[CHOLD, sel] = np.where(held & np.isfinite(hold), np.minimum(c[CHOLD, sel], hold), hold)

    def _step_crossing(self, ego: tuple[float, float, float, float, float]) -> None:
        dt = self.dt
        if self.streaming and self.steps % self.spawn_interval == 0:
            self._update_junctions(ego[0])
        if not _any(self.active):
            self._obstacles = (np.zeros(0, dtype=np.int64), np.zeros(0))
            return
        if self._cross_dirty:
            self._sort_cross()
        c = self.cross
        if c.shape[1]:
            cj = self.cross_j
            s, v, v_des, length = c[CS], c[CV], c[CVDES], c[CLEN]
            lead = self._cross_lead
            inter = idm_interaction(v, s[lead] - s, v[lead], 0.5 * (length[lead] + length))
            inter *= self._cross_lead_ok
            stop = c[CSTOP]
            front = s + 0.5 * length
            uncommitted = c[CCOMMIT] == 0.0
            # candidates: near their stop line and first in their queue (behind a committed
            # vehicle or none)
            near = uncommitted & (front >= stop - COMMIT_DISTANCE)
            near &= ~self._cross_lead_ok | ~uncommitted[lead]
            exit_s = self._j_exit[cj, self.cross_lane]
            not_cleared = s - 0.5 * length < exit_s  # the rear has not left the main road yet
            on_road = ~uncommitted & not_cleared
            decide = self.steps % JUNCTION_DECISION_STEPS == 0
            if decide and (_any(near) or _any(on_road)):
                for j in np.unique(cj[near | on_road]):
                    jn = self.geometry.junctions[j]
                    sel = ((near | on_road) & (cj == j)).nonzero()[0]
                    # only main-road vehicles near the junction can matter
                    streams = self._stream_entries(ego, (jn.x - STREAM_RANGE, jn.x + STREAM_RANGE))
                    if not streams[0].size:
                        c[CCOMMIT, sel[near[sel]]] = 1.0
                        c[CHOLD, sel] = np.inf
                        continue
                    times = self._conflict_times(jn, sel, streams)
                    cand = near[sel]
                    if _any(cand):  # a vehicle near its stop line that has the gap commits
                        go = sel[cand & self._accepts_gap(times)]
                        c[CCOMMIT, go] = 1.0
                    moving = on_road[sel]
                    if _any(moving):
                        self._update_holds(sel[moving], tuple(t[moving] for t in times))
            hold = c[CHOLD]
            uncommitted = c[CCOMMIT] == 0.0
            if _any(uncommitted):  # the stop line is a standing leader (front stops at the line)
                # equilibrium d = d*(v=0) = s0 + L/2 puts the front bumper on the line
                inter_stop = idm_interaction(v, stop + DISTANCE_WANTED - s, 0.0, 0.5 * length)
                inter_stop *= uncommitted
                np.maximum(inter, inter_stop, out=inter)
            held = np.isfinite(hold) & (c[CCOMMIT] > 0.0)
            if _any(held):  # a committed vehicle waits before a lane it cannot enter safely
                d_hold = np.where(held, hold - s + DISTANCE_WANTED + 0.5 * length, 1e9)
                inter_hold = idm_interaction(v, d_hold, 0.0, 0.5 * length)
                inter_hold *= held
                np.maximum(inter, inter_hold, out=inter)
            acc = idm_free(v, v_des)
            acc -= inter
            np.minimum(np.maximum(acc, -ACC_MAX, out=acc), ACC_MAX, out=acc)
            v_new = np.maximum(v + acc * dt, 0.0)
            c[CV] = v_new
            c[CS] += v_new * dt
            self.crossings += int(np.count_nonzero(not_cleared & (c[CS] - 0.5 * length >= exit_s)))
            c[CCOMMIT, c[CS] + 0.5 * length > stop + 1.0] = 1.0  # overran the line
        self._obstacles = self._crossing_obstacles()
        if self.streaming and self.steps % self.spawn_interval == 0:
            self._stream_crossing()

    def _crossing_obstacles(self) -> tuple[np.ndarray, np.ndarray]:
        """Main-lane obstacles (lane, s): each lane band a committed crossing vehicle occupies,
        or enters within ``crossing_obstacle_lookahead`` seconds, at its pair conflict area.

        Main-road traffic does not yield to crossing vehicles that are waiting or still to come:
        it only brakes for one that is (about to be) inside its lane.
        """
        c = self.cross
        if not c.shape[1]:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        cj, cl = self.cross_j, self.cross_lane
        busy = (c[CCOMMIT] > 0.0) & (c[CS] - 0.5 * c[CLEN] < self._j_exit[cj, cl])
        if not _any(busy):
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        lanes_out, s_out = [], []
        n = self.geometry.lanes
        for j in np.unique(cj[busy]):
            jn = self.geometry.junctions[j]
            sel = (busy & (cj == j)).nonzero()[0]
            s_lo, s_hi = self._lane_intervals(jn, sel)
            s = c[CS, sel][:, None]
            reach = s + c[CV, sel][:, None] * self.obstacle_lookahead + 1.0
            reach = np.minimum(reach, c[CHOLD, sel][:, None])  # not into a lane it waits for
            inside = (reach > s_lo) & (s < s_hi)
            lanes = _any(inside, axis=0).nonzero()[0]
            if lanes.size:
                # main-road traffic stops before the crossing road, not between its lanes ...
                lanes_out.append(lanes)
                s_out.append(np.where(lanes < n, jn.lane_conflict_lo[lanes], -jn.lane_conflict_hi[lanes]))
                # ... and a vehicle already on the crossing road stops before the crossing lane itself
                rows, pair_lanes = inside.nonzero()
                lane_c = cl[sel][rows]
                lo = jn.pair_conflict_lo[lane_c, pair_lanes]
                hi = jn.pair_conflict_hi[lane_c, pair_lanes]
                lanes_out.append(pair_lanes)
                s_out.append(np.where(pair_lanes < n, lo, -hi))
        if not lanes_out:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        return np.concatenate(lanes_out), np.concatenate(s_out)

    def _stream_crossing(self) -> None:
        r = self.cross_length
        for j in np.flatnonzero(self.active):
            for c_lane in range(self.n_lanes):
                if self.time < self.next_arrival[j, c_lane]:
                    continue
                sel = (self.cross_j == j) & (self.cross_lane == c_lane)
                v_des, length, width, off = self._draw_vehicle()
                s0 = -r + length / 2
                v0 = v_des
                if _any(sel):
                    rear = self.cross[CS, sel] - 0.5 * self.cross[CLEN, sel]
                    k = int(np.argmin(rear))
                    if rear[k] - length < s0 + DISTANCE_WANTED:
                        continue  # entry blocked by a queue: the arrival waits
                    v0 = min(v_des, float(self.cross[CV, sel][k]))
                self.add_crossing(int(j), c_lane, s0, v0, v_des, length, width, off)
                self.next_arrival[j, c_lane] += self._headway(self.cross_flow[j, c_lane])
        gone = self.cross[CS] - 0.5 * self.cross[CLEN] > r
        if _any(gone):
            self._keep_cross(~gone)

    # ------------------------------------------------------------------ streaming window
    def _stream(self, ego_x: float) -> None:
        lo, hi = ego_x - self.behind, ego_x + self.ahead
        m = self.main
        out = (m[X] < lo) | (m[X] > hi)
        if _any(out):
            keep = ~out
            self.main = m = m[:, keep]
            self.lane = self.lane[keep]
        new: list[tuple] = []
        new_lane: list[int] = []
        ego_lane = self.geometry.ego_lane_of(self._ego_y) if self._ego_in_lanes else -1
        lane_arr = self.lane
        lane_now = self._lane_now()
        for lane in range(self.n_lanes):
            flow = self.flow[lane]
            if flow <= 0:
                continue
            sel = (lane_arr == lane) | (lane_now == lane)
            xs, vs = m[X, sel], m[V, sel]
            if lane == ego_lane:
                xs, vs = np.append(xs, ego_x), np.append(vs, self._ego_v)
            forward = self.lane_dir[lane] > 0
            if xs.size == 0:
                v_des, length, width, off, spacing = self._pending(lane, 0)
                del self._next[(lane, 0)]
                x = lo + self.rng.uniform(0.0, 1.0) * spacing
                new.append((x, 0.0, v_des, v_des, length, width, off))
                new_lane.append(lane)
                x_min = x_max = x
                v_min = v_max = v_des
            else:
                k = int(np.argmin(xs))
                x_min, v_min = float(xs[k]), float(vs[k])
                k = int(np.argmax(xs))
                x_max, v_max = float(xs[k]), float(vs[k])
            while True:  # rear edge
                v_des, length, width, off, spacing = self._pending(lane, 0)
                x = x_min - spacing
                if x < lo:
                    break
                del self._next[(lane, 0)]
                v0 = min(v_des, v_min) if forward else v_des
                new.append((x, 0.0, v0, v_des, length, width, off))
                new_lane.append(lane)
                x_min, v_min = x, v0
            while True:  # front edge
                v_des, length, width, off, spacing = self._pending(lane, 1)
                x = x_max + spacing
                if x > hi:
                    break
                del self._next[(lane, 1)]
                v0 = v_des if forward else min(v_des, v_max)
                new.append((x, 0.0, v0, v_des, length, width, off))
                new_lane.append(lane)
                x_max, v_max = x, v0
        if new and _any(self.active):
            # never spawn onto or just before a simulated junction (an emptied lane is refilled
            # across the whole window at once)
            xs_new = np.array([row[0] for row in new])
            keep = np.ones(xs_new.size, dtype=bool)
            for lo_j, hi_j in self._j_box[self.active]:
                keep &= (xs_new < lo_j - JUNCTION_WINDOW_MARGIN) | (xs_new > hi_j + JUNCTION_WINDOW_MARGIN)
            new = [row for row, k in zip(new, keep) if k]
            new_lane = [lane for lane, k in zip(new_lane, keep) if k]
        if new:
            cols = np.zeros((N_MAIN_FIELDS, len(new)))
            arr = np.array(new).T
            cols[[X, Y, V, VDES, LEN, WID, OFF]] = arr
            lanes = np.array(new_lane, dtype=np.int64)
            cols[Y] = self.lane_y[lanes] + cols[OFF]
            cols[DIR] = self.lane_dir[lanes]
            cols[TIMER] = self.rng.uniform(0.0, LANE_CHANGE_DELAY, size=len(new))
            self.main = np.concatenate([self.main, cols], axis=1)
            self.lane = np.concatenate([self.lane, lanes])

    _ego_y = 0.0
    _ego_v = 0.0
    _ego_in_lanes = False

    def set_ego(self, y: float, v: float) -> None:
        """The ego's lateral position and speed, for the spawn occupancy check."""
        self._ego_y = y
        self._ego_v = v
        self._ego_in_lanes = -self.geometry.half_width <= y <= 0.0

    # ------------------------------------------------------------------ views
    def vehicles(
        self, mask_x: tuple[float, float] | None = None, kinds_for_ego_x: float | None = None
    ) -> tuple[np.ndarray, ...]:
        """(x, y, heading, speed, length, width) of all traffic (optionally with x in a range).

        Main-road vehicles come first (``n_main`` of them without a mask), then crossing ones.
        With ``kinds_for_ego_x`` (the ego's x) two more arrays follow: ``direction`` (+1 / -1
        for main-road vehicles of the ego's direction / oncoming, 0 for crossing vehicles) and
        ``pending`` (a crossing vehicle that has not cleared the main road yet, at a junction
        whose conflict area is not behind the ego).
        """
        m = self.main
        if mask_x is not None:
            x = m[X]
            mm = m[:, (x > mask_x[0]) & (x < mask_x[1])]
        else:
            mm = m
        out = mm[_VIEW_ROWS]
        v_along = mm[V] * mm[DIR]
        out[2] = np.arctan2(mm[VY], v_along)
        out[3] = np.hypot(mm[V], mm[VY])
        kinds = kinds_for_ego_x is not None
        direction, pending = mm[DIR], np.zeros(mm.shape[1], dtype=bool)
        c = self.cross
        if c.shape[1]:
            cx = c[CBX] + c[CS] * c[CDX]
            cj, cl = self.cross_j, self.cross_lane
            if mask_x is not None:
                csel = (cx > mask_x[0]) & (cx < mask_x[1])
                if _any(csel):
                    c, cx, cj, cl = c[:, csel], cx[csel], cj[csel], cl[csel]
                else:
                    c = None
            if c is not None:
                cv = c[_CROSS_VIEW_ROWS]
                cv[0] = cx
                cv[1] = c[CBY] + c[CS] * c[CDY]
                out = np.concatenate([out, cv], axis=1)
                if kinds:
                    to_cross = (c[CS] - 0.5 * c[CLEN] < self._j_exit[cj, cl]) & (self._j_box[cj, 1] > kinds_for_ego_x)
                    direction = np.concatenate([direction, np.zeros(cj.size)])
                    pending = np.concatenate([pending, to_cross])
        if kinds:
            return (*out, direction, pending)
        return tuple(out)
