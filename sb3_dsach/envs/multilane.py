"""``multilane-v0``: the paper's 6-lane bidirectional road with junctions, as a highway-env env.

The env keeps highway-env's conventions (``default_config()``, ``config``, ``configure``,
``render_mode``, its viewer and road network for drawing) but replaces the per-object
simulation loop by the array-based :mod:`sb3_dsach.envs.traffic` and a pure-Python ego
model, so that one step costs well under a millisecond. highway-env ``Vehicle`` objects
exist only while rendering.

Frames: see :mod:`sb3_dsach.envs.road` (x along the ego's road, y to its left).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from highway_env.envs.common.abstract import AbstractEnv

from sb3_dsach.envs.config import MULTILANE_DEFAULTS, validate_config
from sb3_dsach.envs.conflicts import (
    CONFLICT_PATH_MARGIN,
    YIELD_STOP_MARGIN,
    block_of,
    next_conflict,
    yield_charge,
    yield_clash,
    yield_need,
)
from sb3_dsach.envs.dynamics import AX_MAX, DEFAULT_PARAMS, apply_action, bicycle_step
from sb3_dsach.envs.observation import (
    assemble,
    observation_scale_vector,
    observation_size,
    reference_errors,
    slot_priority,
    surrounding_block,
    to_ego_frame,
    wrap_to_pi,
)
from sb3_dsach.envs.rewards import cost_terms, rectangles_overlap, reward_terms
from sb3_dsach.envs.road import RoadGeometry, draw_junctions
from sb3_dsach.envs.traffic import Traffic

_any = np.logical_or.reduce  # faster than ndarray.any() on small arrays

CANDIDATES = ("left", "keep", "right")
_EVENTS = ("normal", "braking", "collision", "out_of_area")


class MultiLaneEnv(AbstractEnv):
    """Multi-lane highway with junctions, IDM/MOBIL traffic and a dynamic-bicycle ego.

    Action: ``Box(-1, 1, (2,))``, increments of (a_x, delta) (clipped, SB3 convention).
    Observation: ``Box((93,))`` float32, see :mod:`sb3_dsach.envs.observation` (``Box((98,))`` with
    ``config["conflict_observation"]``: :mod:`sb3_dsach.envs.conflicts`).
    Reward: :func:`sb3_dsach.envs.rewards.reward_terms`; safety cost in ``info["cost"]``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, config: dict | None = None, render_mode: str | None = None) -> None:
        self._preferences: dict[str, float] | None = None
        self._render_cache: dict[str, Any] = {}
        self.traffic: Traffic | None = None
        self._last_crashed = False
        self.geometry: RoadGeometry | None = None
        super().__init__(config, render_mode)

    # ------------------------------------------------------------------ config
    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        for key in ("observation", "action", "other_vehicles_type", "manual_control"):
            config.pop(key, None)
        config.update(copy.deepcopy(MULTILANE_DEFAULTS))
        return config

    def configure(self, config: dict | None) -> None:
        """Update the config (highway-env style) and validate it (``ValueError`` on bad values)."""
        if config:
            known = set(self.default_config())
            unknown = sorted(set(config) - known)
            if unknown:
                raise ValueError(
                    f"unknown multilane-v0 config keys {unknown}; see MultiLaneEnv.default_config()"
                )
        super().configure(config)
        validate_config(self.config)

    def update_metadata(self, video_real_time_ratio: float = 1.0) -> None:
        """Frames per second of rendered videos: one frame per step, real time by default."""
        self.metadata["render_fps"] = video_real_time_ratio * self.config["policy_frequency"]

    def define_spaces(self) -> None:
        """Fixed spaces: the observation/action types of highway-env are not used."""
        self.observation_type = None
        self.action_type = None
        size = observation_size(bool(self.config["conflict_observation"]))
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        gym.Env.reset(self, seed=seed, options=options)
        if options and "config" in options:
            self.configure(options["config"])
        validate_config(self.config)
        self.define_spaces()
        self.update_metadata()
        self.time = 0.0
        self.steps = 0
        self.done = False
        self._reset()
        obs, info = self._evaluate(0.0, 0.0, 0.0)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _reset(self) -> None:
        cfg = self.config
        rng = self.np_random
        self._dt = 1.0 / float(cfg["policy_frequency"])
        self._conflict = bool(cfg["conflict_observation"])
        self._scale = observation_scale_vector(cfg["observation_scales"], self._conflict)
        self._previews = [float(t) for t in cfg["preview_times"]]
        self._ego_length = float(cfg["ego_length"])
        self._ego_width = float(cfg["ego_width"])
        self._perception = float(cfg["perception_distance"])
        self._obs_behind = float(cfg["observation_behind"])
        self._radius = max(self._perception, cfg["cost_weights"]["d_front"] + 10.0)
        self._rw = dict(cfg["reward_weights"])
        self._cw = dict(cfg["cost_weights"])
        lanes, w = int(cfg["lanes_per_direction"]), float(cfg["lane_width"])
        junctions = draw_junctions(
            rng,
            int(cfg["junctions"]),
            0.0,
            tuple(cfg["first_junction_range"]),
            tuple(cfg["junction_spacing"]),
            tuple(cfg["junction_angle_range"]),
            w,
            lanes,
            max_width=float(cfg["vehicle_width_range"][1]),
            max_offset=max(abs(float(o)) for o in cfg["lateral_offset_range"]),
        )
        self.geometry = RoadGeometry(w, lanes, 0.0, float(cfg["route_length"]), junctions)
        self.traffic = Traffic(self.geometry, cfg, rng)
        self.v_ref = float(rng.uniform(*cfg["desired_speed_range"]))
        self._place_ego_in_traffic()
        self.traffic.populate_crossing(0.0)
        self.ref_lane = self._draw_reference_lane()
        self._redraw_p = 1.0 - math.exp(-float(cfg["reference_redraw_rate"]) * self._dt)
        self.a_x = self.delta = 0.0
        self.a_x_prev = self.delta_prev = 0.0
        self._render_cache = {}
        self.road = None
        self.controlled_vehicles = []

    def _place_ego_in_traffic(self) -> None:
        """The ego takes the place of a traffic vehicle of its direction near x = 0."""
        cfg, rng, tr, g = self.config, self.np_random, self.traffic, self.geometry
        tr.populate_main(0.0)
        m = tr.main
        cand = np.flatnonzero((tr.lane < g.lanes) & (np.abs(m[0]) <= float(cfg["ego_start_range"])))
        if cand.size:
            i = int(cand[rng.integers(cand.size)])
            x0, y0, v0 = float(m[0, i]), float(m[1, i]), float(m[2, i])
            tr.remove_main(i)
            tr.main[0] -= x0  # the route starts where the ego starts
        else:  # no traffic in the ego's direction: start in a random lane, clear the spot
            lane = int(rng.integers(g.lanes))
            y0, v0 = g.lane_centre(lane), float(rng.uniform(0.0, self.v_ref))
            clash = (tr.lane == lane) & (np.abs(m[0]) < 15.0)
            for i in np.flatnonzero(clash)[::-1]:
                tr.remove_main(int(i))
        y = y0 + float(rng.normal(0.0, cfg["initial_lateral_std"]))
        half = 0.5 * self._ego_width
        y = min(max(y, -g.half_width + half), -half)
        phi = float(rng.normal(0.0, cfg["initial_heading_std"]))
        u = min(max(v0 + float(rng.normal(0.0, cfg["initial_speed_std"])), 0.0), self.v_ref)
        self.state = (0.0, y, phi, u, 0.0, 0.0)
        tr.set_ego(y, u)

    def _draw_reference_lane(self, y: float | None = None) -> int:
        """A lane next to (or of) the ego's lane at ``y`` (default: the ego's), from the env's generator."""
        lane = self.geometry.ego_lane_of(self.state[1] if y is None else y)
        options = [k for k in (lane - 1, lane, lane + 1) if 0 <= k < self.geometry.lanes]
        return int(options[self.np_random.integers(len(options))])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.traffic is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.size != 2:
            raise ValueError(f"multilane-v0 actions have 2 entries (Delta a_x, Delta delta), got {action!r}")
        a0, a1 = float(a[0]), float(a[1])
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"multilane-v0 got a non-finite action {action!r}")
        self.a_x_prev, self.delta_prev = self.a_x, self.delta
        self.a_x, self.delta = apply_action(a0, a1, self.a_x, self.delta)
        self.state = bicycle_step(self.state, self.a_x, self.delta, self._dt, DEFAULT_PARAMS)
        x, y, phi, u, v, _ = self.state
        tr = self.traffic
        tr.set_ego(y, u)
        tr.step((x, y, u * math.cos(phi) - v * math.sin(phi), self._ego_length, self.v_ref))
        self.steps += 1
        self.time = self.steps * self._dt  # not a running sum: 30 000 x 0.1 s ends at 3000 s, not one step later
        if self._redraw_p > 0.0 and self.np_random.random() < self._redraw_p:
            self.ref_lane = self._draw_reference_lane()
        obs, info = self._evaluate(self.a_x - self.a_x_prev, self.delta - self.delta_prev, 1.0)
        arrived = info["arrived"]
        terminated = info["crashed"] or info["out_of_area"] or (arrived and bool(self.config["arrival_terminates"]))
        truncated = (not terminated) and (arrived or self.time >= float(self.config["duration"]) - 1e-9)
        self.done = terminated or truncated
        if self.render_mode == "human":
            self.render()
        return obs, info["reward_terms"]["reward"], terminated, truncated, info

    # ------------------------------------------------------------------ measurements
    def _yield_cost(self, nxt, front: float, rear: float, u: float) -> float:
        """``c_yield`` (:func:`sb3_dsach.envs.conflicts.yield_charge`) at the next conflict area
        ``nxt`` (:func:`~sb3_dsach.envs.conflicts.next_conflict`): from the deceleration
        :func:`~sb3_dsach.envs.conflicts.yield_need` says a yield takes and, in the second form
        (``s_yd`` > 0), whether the committed ego's passage overlaps a crossing vehicle's
        (:func:`~sb3_dsach.envs.conflicts.yield_clash` without a time margin)."""
        if nxt is None:
            return 0.0
        lo, _, occ = nxt
        d_entry = lo - front
        need = yield_need(occ, d_entry, front, rear, u, self.v_ref, AX_MAX, 0.5 * AX_MAX, stop_margin=YIELD_STOP_MARGIN)
        cw = self._cw
        committed = (
            cw["s_yd"] > 0.0
            and d_entry <= YIELD_STOP_MARGIN
            and (d_entry <= 0.0 or u >= 0.3)
            and yield_clash(occ, front, rear, u, self.v_ref, AX_MAX, 0.5 * AX_MAX, time_margin=0.0)
        )
        return yield_charge(need, committed, cw["rho_yd"], cw["b_yd"], cw["b_ego"], cw["s_yd"])

    def _evaluate(self, d_a_x: float, d_delta: float, _unused: float) -> tuple[np.ndarray, dict]:
        """Observation and info of the current state (no state change)."""
        x, y, phi, u, v, w = self.state
        g = self.geometry
        xs, ys, hs, vs, ls, ws, direction, pending = self.traffic.vehicles(
            (x - self._radius, x + self._radius), kinds_for_ego_x=x
        )
        x_e, y_e, h_rel = to_ego_frame(xs - x, ys - y, hs, phi)
        crashed = False
        if x_e.size:
            reach = 0.5 * (math.hypot(self._ego_length, self._ego_width)) + 0.5 * np.hypot(ls, ws)
            near = x_e * x_e + y_e * y_e < reach * reach
            if _any(near):
                crashed = bool(
                    _any(
                        rectangles_overlap(
                            x_e[near],
                            y_e[near],
                            h_rel[near],
                            ls[near],
                            ws[near],
                            self._ego_length,
                            self._ego_width,
                        )
                    )
                )
        self._last_crashed = crashed
        d_left, d_right = g.boundary_distances(y)
        out_of_area = d_left < 0.0 or d_right < 0.0
        arrived = (not crashed) and (not out_of_area) and x >= g.x_end
        lane_offset = self._lane_offsets(ys, y)
        same_direction = direction > 0.0
        priority = slot_priority(
            xs - x, lane_offset, same_direction, pending, self._cw["d_front"], self._obs_behind
        )
        o_sur = surrounding_block(x_e, y_e, h_rel, vs, ls, ws, self._perception, priority=priority)
        side = same_direction & (np.abs(lane_offset) == 1)
        rear = same_direction & (lane_offset == 0)
        cterms = cost_terms(
            x_e, y_e, ls, ws, self._ego_length, self._ego_width, u, d_left, d_right, self._cw,
            side=side, rear=rear, v_along=vs * np.cos(h_rel), look_ahead=self._perception,
            h_rel=h_rel if self._cw["path_footprint"] else None,
        )
        front_gap = cterms.pop("front_gap")
        ego_front, ego_rear = x + 0.5 * self._ego_length, x - 0.5 * self._ego_length
        nxt = None  # the next conflict area, for the conflict block and c_yield alike
        if self._conflict or self._cw["rho_yd"] > 0.0:
            nxt = next_conflict(
                g, self.traffic, x, y, self._ego_length, self._ego_width, self._perception, CONFLICT_PATH_MARGIN
            )
        cterms["c_yield"] = self._yield_cost(nxt, ego_front, ego_rear, u) if self._cw["rho_yd"] > 0.0 else 0.0
        cterms["collision"] = self._cw["collision_penalty"] if crashed else 0.0
        cterms["out_of_area"] = self._cw["out_of_area_penalty"] if out_of_area else 0.0
        cost = (
            cterms["c_front"]
            + cterms["c_space"]
            + cterms["c_rear"]
            + cterms["c_b"]
            + cterms["collision"]
            + cterms["out_of_area"]
            + cterms["c_approach"]
            + cterms["c_safe_gap"]
            + cterms["c_yield"]
        )
        y_ref = g.lane_centre(self.ref_lane)
        o_ref = reference_errors(y, phi, u, y_ref, self.v_ref, self._previews)
        e_y, e_phi, e_v = y - y_ref, wrap_to_pi(phi), u - self.v_ref
        rterms = reward_terms(e_y, e_v, e_phi, w, self.a_x, self.delta, d_a_x, d_delta, self._rw)
        o_b = (d_left, d_right)
        o_ego = (u, v, w, self.delta, self.a_x, self.delta_prev, self.a_x_prev)
        o_conf = block_of(nxt, ego_front, ego_rear, self._perception) if self._conflict else None
        self._blocks = (o_b, o_ego, o_sur, o_conf)
        obs = assemble(o_b, o_ego, o_ref, o_sur, self._scale, o_conf)
        if crashed:
            event = "collision"
        elif out_of_area:
            event = "out_of_area"
        elif self.a_x < self.config["braking_threshold"] or front_gap < self.config["braking_gap"]:
            event = "braking"
        else:
            event = "normal"
        ego_lane = g.ego_lane_of(y)
        diff = self.ref_lane - ego_lane
        info = {
            "cost": cost,
            "cost_terms": cterms,
            "reward_terms": rterms,
            "crashed": crashed,
            "out_of_area": out_of_area,
            "arrived": arrived,
            "event": event,
            "speed": math.hypot(u, v),
            "v_ref": self.v_ref,
            "e_y": e_y,
            "e_phi": e_phi,
            "e_v": e_v,
            "a_x": self.a_x,
            "delta": self.delta,
            "distance": x - g.x_start,
            "route_length": g.route_length,
            "reference": "keep" if diff == 0 else ("left" if diff < 0 else "right"),
            "lane": ego_lane,
            "reference_lane": self.ref_lane,
            "n_vehicles": self.traffic.n_vehicles,
        }
        return obs, info

    def _lane_offsets(self, ys: np.ndarray, y: float) -> np.ndarray:
        """Lane of vehicles at world ``ys`` relative to the ego's lane (99 outside the ego's direction)."""
        g = self.geometry
        in_lanes = (ys >= -g.half_width) & (ys <= 0.0)
        return np.where(in_lanes, np.floor(-ys / g.lane_width) - g.ego_lane_of(y), 99.0)

    # ------------------------------------------------------------------ reference candidates
    def _candidate_lanes(self) -> dict[str, int | None]:
        lane = self.geometry.ego_lane_of(self.state[1])
        n = self.geometry.lanes
        return {
            "left": lane - 1 if lane - 1 >= 0 else None,
            "keep": lane,
            "right": lane + 1 if lane + 1 < n else None,
        }

    def candidate_observations(self) -> dict[str, np.ndarray | None]:
        """The observation the policy would see with each candidate lane as reference.

        Keys ``"left"``, ``"keep"``, ``"right"`` relative to the lane the ego is in now
        (same v_ref); ``None`` where that lane does not exist. No state change.
        """
        _, y, phi, u, _, _ = self.state
        o_b, o_ego, o_sur, o_conf = self._blocks
        out: dict[str, np.ndarray | None] = {}
        for name, lane in self._candidate_lanes().items():
            if lane is None:
                out[name] = None
                continue
            o_ref = reference_errors(y, phi, u, self.geometry.lane_centre(lane), self.v_ref, self._previews)
            out[name] = assemble(o_b, o_ego, o_ref, o_sur, self._scale, o_conf)
        return out

    def set_reference(self, choice: str) -> None:
        """Make candidate ``choice`` ("left", "keep" or "right") the reference lane."""
        if choice not in CANDIDATES:
            raise ValueError(f"reference choice must be one of {CANDIDATES}, got {choice!r}")
        lane = self._candidate_lanes()[choice]
        if lane is None:
            raise ValueError(f"there is no {choice!r} lane next to the ego's lane")
        self.ref_lane = lane

    def set_action_preferences(self, values: Mapping[str, float] | None) -> None:
        """Values drawn as three bars (left, keep, right) in rendered frames; None hides them."""
        if values is None:
            self._preferences = None
            return
        prefs: dict[str, float] = {}
        for key, value in values.items():
            if key not in CANDIDATES:
                raise ValueError(f"action preference keys must be in {CANDIDATES}, got {key!r}")
            if value is not None and not math.isfinite(float(value)):
                raise ValueError(f"action preference {key!r} must be finite, got {value!r}")
            prefs[key] = None if value is None else float(value)
        self._preferences = prefs

    @property
    def n_vehicles(self) -> int:
        """Number of traffic vehicles currently simulated (main road and crossing roads)."""
        return 0 if self.traffic is None else self.traffic.n_vehicles

    @property
    def observation_scale(self) -> np.ndarray:
        """Per-feature scale of the observation (divide by it to get SI values)."""
        return observation_scale_vector(self.config["observation_scales"], bool(self.config["conflict_observation"]))

    # ------------------------------------------------------------------ scripted scenes (tests, demos)
    def place_scene(
        self,
        ego: Mapping[str, float],
        vehicles: Sequence[Mapping[str, Any]] = (),
        crossing: Sequence[Mapping[str, Any]] = (),
        reference_lane: int | None = None,
        v_ref: float | None = None,
        streaming: bool = False,
    ) -> tuple[np.ndarray, dict]:
        """Replace the scene by a hand-built one (for tests and scripted scenes).

        ``ego``: keys x, y, phi, u, v, w, a_x, delta (missing ones are 0; y defaults to
        the centre of lane 1). ``vehicles``: main-road traffic, each with ``x``, ``lane``
        and optionally ``speed``, ``v_des``, ``length``, ``width``, ``y``. ``crossing``:
        crossing vehicles with ``junction``, ``lane``, ``s`` and optionally ``speed``...
        All existing traffic is removed; with ``streaming=False`` no vehicle is spawned
        or removed afterwards. Returns ``(obs, info)`` of the new state.
        """
        if self.traffic is None:
            self.reset()
        g, tr = self.geometry, self.traffic
        tr.clear()
        tr.streaming = streaming
        for veh in vehicles:
            veh = dict(veh)
            tr.add_main(
                float(veh.pop("x")),
                int(veh.pop("lane")),
                float(veh.pop("speed", 0.0)),
                veh.pop("v_des", None),
                float(veh.pop("length", 4.8)),
                float(veh.pop("width", 1.9)),
                0.0,
                veh.pop("y", None),
            )
            if veh:
                raise ValueError(f"unknown vehicle keys {sorted(veh)}")
        for veh in crossing:
            veh = dict(veh)
            tr.add_crossing(
                int(veh.pop("junction")),
                int(veh.pop("lane")),
                float(veh.pop("s")),
                float(veh.pop("speed", 0.0)),
                veh.pop("v_des", None),
                float(veh.pop("length", 4.8)),
                float(veh.pop("width", 1.9)),
            )
            if veh:
                raise ValueError(f"unknown crossing vehicle keys {sorted(veh)}")
        for veh in crossing:
            tr.active[int(veh["junction"])] = True
            tr.crossing_enabled = True
        unknown = sorted(set(ego) - {"x", "y", "phi", "u", "v", "w", "a_x", "delta"})
        if unknown:
            raise ValueError(f"unknown ego keys {unknown}")
        self.state = (
            float(ego.get("x", 0.0)),
            float(ego.get("y", g.lane_centre(1 if g.lanes > 1 else 0))),
            float(ego.get("phi", 0.0)),
            float(ego.get("u", 0.0)),
            float(ego.get("v", 0.0)),
            float(ego.get("w", 0.0)),
        )
        self.a_x = self.a_x_prev = float(ego.get("a_x", 0.0))
        self.delta = self.delta_prev = float(ego.get("delta", 0.0))
        tr.set_ego(self.state[1], self.state[3])
        if v_ref is not None:
            self.v_ref = float(v_ref)
        self.ref_lane = g.ego_lane_of(self.state[1]) if reference_lane is None else int(reference_lane)
        if not 0 <= self.ref_lane < g.lanes:
            raise ValueError(f"reference_lane must be in [0, {g.lanes - 1}], got {reference_lane!r}")
        return self._evaluate(0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """Draw the scene with highway-env's viewer (road network, vehicles) plus overlays."""
        if self.render_mode is None:
            gym.logger.warn(
                'You are calling render method without specifying any render mode, e.g. gym.make("multilane-v0", '
                'render_mode="rgb_array")'
            )
            return None
        from sb3_dsach.envs.rendering import MultiLaneViewer, sync_road

        sync_road(self)
        if self.viewer is None:
            self.viewer = MultiLaneViewer(self)
        self.enable_auto_render = True
        self.viewer.display()
        if not self.viewer.offscreen:
            self.viewer.handle_events()
        if self.render_mode == "rgb_array":
            return self.viewer.get_image()
        return None

    def _automatic_rendering(self) -> None:  # one frame per step: nothing in between
        return None
