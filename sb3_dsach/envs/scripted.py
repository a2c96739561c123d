"""Rule-based drivers for ``multilane-v0``: the baseline RL is compared against.

:class:`IDMDriver` is a privileged, hand-written driver: an IDM-style car follower with
a generous time gap, a braking-distance check (the ego brakes at most 1.5 m/s^2), a
moderate junction approach speed and junction yielding, and a lane-keeping steering
law. It is an ``obs -> action`` callable (the observation itself is ignored), so it
plugs into :func:`sb3_dsach.workflow.evaluation.evaluate_policy_scenarios` like a model::

    env = gym.make("multilane-v0")
    driver = make_scripted_driver("idm", env)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(driver(obs))

What it reads (all from ``env.unwrapped``, at every call; it changes nothing):

- the ego: ``state`` (x, y, phi, u, v, w), the actuator states ``a_x`` and ``delta``,
  ``v_ref``, ``steps`` and ``time`` (a new episode starts at step 0), ``traffic`` (its
  identity, to notice a reset), ``ref_lane`` (only with ``follow_reference=True``),
  ``config["ego_length"]`` and ``config["ego_width"]``;
- the road, ``geometry``: ``lane_width``, ``lanes``, ``lane_centre()``,
  ``ego_lane_of()``, and per junction ``x``, ``box_lo`` / ``box_hi``,
  ``lane_conflict_lo`` / ``lane_conflict_hi``, ``sin`` / ``cos`` of the crossing angle;
- main-road traffic, ``traffic.main`` rows X, Y, V, LEN, WID, DIR (leaders in the
  ego's lane band, a slow vehicle just beyond the conflict area);
- crossing traffic, ``traffic.cross`` rows CS, CV, CVDES, CLEN, CWID, CBX, CBY, CDX,
  CDY (position on its line), CCOMMIT (committed), CHOLD (where a committed vehicle
  waits), and ``traffic.cross_j`` (its junction).

The rules (the smallest desired acceleration wins; it is reached with the increment
action, ``Delta a_x`` <= 0.25 m/s^2 per step, clipped to [-1, 1]):

1. *Free road*: the IDM free term ``a_max (1 - (u / v0)^4)`` with ``a_max`` = 0.8 m/s^2
   (the actuator's upper limit) and ``v0 = min(v_ref, junction cap)``.
2. *Leader*: the nearest vehicle ahead in the ego's way: ego-direction main-road
   vehicles whose footprint overlaps the ego's *band* (its lane's y interval joined with
   its own footprint + 0.3 m), and committed crossing vehicles that are (or within
   ``1 + time_margin`` s will be) on the ego's *path* (its body's y interval, now and
   centred in its lane, + ``path_margin``) when the ego gets there, as standing
   obstacles. IDM interaction with time gap ``time_gap``, standstill gap ``standstill``
   and comfortable deceleration ``comfort_braking``; plus a braking-distance check: the
   deceleration that stops the ego ``min_gap`` behind a leader that itself brakes at
   ``leader_braking``; beyond ``planning_braking`` the driver brakes that hard at once.
3. *Junction approach*: before a conflict area the speed is capped to
   ``sqrt(v_junction^2 + 2 approach_braking d)`` (``d``: front bumper to the lane's
   ``lane_conflict_lo``), so the ego arrives at a moderate speed and can stop.
4. *Yielding*: for every committed crossing vehicle not yet past the ego's path (and
   not waiting, ``CHOLD``, before it) the driver predicts when it enters and leaves the
   path (entering at 3 m/s^2, leaving at 1 m/s^2, up to its desired speed; never, if it
   will wait on the path) and the x range it covers there, and when the ego would
   enter and leave that x range (at 0.8 and 0.4 m/s^2 up to v_ref). If the two
   intervals overlap (widened by ``time_margin``), or a slow (< 3 m/s) vehicle of the
   ego's lane stands in the area or within an ego length beyond it, and the ego can still stop
   (at ``max_braking``, actuator ramp included) with its front ``stop_margin`` before
   ``lane_conflict_lo``, that stop position becomes a standing leader (constant
   deceleration ``u^2 / 2d`` once above 0.4 m/s^2). Closer than that it goes on.
5. *Lateral*: keep the centre of the held lane (the lane at the start; with
   ``follow_reference=True`` the reference lane once it is clear): heading target
   ``-atan(e_y / (tau_y max(u, 3)))`` (at most 0.1 rad), yaw-rate target
   ``(phi_target - phi) / tau_phi``, steering = kinematic angle of that yaw rate
   (wheelbase / u) + ``k_w`` (yaw-rate target - yaw rate), reached with the steering
   increment (<= 0.0065 rad per step).

``driver.last`` holds the latest decision (``reason``: "free", "follow" or "yield jK";
the desired ``acceleration`` [m/s^2]; the leader gap and speed, the speed cap, the stop
distance, the conflicting crossing vehicle) for plots, debugging and
``train --brake-label-repeat``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sb3_dsach.envs.conflicts import crossing_occupancy, ego_path, passage_clashes, travel_time
from sb3_dsach.envs.dynamics import AX_MAX, AX_MIN, DELTA_AX_MAX, DELTA_STEER_MAX, STEER_MAX
from sb3_dsach.envs.traffic import DIR, LEN, WID, V, X, Y

_WHEELBASE = 1.06 + 1.85  # lf + lr of the ego's bicycle model [m]

__all__ = ["SCRIPTED_DRIVERS", "IDMDriver", "make_scripted_driver"]


def idm_desired_acceleration(
    v: float,
    v0: float,
    gap: float | None,
    v_lead: float,
    a_max: float,
    b_comf: float,
    time_gap: float,
    standstill: float,
    exponent: float = 4.0,
) -> float:
    """IDM: ``a_max (1 - (v / v0)^delta - (s* / s)^2)``, ``s* = s0 + v T + v (v - v_lead) / (2 sqrt(a b))``.

    ``gap`` is the bumper-to-bumper distance to the leader (``None``: free road);
    ``exponent`` is IDM's delta (4 in the original model).
    """
    r = v / max(v0, 0.1)
    acc = a_max * (1.0 - r**exponent)
    if gap is not None:
        s_star = standstill + max(0.0, v * time_gap + v * (v - v_lead) / (2.0 * math.sqrt(a_max * b_comf)))
        acc -= a_max * (s_star / max(gap, 0.1)) ** 2
    return acc


class IDMDriver:
    """IDM car follower with junction yielding and lane keeping, reading ``env.unwrapped``.

    :param env: a ``multilane-v0`` env (wrapped or not); its state is read at every call.
        ``None``: unbound, call :meth:`bind` before the first action (a pickled driver is
        unbound too, so that process-pool workers bind it to their own env).
    :param time_gap: IDM desired time gap T [s].
    :param standstill: IDM standstill bumper gap s0 [m].
    :param comfort_braking: IDM comfortable deceleration b [m/s^2].
    :param free_exponent: IDM's delta, how sharply the free term fades near the desired speed.
    :param planning_braking: deceleration the kinematic leader check plans with [m/s^2].
    :param max_braking: deceleration up to which a stop before the conflict area counts as
        feasible [m/s^2] (the actuator's limit is 1.5).
    :param leader_braking: deceleration assumed for a braking leader [m/s^2].
    :param min_gap: bumper gap the kinematic check keeps to a stopped leader [m].
    :param v_junction: speed cap at a conflict area's entry [m/s].
    :param approach_braking: deceleration of the approach speed profile [m/s^2].
    :param time_margin: time margin around the ego's passage of a crossing lane band [s].
    :param stop_margin: distance of the ego's front to ``lane_conflict_lo`` when it yields [m].
    :param path_margin: lateral margin around the ego's body for crossing vehicles [m].
    :param lookahead: distance ahead in which leaders are searched [m].
    :param tau_y: lateral convergence time constant [s].
    :param tau_phi: heading convergence time constant [s].
    :param k_w: yaw-rate feedback gain [rad / (rad/s)].
    :param follow_reference: move to ``env.unwrapped.ref_lane`` when that lane is clear.
    :param junction_yielding: rule 4 on (False: an ablation that only follows leaders).
    :param lane_from_ego: hold the lane the ego is in at every call, instead of the lane the
        driver chose (for labelling states another policy drove, where the two part ways).
    """

    def __init__(
        self,
        env: Any = None,
        time_gap: float = 2.5,
        standstill: float = 10.0,
        comfort_braking: float = 1.0,
        free_exponent: float = 4.0,
        planning_braking: float = 1.2,
        max_braking: float = 1.4,
        leader_braking: float = 3.0,
        min_gap: float = 4.0,
        v_junction: float = 8.0,
        approach_braking: float = 0.6,
        time_margin: float = 1.0,
        stop_margin: float = 2.0,
        path_margin: float = 0.5,
        lookahead: float = 120.0,
        tau_y: float = 1.5,
        tau_phi: float = 0.6,
        k_w: float = 0.02,
        follow_reference: bool = False,
        junction_yielding: bool = True,
        lane_from_ego: bool = False,
    ) -> None:
        self.env = env
        self.time_gap = float(time_gap)
        self.standstill = float(standstill)
        self.comfort_braking = float(comfort_braking)
        self.free_exponent = float(free_exponent)
        self.planning_braking = float(planning_braking)
        self.max_braking = float(max_braking)
        self.leader_braking = float(leader_braking)
        self.min_gap = float(min_gap)
        self.v_junction = float(v_junction)
        self.approach_braking = float(approach_braking)
        self.time_margin = float(time_margin)
        self.stop_margin = float(stop_margin)
        self.path_margin = float(path_margin)
        self.lookahead = float(lookahead)
        self.tau_y = float(tau_y)
        self.tau_phi = float(tau_phi)
        self.k_w = float(k_w)
        self.follow_reference = bool(follow_reference)
        self.junction_yielding = bool(junction_yielding)
        self.lane_from_ego = bool(lane_from_ego)
        self.reset()

    # ------------------------------------------------------------------ episode state
    def bind(self, env: Any) -> IDMDriver:
        """Drive ``env`` from now on (returns the driver)."""
        self.env = env
        self.reset()
        return self

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["env"] = None  # envs do not pickle; the receiver binds its own
        return state

    def reset(self) -> None:
        """Forget the held lane (called automatically when a new episode starts)."""
        self._lane: int | None = None
        self._traffic_id: int | None = None
        self.last: dict[str, Any] = {}

    @property
    def _u(self) -> Any:
        return self.env.unwrapped

    @property
    def lane(self) -> int | None:
        """The lane the driver holds (0 .. n-1 of the ego's direction; None before the first action)."""
        return self._lane

    def _sync_episode(self) -> None:
        if self.env is None:
            raise RuntimeError("the driver is not bound to an env: pass env= or call bind(env)")
        e = self._u
        if e.traffic is None:
            raise RuntimeError("reset the env before asking the driver for an action")
        if self._lane is None or e.steps == 0 or id(e.traffic) != self._traffic_id:
            self.reset()
            self._traffic_id = id(e.traffic)
        if self._lane is None or self.lane_from_ego:
            self._lane = e.geometry.ego_lane_of(e.state[1])

    # ------------------------------------------------------------------ action
    def __call__(self, obs: Any = None) -> np.ndarray:
        """Action in [-1, 1]^2 (increments of a_x and delta) for the env's current state."""
        self._sync_episode()
        e = self._u
        a_des = self.desired_acceleration()
        d_des = self.desired_steering()
        a0 = (a_des - e.a_x) / DELTA_AX_MAX
        a1 = (d_des - e.delta) / DELTA_STEER_MAX
        return np.array([min(max(a0, -1.0), 1.0), min(max(a1, -1.0), 1.0)], dtype=np.float32)

    # ------------------------------------------------------------------ longitudinal
    def _band(self, lane: int) -> tuple[float, float]:
        """World y interval of the ego's path: its lane band joined with its own footprint."""
        e = self._u
        g = e.geometry
        w = g.lane_width
        yc = g.lane_centre(lane)
        hw = 0.5 * float(e.config["ego_width"]) + 0.3
        y = e.state[1]
        return min(yc - 0.5 * w, y - hw), max(yc + 0.5 * w, y + hw)

    def _path(self, lane: int) -> tuple[float, float]:
        """World y interval the ego's body sweeps (now and centred in ``lane``) + ``path_margin``.

        Narrower than the lane band: a crossing vehicle that waits with its bumper at the
        edge of the ego's lane (``CHOLD``) is not on the ego's path.
        """
        e = self._u
        return ego_path(e.state[1], e.geometry.lane_centre(lane), float(e.config["ego_width"]), self.path_margin)

    def _crossing_times(self, ji: int, lane: int) -> dict[str, np.ndarray]:
        """Per crossing vehicle of junction ``ji`` that still matters to the ego's band.

        ``c_in`` / ``c_out``: when it enters / leaves the ego's band from now [s], arrival
        predicted with a fast acceleration (3 m/s^2), departure with a slow one (1 m/s^2),
        both up to its desired speed; ``c_out`` is inf for a vehicle waiting (``CHOLD``)
        inside the band. ``x_lo`` / ``x_hi``: the main-road x range its footprint covers
        while in the band (the pair conflict area). Vehicles not committed, past the band,
        or waiting before it are left out.
        """
        tr = self._u.traffic
        jn = self._u.geometry.junctions[ji]
        cols = np.flatnonzero(tr.cross_j == ji)
        y_lo, y_hi = self._path(lane)
        occ = crossing_occupancy(tr.cross[:, cols], jn, y_lo, y_hi)
        occ["col"] = cols[occ.pop("idx")]
        return occ

    def _junctions_near(self, front: float, rear: float) -> list[int]:
        g = self._u.geometry
        return [
            ji
            for ji, jn in enumerate(g.junctions)
            if rear <= float(jn.box_hi) and float(jn.box_lo) - front <= self.lookahead
        ]

    def _leader(self, lane: int, crossing: dict[int, dict]) -> tuple[float | None, float]:
        """(bumper gap, speed) of the nearest vehicle ahead in the ego's band (gap None: none).

        Main-road vehicles of the ego's direction whose footprint overlaps the band, and
        crossing vehicles inside the band that will still be there when the ego reaches them.
        """
        e = self._u
        x, u = e.state[0], e.state[3]
        front = x + 0.5 * float(e.config["ego_length"])
        lo, hi = self._band(lane)
        best_gap, best_v = self._main_neighbour(lo, hi, front, ahead=True)
        v_cruise = max(float(e.v_ref), 1.0)
        rear = front - float(e.config["ego_length"])
        for ct in crossing.values():
            for k in range(ct["c_in"].size):
                gap = float(ct["x_lo"][k]) - front
                if ct["x_hi"][k] < rear or gap > self.lookahead:
                    continue
                # in the band when the ego gets there (or while it is there): a standing obstacle
                t_reach = travel_time(gap, u, AX_MAX, v_cruise)
                t_clear = travel_time(float(ct["x_hi"][k]) - rear, u, 0.5 * AX_MAX, v_cruise)
                overlap = (
                    ct["c_in"][k] < t_clear + self.time_margin and ct["c_out"][k] + self.time_margin > t_reach
                )
                if overlap and ct["c_in"][k] < 1.0 + self.time_margin and gap < best_gap:
                    best_gap, best_v = gap, 0.0
        if not math.isfinite(best_gap):
            return None, 0.0
        return max(best_gap, 0.0), max(best_v, 0.0)

    def _main_neighbour(self, lo: float, hi: float, at: float, ahead: bool) -> tuple[float, float]:
        """(bumper gap, speed) of the nearest ego-direction main-road vehicle overlapping the y band
        [lo, hi] ahead of x ``at`` (or behind it); (inf, 0) if none within ``lookahead``."""
        m = self._u.traffic.main
        if not m.shape[1]:
            return math.inf, 0.0
        half = 0.5 * m[LEN]
        gaps = (m[X] - half - at) if ahead else (at - (m[X] + half))
        sel = (
            (m[DIR] > 0)
            & (m[Y] + 0.5 * m[WID] > lo)
            & (m[Y] - 0.5 * m[WID] < hi)
            & (gaps > -half)
            & (gaps < self.lookahead)
        )
        if not sel.any():
            return math.inf, 0.0
        k = int(np.argmin(gaps[sel]))
        return float(gaps[sel][k]), float(m[V, sel][k])

    def _follow(self, u: float, v0: float, gap: float | None, v_lead: float) -> float:
        acc = idm_desired_acceleration(
            u,
            v0,
            gap,
            v_lead,
            AX_MAX,
            self.comfort_braking,
            self.time_gap,
            self.standstill,
            self.free_exponent,
        )
        if gap is not None:
            # the ego must stop min_gap behind a leader braking at leader_braking
            room = gap - self.min_gap + v_lead * v_lead / (2.0 * self.leader_braking)
            need = u * u / (2.0 * max(room, 0.1))
            if need > self.planning_braking:
                acc = min(acc, -need)
        return acc

    def _stop_acceleration(self, u: float, v0: float, d: float) -> float:
        """Come to rest with the front bumper ``d`` ahead: constant deceleration u^2 / (2 d) once it
        exceeds 0.4 m/s^2, before that the free law under the speed cap sqrt(2 * 0.4 * d)."""
        if d <= 0.3:
            return -self.max_braking if u > 0.3 else -0.5
        need = u * u / (2.0 * (d - 0.3))
        v_cap = max(min(v0, math.sqrt(0.8 * (d - 0.3))), 0.5)
        acc = AX_MAX * (1.0 - (u / v_cap) ** 4)
        return min(acc, -need) if need > 0.4 else acc

    def desired_acceleration(self) -> float:
        """The smallest acceleration wanted by the rules 1-4 (clipped to the actuator range)."""
        e = self._u
        g = e.geometry
        x, _, _, u, _, _ = e.state
        ego_len = float(e.config["ego_length"])
        front, rear = x + 0.5 * ego_len, x - 0.5 * ego_len
        lane = self._lane
        v0 = float(e.v_ref)
        v_cruise = max(v0, 1.0)
        stop: float | None = None  # distance of the front bumper to a stop position
        reason = "free"
        self._conflict = None
        crossing = {ji: self._crossing_times(ji, lane) for ji in self._junctions_near(front, rear)}
        for ji, ct in crossing.items():
            jn = g.junctions[ji]
            lo, hi = float(jn.lane_conflict_lo[lane]), float(jn.lane_conflict_hi[lane])
            if rear > hi:
                continue
            d_box = lo - front
            if d_box > 0.0:
                v0 = min(v0, math.sqrt(self.v_junction**2 + 2.0 * self.approach_braking * d_box))
            d_stop = d_box - self.stop_margin
            if d_stop <= 0.0 or not self.junction_yielding:
                continue  # committed: inside the area or too close to stop before it
            # the ego's occupation of each pair conflict area, with margins
            clash, t_in, t_out = passage_clashes(ct, front, rear, u, v_cruise, AX_MAX, 0.5 * AX_MAX, self.time_margin)
            conflict = bool(clash.any())
            if conflict:
                k = int(np.argmax(clash))
                self._conflict = (
                    ji,
                    int(ct["col"][k]),
                    float(ct["c_in"][k]),
                    float(ct["c_out"][k]),
                    float(t_in[k]),
                    float(t_out[k]),
                )
            if conflict or self._exit_blocked(lane, lo, hi):
                ramp = max(e.a_x + self.max_braking, 0.0) / (10.0 * DELTA_AX_MAX) * 0.5
                if u * u / (2.0 * self.max_braking) + u * ramp <= d_stop + 0.5:
                    if stop is None or d_stop < stop:
                        stop, reason = d_stop, f"yield j{ji}"
        gap, v_lead = self._leader(lane, crossing)
        acc = self._follow(u, v0, gap, v_lead)
        if gap is not None and acc < AX_MAX * (1.0 - (u / max(v0, 0.1)) ** self.free_exponent) - 1e-9:
            reason = "follow" if reason == "free" else reason
        if stop is not None:
            a_stop = self._stop_acceleration(u, v0, stop)
            if a_stop < acc:
                acc = a_stop
            elif reason.startswith("yield"):
                reason = "follow" if gap is not None else "free"
        acc = min(max(acc, AX_MIN), AX_MAX)
        self.last = {
            "reason": reason,
            "acceleration": acc,
            "gap": gap,
            "v_lead": v_lead,
            "v0": v0,
            "stop": stop,
            "conflict": self._conflict,
        }
        return acc

    def _exit_blocked(self, lane: int, lo: float, hi: float) -> bool:
        """Is the ego's lane beyond the conflict interval too full to clear the area (a slow leader there)?"""
        e = self._u
        m = e.traffic.main
        if m.shape[1] == 0:
            return False
        ego_len = float(e.config["ego_length"])
        lo_y, hi_y = self._band(lane)
        in_band = (m[Y] + 0.5 * m[WID] > lo_y) & (m[Y] - 0.5 * m[WID] < hi_y)
        rear = m[X] - 0.5 * m[LEN]
        ahead = in_band & (m[DIR] > 0) & (rear > lo) & (rear < hi + ego_len + 2.0)
        if not ahead.any():
            return False
        # a slow vehicle of the ego's lane in the area or less than an ego length beyond it:
        # the ego would stop inside the area behind it
        return bool((m[V, ahead] < 3.0).any())

    # ------------------------------------------------------------------ lateral
    def _lane_clear(self, lane: int) -> bool:
        e = self._u
        m = e.traffic.main
        x, u = e.state[0], e.state[3]
        for jn in e.geometry.junctions:
            if jn.box_lo - 40.0 < x < jn.box_hi + 10.0:
                return False
        if m.shape[1] == 0:
            return True
        g = e.geometry
        yc = g.lane_centre(lane)
        near = np.abs(m[Y] - yc) < 0.5 * g.lane_width + 0.5 * m[WID]
        dx = m[X] - x
        ahead = near & (dx > 0) & (dx < 15.0 + u * self.time_gap)
        behind = near & (dx <= 0) & (dx > -(10.0 + m[V] * 2.0))
        return not (ahead.any() or behind.any())

    def desired_steering(self) -> float:
        """Front-wheel angle that brings the ego to the held lane's centre."""
        e = self._u
        g = e.geometry
        _, y, phi, u, _, w = e.state
        if self.follow_reference and e.ref_lane != self._lane and abs(e.ref_lane - self._lane) == 1:
            if self._lane_clear(int(e.ref_lane)):
                self._lane = int(e.ref_lane)
        e_y = y - g.lane_centre(self._lane)
        uu = max(u, 3.0)
        phi_des = -math.atan(e_y / (self.tau_y * uu))
        phi_des = min(max(phi_des, -0.1), 0.1)
        w_des = (phi_des - phi) / self.tau_phi
        delta = w_des * _WHEELBASE / uu + self.k_w * (w_des - w)
        return min(max(delta, -STEER_MAX), STEER_MAX)


SCRIPTED_DRIVERS: dict[str, type] = {"idm": IDMDriver}


def make_scripted_driver(name: str, env: Any = None, **kwargs: Any) -> IDMDriver:
    """The scripted driver ``name`` (a key of :data:`SCRIPTED_DRIVERS`) bound to ``env``
    (``None``: unbound, see :meth:`IDMDriver.bind`); ``kwargs`` are its parameters."""
    if name not in SCRIPTED_DRIVERS:
        raise ValueError(f"unknown scripted driver {name!r}; known: {sorted(SCRIPTED_DRIVERS)}")
    return SCRIPTED_DRIVERS[name](env, **kwargs)
