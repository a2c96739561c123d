"""``MultiLaneVecEnv``: N multilane-v0 scenes stepped in one numpy pass, as an SB3 ``VecEnv``.

Per scene the semantics are those of N independent ``gym.make("multilane-v0")`` envs in
SB3's ``DummyVecEnv``: scene ``i`` seeded with ``seed + i`` gives the trajectory of the single
env with that seed (``tests/test_env_vec.py`` checks it to 1e-9), and a scene that ends is
reset at once, its last observation in ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]`` set as SB3 expects; ``info["cost"]`` and the event fields are
those of the single env.

How: the traffic of all scenes lives in one :class:`~sb3_dsach.envs.batched_traffic.BatchedTraffic`
(one set of vehicle arrays); the ego models, observations, rewards and costs of all scenes are
computed here as arrays of N. One ``MultiLaneEnv`` per scene is kept as its *shell*: it builds
the scene at reset (road, traffic, ego start: rare, plain Python) and holds the scene's random
generator, and it is brought up to date with the batch before rendering, ``get_attr``,
``set_attr`` and ``env_method`` (whose changes are written back).

Use it as any VecEnv::

    from sb3_dsach import DSACH, make_multilane_vec_env
    model = DSACH("MlpPolicy", make_multilane_vec_env(20), train_freq=1, gradient_steps=1)

With ``n_envs = 20``, ``train_freq = 1`` and ``gradient_steps = 1`` one gradient step follows
every 20 env steps: the paper's "sample batch size 20".
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from sb3_dsach.envs.batched_traffic import BACKENDS, BatchedTraffic
from sb3_dsach.envs.dynamics import (
    AX_MAX,
    AX_MIN,
    DEFAULT_PARAMS,
    DELTA_AX_MAX,
    DELTA_STEER_MAX,
    STEER_MAX,
)
from sb3_dsach.envs.multilane import MultiLaneEnv
from sb3_dsach.envs.observation import N_SURROUNDING, OBS_SIZE, SUR_FEATURES, slot_priority
from sb3_dsach.envs.observation_kernels import scene_features, scene_outputs
from sb3_dsach.envs.rewards import rectangles_overlap, safe_gap

_TWO_PI = 2.0 * math.pi
_EVENTS = ("collision", "out_of_area", "braking", "normal")
_INFO_KEYS = ("cost", "crashed", "out_of_area", "arrived", "speed", "v_ref", "e_y", "e_phi", "e_v", "a_x", "delta",
              "distance", "route_length", "lane", "reference_lane", "n_vehicles")  # fmt: skip
_COST_KEYS = (
    "c_front",
    "c_space_front",
    "c_space_side",
    "c_space",
    "c_rear",
    "c_approach",
    "c_safe_gap",
    "c_b",
    "collision",
    "out_of_area",
)
_REWARD_KEYS = ("r_trac", "r_act", "r_comf", "r_live", "reward")
# the weights scene_outputs takes, in its order
_COST_WEIGHT_KEYS = ("v_eps", "rho_ft", "dt_ft", "rho_fs", "d_st", "rho_ss", "d_ss", "rho_rt", "t_rt", "rho_at", "t_at",
                     "rho_b", "d_b", "collision_penalty", "out_of_area_penalty", "rho_sg", "d_sg")  # fmt: skip
_REWARD_WEIGHT_KEYS = ("rho_y", "rho_v", "rho_phi", "rho_acc", "rho_delta", "rho_r", "r_live")


# ---------------------------------------------------------------------- pure array maths (N scenes)
def apply_actions(actions: np.ndarray, a_x: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sb3_dsach.envs.dynamics.apply_action` for arrays of N scenes."""
    a = np.clip(actions, -1.0, 1.0)
    a_new = np.clip(a_x + DELTA_AX_MAX * a[:, 0], AX_MIN, AX_MAX)
    d_new = np.clip(delta + DELTA_STEER_MAX * a[:, 1], -STEER_MAX, STEER_MAX)
    return a_new, d_new


def bicycle_steps(
    state: np.ndarray, a_x: np.ndarray, delta: np.ndarray, dt: float, p=DEFAULT_PARAMS
) -> np.ndarray:
    """:func:`sb3_dsach.envs.dynamics.bicycle_step` for a (6, N) state array (same formulas, same order)."""
    x, y, phi, u, v, w = state
    c, s = np.cos(phi), np.sin(phi)
    m, Iz, lf, lr, kf, kr = p.m, p.Iz, p.lf, p.lr, p.kf, p.kr
    out = np.empty_like(state)
    out[0] = x + dt * (u * c - v * s)
    out[1] = y + dt * (u * s + v * c)
    out[2] = phi + dt * w
    out[3] = np.maximum(u + dt * a_x, 0.0)
    lk = lf * kf - lr * kr
    out[4] = (m * v * u + dt * lk * w - dt * kf * delta * u - dt * m * u * u * w) / (m * u - dt * (kf + kr))
    out[5] = (Iz * w * u + dt * lk * v - dt * lf * kf * delta * u) / (
        Iz * u - dt * (lf * lf * kf + lr * lr * kr)
    )
    return out


def huber_array(x: np.ndarray) -> np.ndarray:
    """:func:`sb3_dsach.envs.rewards.huber` (delta 1) elementwise."""
    a = np.abs(x)
    return np.where(a <= 1.0, 0.5 * a * a, a - 0.5)


def segment_min(values: np.ndarray, segments: np.ndarray, n: int) -> np.ndarray:
    """Minimum of ``values`` per segment id in ``0 .. n-1`` (inf for empty segments)."""
    out = np.full(n, np.inf)
    if values.size:
        np.minimum.at(out, segments, values)
    return out


# ---------------------------------------------------------------------- the VecEnv
class MultiLaneVecEnv(VecEnv):
    """N multilane-v0 scenes in one numpy pass (an SB3 ``VecEnv``).

    :param n_envs: number of scenes N (>= 1)
    :param config: multilane-v0 config overrides, shared by all scenes (validated as the env does)
    :param render_mode: ``None``, ``"rgb_array"`` or ``"human"``: scene 0 is rendered
    :param backend: ``"numba"`` (compiled per-vehicle loops, the default) or ``"numpy"`` (the
        vectorised reference); the same traffic bit for bit, observations and infos equal or a
        last bit apart (the C library's ``tanh`` / ``cos`` against numpy's)
    """

    metadata = MultiLaneEnv.metadata

    def __init__(
        self, n_envs: int, config: dict | None = None, render_mode: str | None = None, backend: str = "numba"
    ) -> None:
        if isinstance(n_envs, bool) or int(n_envs) != n_envs or n_envs < 1:
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        n_envs = int(n_envs)
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        # only scene 0 renders (a "human" shell opens a window at every reset)
        self.shells = [
            MultiLaneEnv(config, render_mode=render_mode if i == 0 else None) for i in range(n_envs)
        ]
        shell = self.shells[0]
        if shell.config["conflict_observation"]:
            raise ValueError(
                "config['conflict_observation'] = True is computed by the single-scene env only; "
                "use --vec-env dummy (SB3's DummyVecEnv of MultiLaneEnv)"
            )
        if shell.config["cost_weights"]["rho_yd"] > 0.0:
            raise ValueError(
                f"config['cost_weights']['rho_yd'] = {shell.config['cost_weights']['rho_yd']!r}: c_yield is "
                "computed by the single-scene env only; use --vec-env dummy (SB3's DummyVecEnv of MultiLaneEnv)"
            )
        if shell.config["cost_weights"]["path_footprint"]:
            raise ValueError(
                "config['cost_weights']['path_footprint'] = 1: the footprint test is computed by the "
                "single-scene env only; use --vec-env dummy (SB3's DummyVecEnv of MultiLaneEnv)"
            )
        self.render_mode = render_mode
        self.traffic: BatchedTraffic | None = None
        self._actions: np.ndarray | None = None
        self._synced: set[int] = set()
        super().__init__(n_envs, shell.observation_space, shell.action_space)
        self.config = shell.config

    # ------------------------------------------------------------------ episode
    def reset(self) -> np.ndarray:
        obs = np.empty((self.num_envs, OBS_SIZE), dtype=np.float32)
        for i, shell in enumerate(self.shells):
            options = self._options[i] if self._options[i] else None
            obs[i], self.reset_infos[i] = shell.reset(seed=self._seeds[i], options=options)
        self._reset_seeds()
        self._reset_options()
        self._load_from_shells()
        self.traffic = BatchedTraffic([shell.traffic for shell in self.shells], backend=self.backend)
        return obs

    def _load_from_shells(self, indices: Iterable[int] | None = None) -> None:
        """Copy the ego and episode state of the shells (all, or ``indices``) into the arrays."""
        n = self.num_envs
        if indices is None:
            indices = range(n)
            cfg = self.config
            self._dt = 1.0 / float(cfg["policy_frequency"])
            self._duration = float(cfg["duration"])
            self._arrival_terminates = bool(cfg["arrival_terminates"])
            self._braking_threshold = float(cfg["braking_threshold"])
            self._braking_gap = float(cfg["braking_gap"])
            shell = self.shells[0]
            self._scale = shell._scale
            self._previews = np.array(shell._previews)
            self._ego_length = shell._ego_length
            self._ego_width = shell._ego_width
            self._perception = shell._perception
            self._obs_behind = shell._obs_behind
            self._radius = shell._radius
            self._rw = shell._rw
            self._cw = shell._cw
            g = shell.geometry
            self._lanes, self._lane_width, self._half_width = g.lanes, g.lane_width, g.half_width
            self._x_end = np.zeros(n)
            self._route_length = np.zeros(n)
            self.state = np.zeros((6, n))
            self.a_x, self.delta = np.zeros(n), np.zeros(n)
            self.a_x_prev, self.delta_prev = np.zeros(n), np.zeros(n)
            self.v_ref = np.zeros(n)
            self.ref_lane = np.zeros(n, dtype=np.int64)
            self.time = np.zeros(n)
            self.steps = np.zeros(n, dtype=np.int64)
            self._redraw_p = np.zeros(n)
        for i in indices:
            shell = self.shells[i]
            self.state[:, i] = shell.state
            self.a_x[i], self.delta[i] = shell.a_x, shell.delta
            self.a_x_prev[i], self.delta_prev[i] = shell.a_x_prev, shell.delta_prev
            self.v_ref[i] = shell.v_ref
            self.ref_lane[i] = shell.ref_lane
            self.time[i] = shell.time
            self.steps[i] = shell.steps
            self._redraw_p[i] = shell._redraw_p
            self._x_end[i] = shell.geometry.x_end
            self._route_length[i] = shell.geometry.route_length
            self._synced.add(i)

    def _sync_shell(self, i: int) -> MultiLaneEnv:
        """Bring shell ``i`` up to date with the batch (state, traffic, observation blocks)."""
        shell = self.shells[i]
        if i in self._synced or self.traffic is None:
            return shell
        shell.state = tuple(float(v) for v in self.state[:, i])
        shell.a_x, shell.delta = float(self.a_x[i]), float(self.delta[i])
        shell.a_x_prev, shell.delta_prev = float(self.a_x_prev[i]), float(self.delta_prev[i])
        shell.v_ref = float(self.v_ref[i])
        shell.ref_lane = int(self.ref_lane[i])
        shell.time = float(self.time[i])
        shell.steps = int(self.steps[i])
        shell.traffic = self.traffic.scene(i)
        shell._evaluate(shell.a_x - shell.a_x_prev, shell.delta - shell.delta_prev, 1.0)  # its blocks
        self._synced.add(i)
        return shell

    def _write_back(self, i: int) -> None:
        """A shell was changed from outside (``set_attr``, ``env_method``): the batch takes its state."""
        if self.traffic is None:
            return
        self._load_from_shells([i])
        self.traffic.replace(i, self.shells[i].traffic)

    # ------------------------------------------------------------------ stepping
    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            try:
                a = a.reshape(self.num_envs, 2)
            except ValueError:
                raise ValueError(
                    f"MultiLaneVecEnv expects actions of shape ({self.num_envs}, 2), got {np.shape(actions)}"
                ) from None
        if not np.isfinite(a).all():
            bad = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
            raise ValueError(f"multilane-v0 got a non-finite action {a[bad].tolist()!r} (scene {bad})")
        self._actions = a

    def step_wait(self):
        if self.traffic is None:
            raise RuntimeError("call reset() before step()")
        if self._actions is None:
            raise RuntimeError("call step_async() before step_wait()")
        actions, self._actions = self._actions, None
        self._synced.clear()
        n, dt = self.num_envs, self._dt
        self.a_x_prev, self.delta_prev = self.a_x, self.delta
        self.a_x, self.delta = apply_actions(actions, self.a_x, self.delta)
        self.state = state = bicycle_steps(self.state, self.a_x, self.delta, dt)
        x, y, phi, u, v, _ = state
        self.traffic.step(
            x, y, u * np.cos(phi) - v * np.sin(phi), u, np.full(n, self._ego_length), self.v_ref
        )
        self.steps += 1
        self.time = self.steps * dt  # as the single env: no drift of a running sum
        # the reference lane is redrawn per scene from the scene's own generator (as the single env)
        for i in np.flatnonzero(self._redraw_p > 0.0):
            shell = self.shells[i]
            if shell.np_random.random() < self._redraw_p[i]:
                self.ref_lane[i] = shell._draw_reference_lane(float(y[i]))
        obs, rewards, infos = self._evaluate(self.a_x - self.a_x_prev, self.delta - self.delta_prev)
        crashed, out_of_area, arrived = self._outcome
        terminated = crashed | out_of_area | (arrived & self._arrival_terminates)
        truncated = ~terminated & (arrived | (self.time >= self._duration - 1e-9))
        dones = terminated | truncated
        for i in np.flatnonzero(dones):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i])
            infos[i]["terminal_observation"] = obs[i].copy()
            shell = self.shells[i]
            shell.done = True
            obs[i], self.reset_infos[i] = shell.reset()
            self._load_from_shells([i])
            self.traffic.replace(i, shell.traffic)
        return obs, rewards, dones, infos

    def _ego_lane(self, y: np.ndarray) -> np.ndarray:
        k = np.floor(-y / self._lane_width).astype(np.int64)
        return np.clip(k, 0, self._lanes - 1)

    def _scene_features_numpy(self, near, x, y, phi, u, ego_lane):
        """:func:`~sb3_dsach.envs.observation_kernels.scene_features` with numpy arrays (the reference)."""
        n = self.num_envs
        cw = self._cw
        scene, xs, ys, hs, vs, ls, ws, direction, pending = near
        # ego frame (to_ego_frame)
        c, s = np.cos(phi)[scene], np.sin(phi)[scene]
        dx, dy = xs - x[scene], ys - y[scene]
        x_e = dx * c + dy * s
        y_e = -dx * s + dy * c
        h_rel = hs - phi[scene]
        # collisions
        el, ew = self._ego_length, self._ego_width
        reach = 0.5 * math.hypot(el, ew) + 0.5 * np.hypot(ls, ws)
        d2 = x_e * x_e + y_e * y_e
        close = d2 < reach * reach
        crashed = np.zeros(n, dtype=bool)
        if close.any():
            hit = rectangles_overlap(x_e[close], y_e[close], h_rel[close], ls[close], ws[close], el, ew)
            crashed[scene[close][hit]] = True
        # lanes relative to the ego's
        in_lanes = (ys >= -self._half_width) & (ys <= 0.0)
        lane_offset = np.where(in_lanes, np.floor(-ys / self._lane_width) - ego_lane[scene], 99.0)
        same_direction = direction > 0.0
        d_front = cw["d_front"]
        priority = slot_priority(
            xs - x[scene], lane_offset, same_direction, pending, d_front, self._obs_behind
        )
        # surrounding block (observation.surrounding_block): per scene, by priority then distance
        o_sur = np.zeros((n, N_SURROUNDING, SUR_FEATURES))
        idx = (d2 <= self._perception * self._perception).nonzero()[0]
        if idx.size:
            key = priority[idx] * 1.0e9 + d2[idx]
            idx = idx[np.lexsort((key, scene[idx]))]  # stable: ties keep the single env's order
            sc = scene[idx]
            starts = np.searchsorted(sc, np.arange(n))
            rank = np.arange(idx.size) - starts[sc]
            keep = rank < N_SURROUNDING
            idx, sc, rank = idx[keep], sc[keep], rank[keep]
            h = h_rel[idx]
            rows = np.stack(
                [x_e[idx], y_e[idx], np.cos(h), np.sin(h), vs[idx], ls[idx], ws[idx], np.ones(idx.size)], 1
            )
            o_sur.reshape(-1, SUR_FEATURES)[sc * N_SURROUNDING + rank] = rows
        # the cost terms' nearest-vehicle statistics (rewards.cost_terms)
        half_l = 0.5 * (el + ls)
        gap_x = np.maximum(np.abs(x_e) - half_l, 0.0)
        front = (x_e >= 0.0) & (x_e <= d_front) & (np.abs(y_e) <= cw["d_side"])
        front_gap = segment_min(gap_x[front], scene[front], n)
        x_front = segment_min(x_e[front], scene[front], n)
        side = same_direction & (np.abs(lane_offset) == 1)
        alongside = (np.abs(x_e) < half_l + cw["d_side_window"]) & side
        y_min = segment_min(np.abs(y_e[alongside]), scene[alongside], n)
        rear = same_direction & (lane_offset == 0)
        behind = rear & (x_e < 0.0) & (x_e >= -cw["d_rear"])
        v_along = vs * np.cos(h_rel)  # speeds along the ego's heading
        closing = v_along - u[scene]
        approaching = behind & (closing > 0.0)
        closing_f = -closing  # the ego's speed minus the vehicle's along the ego's heading (exact negation)
        ahead = front & (closing_f > 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ttc = segment_min(gap_x[approaching] / closing[approaching], scene[approaching], n)
            ttc_f = segment_min(gap_x[ahead] / closing_f[ahead], scene[ahead], n)
        # the largest safe-gap deficit in the lane band ahead (rewards.safe_gap)
        lane_ahead = (x_e >= 0.0) & (x_e <= self._perception) & (np.abs(y_e) <= cw["d_side"])
        d_safe = safe_gap(u[scene[lane_ahead]], v_along[lane_ahead], cw)
        deficit = -segment_min(-(d_safe - gap_x[lane_ahead]), scene[lane_ahead], n)
        return crashed, o_sur, front_gap, x_front, y_min, ttc, ttc_f, deficit

    def _evaluate(self, d_a_x: np.ndarray, d_delta: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[dict]]:
        """Observations, rewards and infos of all scenes (``MultiLaneEnv._evaluate`` as arrays)."""
        n = self.num_envs
        cw = self._cw
        x, y, phi, u, v, w = self.state
        el, ew = self._ego_length, self._ego_width
        ego_lane = self._ego_lane(y)
        if self.backend == "numba":
            near = self.traffic.vehicles_near_compiled(x, self._radius)
            crashed, o_sur, front_gap, x_front, y_min, ttc, ttc_f, deficit = scene_features(
                *near, x, y, phi, np.cos(phi), np.sin(phi), u, ego_lane, el, ew, self._half_width,
                self._lane_width, self._perception, self._obs_behind, cw["d_front"], cw["d_side"],
                cw["d_side_window"], cw["d_rear"], cw["t_sg"], cw["b_ego"], cw["b_lead"], cw["s_sg"],
            )  # fmt: skip
            obs, costs, rewards, errors, out_of_area, arrived = scene_outputs(
                crashed, front_gap, x_front, y_min, ttc, ttc_f, deficit, o_sur, self.state, self.a_x, self.delta,
                self.a_x_prev, self.delta_prev, d_a_x, d_delta, self.v_ref, self.ref_lane, self._x_end,
                self._half_width, self._lane_width, ew, self._previews, self._scale,
                np.array([cw[key] for key in _COST_WEIGHT_KEYS]), np.array([self._rw[key] for key in _REWARD_WEIGHT_KEYS]),
            )  # fmt: skip
            (
                c_front,
                c_space_front,
                c_space_side,
                c_space,
                c_rear,
                c_approach,
                c_safe_gap,
                c_b,
                collision,
                out_pen,
                cost,
            ) = costs.T
            r_trac, r_act, r_comf, r_live_a, reward = rewards.T
            e_y, e_phi, e_v = errors.T
            return self._finish(
                obs, reward, crashed, out_of_area, arrived, front_gap, ego_lane, e_y, e_phi, e_v,
                (c_front, c_space_front, c_space_side, c_space, c_rear, c_approach, c_safe_gap, c_b, collision, out_pen), cost,
                (r_trac, r_act, r_comf, r_live_a, reward),
            )  # fmt: skip
        else:
            crashed, o_sur, front_gap, x_front, y_min, ttc, ttc_f, deficit = self._scene_features_numpy(
                self.traffic.vehicles_near(x, self._radius), x, y, phi, u, ego_lane
            )
        d_left, d_right = -y, y + self._half_width
        out_of_area = (d_left < 0.0) | (d_right < 0.0)
        arrived = ~crashed & ~out_of_area & (x >= self._x_end)
        # costs (rewards.cost_terms)
        has_front = np.isfinite(front_gap)
        v_safe = np.maximum(u, cw["v_eps"])
        with np.errstate(invalid="ignore"):
            c_front = np.where(
                has_front, cw["rho_ft"] * (1.0 - np.tanh(front_gap / (v_safe * cw["dt_ft"]))), 0.0
            )
            c_space_front = np.where(has_front, cw["rho_fs"] * (1.0 - np.tanh(x_front / cw["d_st"])), 0.0)
            c_space_side = np.where(
                np.isfinite(y_min), cw["rho_ss"] * (1.0 - np.tanh(y_min / cw["d_ss"])), 0.0
            )
            c_rear = np.where(np.isfinite(ttc), cw["rho_rt"] * (1.0 - np.tanh(ttc / cw["t_rt"])), 0.0)
        c_approach = np.zeros(n)
        if cw["rho_at"] > 0.0:
            with np.errstate(invalid="ignore"):
                c_approach = np.where(
                    np.isfinite(ttc_f), cw["rho_at"] * (1.0 - np.tanh(ttc_f / cw["t_at"])), 0.0
                )
        c_safe_gap = np.zeros(n)
        if cw["rho_sg"] > 0.0:
            c_safe_gap = np.where(
                np.isfinite(deficit), cw["rho_sg"] * np.tanh(np.maximum(deficit, 0.0) / cw["d_sg"]), 0.0
            )
        g_b = np.maximum(np.minimum(d_left, d_right) - 0.5 * ew, 0.0)
        c_b = cw["rho_b"] * (1.0 - np.tanh(g_b / cw["d_b"]))
        c_space = c_space_front + c_space_side
        collision = np.where(crashed, cw["collision_penalty"], 0.0)
        out_pen = np.where(out_of_area, cw["out_of_area_penalty"], 0.0)
        cost = c_front + c_space + c_rear + c_b + collision + out_pen + c_approach + c_safe_gap
        # reward (rewards.reward_terms) and reference errors (observation.reference_errors)
        y_ref = -(self.ref_lane + 0.5) * self._lane_width  # RoadGeometry.lane_centre (ego direction)
        e_y = y - y_ref
        e_phi = np.mod(phi + math.pi, _TWO_PI) - math.pi
        e_v = u - self.v_ref
        rw = self._rw
        r_trac = (
            -rw["rho_y"] * huber_array(e_y)
            - rw["rho_v"] * huber_array(e_v)
            - rw["rho_phi"] * huber_array(e_phi)
        )
        r_act = -rw["rho_acc"] * self.a_x * self.a_x - rw["rho_delta"] * self.delta * self.delta
        r_comf = (
            -rw["rho_r"] * huber_array(w)
            - rw["rho_acc"] * d_a_x * d_a_x
            - rw["rho_delta"] * d_delta * d_delta
        )
        r_live = rw["r_live"]
        reward = r_trac + r_act + r_comf + r_live
        # observation (observation.assemble)
        vec = np.empty((n, OBS_SIZE))
        vec[:, 0] = d_left
        vec[:, 1] = d_right
        vec[:, 2:9] = np.stack([u, v, w, self.delta, self.a_x, self.delta_prev, self.a_x_prev], axis=1)
        ref = vec[:, 9:29].reshape(n, -1, 5)
        ref[:, :, 0] = -self.v_ref[:, None] * self._previews[None, :]
        ref[:, :, 1] = e_y[:, None]
        ref[:, :, 2] = np.cos(e_phi)[:, None]
        ref[:, :, 3] = np.sin(e_phi)[:, None]
        ref[:, :, 4] = e_v[:, None]
        vec[:, 29:] = o_sur.reshape(n, -1)
        vec *= self._scale
        obs = vec.astype(np.float32)
        return self._finish(
            obs, reward, crashed, out_of_area, arrived, front_gap, ego_lane, e_y, e_phi, e_v,
            (c_front, c_space_front, c_space_side, c_space, c_rear, c_approach, c_safe_gap, c_b, collision, out_pen), cost,
            (r_trac, r_act, r_comf, np.full(n, r_live), reward),
        )  # fmt: skip

    def _finish(
        self, obs, reward, crashed, out_of_area, arrived, front_gap, ego_lane, e_y, e_phi, e_v, cost_terms, cost,
        reward_terms,
    ) -> tuple[np.ndarray, np.ndarray, list[dict]]:  # fmt: skip
        """The outcome of the step and the infos (the single env's keys and types) of all scenes."""
        x, y, phi, u, v, w = self.state
        self._outcome = (crashed, out_of_area, arrived)
        braking = (self.a_x < self._braking_threshold) | (front_gap < self._braking_gap)
        event = np.where(crashed, 0, np.where(out_of_area, 1, np.where(braking, 2, 3))).tolist()
        diff = (self.ref_lane - ego_lane).tolist()
        cost_rows = zip(*(a.tolist() for a in cost_terms))
        reward_rows = zip(*(a.tolist() for a in reward_terms))
        rows = zip(
            *(
                a.tolist()
                for a in (cost, crashed, out_of_area, arrived, np.hypot(u, v), self.v_ref, e_y, e_phi, e_v)
            ),
            *(a.tolist() for a in (self.a_x, self.delta, x, self._route_length, ego_lane, self.ref_lane)),
            self.traffic.n_vehicles().tolist(),
        )
        infos = []
        for row, c_row, r_row, ev, d in zip(rows, cost_rows, reward_rows, event, diff):
            info = dict(zip(_INFO_KEYS, row))
            info["cost_terms"] = dict(zip(_COST_KEYS, c_row))
            info["cost_terms"]["c_yield"] = 0.0  # refused above when on
            info["reward_terms"] = dict(zip(_REWARD_KEYS, r_row))
            info["event"] = _EVENTS[ev]
            info["reference"] = "keep" if d == 0 else ("left" if d < 0 else "right")
            infos.append(info)
        return obs, reward.astype(np.float32), infos

    # ------------------------------------------------------------------ VecEnv API
    def close(self) -> None:
        for shell in self.shells:
            shell.close()

    def _indices(self, indices: VecEnvIndices) -> Sequence[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":  # the vec env's mode (scene 0 renders), as SB3 asks at construction
            return [self.render_mode for _ in self._indices(indices)]
        return [getattr(self._sync_shell(i), attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for i in self._indices(indices):
            setattr(self._sync_shell(i), attr_name, value)
            self._write_back(i)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        out = []
        for i in self._indices(indices):
            shell = self._sync_shell(i)
            out.append(getattr(shell, method_name)(*method_args, **method_kwargs))
            self._write_back(i)
        return out

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Frames of the scenes that render (scene 0 when ``render_mode`` is set; the others None)."""
        if self.render_mode is None:
            return [None] * self.num_envs
        return [self._sync_shell(0).render()] + [None] * (self.num_envs - 1)

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """Scene 0's frame (``render_mode="rgb_array"``) or window (``"human"``)."""
        if mode is not None and mode != self.render_mode:
            raise ValueError(
                f"MultiLaneVecEnv renders in its render_mode {self.render_mode!r}, got mode={mode!r}"
            )
        if self.render_mode is None:
            return None
        return self._sync_shell(0).render()


#: env ids that ``MultiLaneVecEnv`` batches (the trainer and the rl-zoo3 bridge ask)
MULTILANE_IDS = ("multilane-v0", "sb3_dsach:multilane-v0")


def config_from_env_kwargs(env_kwargs: dict | None) -> dict | None:
    """The ``config`` of gym.make-style ``env_kwargs``: the only key ``MultiLaneVecEnv`` takes."""
    kwargs = dict(env_kwargs or {})
    config = kwargs.pop("config", None)
    if kwargs:
        raise ValueError(f"env_kwargs {sorted(kwargs)} are not options of MultiLaneVecEnv (only 'config')")
    return config


def make_multilane_vec_env(
    n_envs: int = 20,
    seed: int | None = None,
    config: dict | None = None,
    render_mode: str | None = None,
    monitor_dir: str | None = None,
    monitor_override_existing: bool = True,
    backend: str = "numba",
):
    """``MultiLaneVecEnv`` wrapped in SB3's ``VecMonitor`` (episode returns in ``info["episode"]``).

    :param n_envs: number of scenes (the paper's sample batch size is 20)
    :param seed: scene ``i`` is seeded with ``seed + i`` at the first reset (None: random)
    :param config: multilane-v0 config overrides for every scene
    :param render_mode: render scene 0 (``"rgb_array"`` / ``"human"``)
    :param monitor_dir: folder of the episode log ``0.monitor.csv`` (None: no file)
    :param monitor_override_existing: False appends to an existing log (a resumed run)
    :param backend: ``"numba"`` or ``"numpy"`` (see :class:`MultiLaneVecEnv`)
    """
    import os

    from stable_baselines3.common.monitor import ResultsWriter
    from stable_baselines3.common.vec_env import VecMonitor

    env = MultiLaneVecEnv(n_envs, config=config, render_mode=render_mode, backend=backend)
    if seed is not None:
        env.seed(int(seed))
    monitor = VecMonitor(env)
    if monitor_dir is not None:
        os.makedirs(monitor_dir, exist_ok=True)
        monitor.results_writer = ResultsWriter(
            os.path.join(monitor_dir, "0"),
            header={"t_start": monitor.t_start, "env_id": "multilane-v0"},
            override_existing=monitor_override_existing,
        )
    return monitor
