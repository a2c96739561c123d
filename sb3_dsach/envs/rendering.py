"""Rendering of ``multilane-v0`` with highway-env's viewer.

Only here do highway-env objects exist: :func:`sync_road` builds the road network (once
per episode) and a pool of ``Vehicle`` objects whose pose is copied from the arrays
before each frame. :class:`MultiLaneViewer` is highway-env's ``EnvViewer`` plus three
overlays: stop lines and the arrival line, the ego's reference path, and the
action-preference bars (bottom-right corner).

The simulation frame has y to the left; highway-env draws with y down the screen, so
objects are drawn at (x, -y) with heading -phi.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pygame
from highway_env.envs.common.graphics import EnvViewer
from highway_env.road.graphics import RoadGraphics
from highway_env.road.road import Road
from highway_env.vehicle.kinematics import Vehicle

from sb3_dsach.envs.road import build_road_network

if TYPE_CHECKING:
    from sb3_dsach.envs.multilane import MultiLaneEnv

EGO_COLOR = (50, 200, 0)
TRAFFIC_COLOR = (100, 200, 255)
CROSSING_COLOR = (200, 200, 0)
CRASH_COLOR = (255, 100, 100)
REFERENCE_COLOR = (0, 90, 200)
STOP_COLOR = (230, 230, 230)
ARRIVAL_COLOR = (200, 0, 150)
BAR_COLORS = {"left": (90, 160, 255), "keep": (80, 200, 120), "right": (255, 170, 60)}


def _make_vehicle() -> Vehicle:
    v = Vehicle(None, np.zeros(2), 0.0, 0.0)
    return v


def sync_road(env: MultiLaneEnv) -> None:
    """Build (once per episode) the highway-env road and copy the vehicle arrays into objects."""
    cache = env._render_cache
    cfg = env.config
    if env.road is None or cache.get("geometry") is not env.geometry:
        network = build_road_network(
            env.geometry,
            float(cfg["window_behind"]) + 100.0,
            float(cfg["window_ahead"]) + 100.0,
            float(cfg["crossing_road_length"]),
        )
        env.road = Road(network=network, vehicles=[], np_random=env.np_random, record_history=False)
        cache["geometry"] = env.geometry
        cache["pool"] = []
        cache["ego"] = _make_vehicle()
    xs, ys, hs, vs, ls, ws = env.traffic.vehicles()
    n_main = env.traffic.n_main
    pool: list[Vehicle] = cache["pool"]
    while len(pool) < xs.size:
        pool.append(_make_vehicle())
    x, y, phi, u, v, _ = env.state
    ego = cache["ego"]
    ego.position = np.array([x, -y])
    ego.heading = -phi
    ego.speed = math.hypot(u, v)
    ego.LENGTH, ego.WIDTH = env._ego_length, env._ego_width
    crashed = bool(getattr(env, "_last_crashed", False))
    ego.color = CRASH_COLOR if crashed else EGO_COLOR
    vehicles = [ego]
    for k in range(xs.size):
        obj = pool[k]
        obj.position = np.array([xs[k], -ys[k]])
        obj.heading = -float(hs[k])
        obj.speed = float(vs[k])
        obj.LENGTH, obj.WIDTH = float(ls[k]), float(ws[k])
        obj.color = TRAFFIC_COLOR if k < n_main else CROSSING_COLOR
        vehicles.append(obj)
    env.road.vehicles = vehicles
    env.controlled_vehicles = [ego]


class MultiLaneViewer(EnvViewer):
    """highway-env's EnvViewer with the reference path, stop lines and preference bars drawn on top."""

    def display(self) -> None:
        if not self.enabled:
            return
        env: MultiLaneEnv = self.env
        surface = self.sim_surface
        surface.move_display_window_to(self.window_position())
        RoadGraphics.display(env.road, surface)
        self._draw_markings(surface)
        if env.config.get("show_reference", True):
            self._draw_reference(surface)
        RoadGraphics.display_traffic(
            env.road,
            surface,
            simulation_frequency=env.config["simulation_frequency"],
            offscreen=self.offscreen,
        )
        if env._preferences:
            self._draw_preferences(surface, env._preferences)
        if not self.offscreen:
            self.screen.blit(surface, (0, 0))
            if env.config["real_time_rendering"]:
                self.clock.tick(env.config["simulation_frequency"])
            pygame.display.flip()

    def _draw_markings(self, surface) -> None:
        env: MultiLaneEnv = self.env
        g = env.geometry
        width = max(surface.pix(0.5), 1)
        for jn in g.junctions:
            for c in range(2 * g.lanes):
                half = 0.5 * g.lane_width
                for lat in (-half, half):
                    pts = []
                    for s in (float(jn.s_stop[c]),):
                        sign = jn.cross_sign[c]
                        off = jn.cross_offset[c] + lat
                        px = jn.x + sign * s * jn.ux + off * jn.nx
                        py = sign * s * jn.uy + off * jn.ny
                        pts.append(surface.pos2pix(px, -py))
                    if lat < 0:
                        start = pts[0]
                    else:
                        pygame.draw.line(surface, STOP_COLOR, start, pts[0], width)
        x_end = g.x_end
        pygame.draw.line(
            surface, ARRIVAL_COLOR, surface.pos2pix(x_end, 0.0), surface.pos2pix(x_end, g.half_width), width
        )

    def _draw_reference(self, surface) -> None:
        env: MultiLaneEnv = self.env
        x = env.state[0]
        y_ref = env.geometry.lane_centre(env.ref_lane)
        horizon = max(2.0 * env.v_ref, 15.0)
        pygame.draw.line(
            surface,
            REFERENCE_COLOR,
            surface.pos2pix(x, -y_ref),
            surface.pos2pix(x + horizon, -y_ref),
            max(surface.pix(0.4), 2),
        )
        for t in env._previews:
            px, py = surface.pos2pix(x + env.v_ref * t, -y_ref)
            pygame.draw.circle(surface, REFERENCE_COLOR, (px, py), max(surface.pix(0.5), 3))

    def _draw_preferences(self, surface, prefs: dict) -> None:
        names = ("left", "keep", "right")
        values = [prefs.get(k) for k in names]
        finite = [v for v in values if v is not None]
        if not finite:
            return
        lo, hi = min(finite), max(finite)
        span = hi - lo
        w_px, h_px = surface.get_width(), surface.get_height()
        bar_w, gap, max_h = 26, 10, 70
        panel_w = 3 * bar_w + 4 * gap
        panel_h = max_h + 40
        x0, y0 = w_px - panel_w - 8, h_px - panel_h - 8
        panel = pygame.Surface((panel_w, panel_h), pygame.SRCALPHA)
        panel.fill((255, 255, 255, 200))
        surface.blit(panel, (x0, y0))
        font = pygame.font.Font(None, 16)
        for i, (name, value) in enumerate(zip(names, values)):
            bx = x0 + gap + i * (bar_w + gap)
            if value is not None:
                frac = 1.0 if span <= 0 else 0.15 + 0.85 * (value - lo) / span
                bh = int(max_h * frac)
                color = BAR_COLORS[name]
                pygame.draw.rect(surface, color, (bx, y0 + 8 + max_h - bh, bar_w, bh))
                if value == hi:
                    pygame.draw.rect(surface, (0, 0, 0), (bx, y0 + 8 + max_h - bh, bar_w, bh), 2)
                text = font.render(f"{value:.3g}", True, (0, 0, 0))
                surface.blit(text, (bx, y0 + 10 + max_h))
            label = font.render(name, True, (0, 0, 0))
            surface.blit(label, (bx, y0 + 24 + max_h))
