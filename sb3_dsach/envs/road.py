"""Geometry of the scene: the 6-lane main road, its junctions, and the highway-env network.

World frame (used by the simulation): x along the main road in the ego's direction of
travel, y to the ego's left, headings counter-clockwise. The centre line is y = 0; the
ego's direction occupies y in [-n w, 0] (lane 0 next to the centre line, lane n-1 at the
right edge), oncoming traffic y in [0, n w] (lane ids n .. 2n-1, lane n next to the
centre line). highway-env draws with y pointing down the screen, so the render frame is
(x, -y) with headings negated; :func:`build_road_network` builds the lanes in that frame.

A junction ``j`` is a crossing 6-lane road through (x_j, 0) at angle theta_j to the main
road. Crossing lane ``c`` (0 .. 2n-1) runs along ``d = +u`` (c < n) or ``-u`` (c >= n),
``u = (cos theta, sin theta)``, offset ``l`` along ``n = (-sin theta, cos theta)`` so that
traffic keeps right; a crossing vehicle at arc length ``s`` sits at ``C + s d + l n``
(s < 0 before the main road).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Margin [m] between a stop line and the main road, and around conflict areas.
CONFLICT_MARGIN = 1.0


@dataclass
class Junction:
    """One junction: position on the main road, crossing angle and derived geometry."""

    x: float
    theta: float  # [rad] in (0, pi)
    lane_width: float
    lanes: int
    max_width: float = 2.1  # widest crossing vehicle, for the stop-line margin
    max_offset: float = 0.3  # largest lateral offset of a crossing vehicle from its lane centre

    def __post_init__(self) -> None:
        w, n = self.lane_width, self.lanes
        half = n * w
        s_th, c_th = math.sin(self.theta), math.cos(self.theta)
        self.sin, self.cos = s_th, c_th
        self.ux, self.uy = c_th, s_th
        self.nx, self.ny = -s_th, c_th
        cot = abs(c_th) / s_th
        # main-road x extent of the conflict area (intersection of the two strips)
        reach = (half * abs(c_th) + half) / s_th + self.max_width / 2 * cot + CONFLICT_MARGIN
        self.box_lo, self.box_hi = self.x - reach, self.x + reach
        # crossing lanes: direction sign, lateral offset, stop line (front) and exit (rear)
        sign = np.array([1.0] * n + [-1.0] * n)
        offset = np.array([-(k + 0.5) * w for k in range(n)] + [(k + 0.5) * w for k in range(n)])
        sigma = sign * s_th  # dy/ds
        y0 = offset * c_th
        s_in = (-half * np.sign(sigma) - y0) / sigma
        s_out = (half * np.sign(sigma) - y0) / sigma
        margin = self.max_width / 2 * cot + CONFLICT_MARGIN
        self.cross_sign = sign
        self.cross_offset = offset
        self.cross_sigma = sigma
        self.cross_y0 = y0
        self.s_in, self.s_out = s_in, s_out
        self.s_stop = s_in - margin  # front bumper of a waiting vehicle
        self.s_exit = s_out + margin  # rear bumper of a vehicle that has cleared the main road
        # per main lane: x interval of the lane band inside the crossing strip
        lane_y = np.array([-(k + 0.5) * w for k in range(n)] + [(k + 0.5) * w for k in range(n)])
        self.lane_conflict_lo = self.x + (lane_y * c_th - w / 2 * abs(c_th) - half) / s_th - margin
        self.lane_conflict_hi = self.x + (lane_y * c_th + w / 2 * abs(c_th) + half) / s_th + margin
        # per (crossing lane c, main lane k): main-road x interval where crossing lane c's
        # strip (widest vehicle) meets main lane k's band, with CONFLICT_MARGIN on each side
        x0 = self.x + offset * self.nx  # a point of each crossing lane's centre line (y = offset * ny)
        y_lo = lane_y[None, :] - w / 2 - offset[:, None] * self.ny
        y_hi = lane_y[None, :] + w / 2 - offset[:, None] * self.ny
        cot_s = c_th / s_th
        xa, xb = x0[:, None] + y_lo * cot_s, x0[:, None] + y_hi * cot_s
        widen = (self.max_width / 2 + self.max_offset) / s_th + CONFLICT_MARGIN
        self.pair_conflict_lo = np.minimum(xa, xb) - widen
        self.pair_conflict_hi = np.maximum(xa, xb) + widen

    def crossing_position(self, lane: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) of crossing vehicles on ``lane`` at arc length ``s``."""
        sign = self.cross_sign[lane]
        off = self.cross_offset[lane]
        return self.x + sign * s * self.ux + off * self.nx, sign * s * self.uy + off * self.ny

    def crossing_heading(self, lane: np.ndarray) -> np.ndarray:
        """World heading of crossing lanes."""
        return np.where(self.cross_sign[lane] > 0, self.theta, self.theta - math.pi)


@dataclass
class RoadGeometry:
    """Main road lanes, the route and the junctions of one episode."""

    lane_width: float
    lanes: int
    x_start: float
    route_length: float
    junctions: list[Junction]

    @property
    def x_end(self) -> float:
        return self.x_start + self.route_length

    @property
    def half_width(self) -> float:
        """Width of one direction's lanes [m]."""
        return self.lanes * self.lane_width

    def lane_centre(self, lane: int) -> float:
        """World y of a lane centre (0 .. n-1: ego direction, n .. 2n-1: oncoming)."""
        n, w = self.lanes, self.lane_width
        return -(lane + 0.5) * w if lane < n else (lane - n + 0.5) * w

    def lane_centres(self) -> np.ndarray:
        return np.array([self.lane_centre(k) for k in range(2 * self.lanes)])

    def ego_lane_of(self, y: float) -> int:
        """Lane of the ego's direction nearest to world y (clamped to 0 .. n-1)."""
        k = int(math.floor(-y / self.lane_width))
        return 0 if k < 0 else (self.lanes - 1 if k >= self.lanes else k)

    def boundary_distances(self, y: float) -> tuple[float, float]:
        """(d_left, d_right): signed lateral distance of y to the centre line and to the right edge."""
        return -y, y + self.half_width


def draw_junctions(
    rng: np.random.Generator,
    count: int,
    x_start: float,
    first_range: tuple[float, float],
    spacing_range: tuple[float, float],
    angle_range_deg: tuple[float, float],
    lane_width: float,
    lanes: int,
    max_width: float = 2.1,
    max_offset: float = 0.3,
) -> list[Junction]:
    """Junction positions (first one, then spacings) and U[angle range] crossing angles.

    ``max_width`` / ``max_offset``: the widest crossing vehicle and its largest lateral offset
    from the lane centre (the env passes its ``vehicle_width_range`` and ``lateral_offset_range``).
    """
    junctions = []
    x = x_start + rng.uniform(*first_range)
    for k in range(count):
        if k > 0:
            x += rng.uniform(*spacing_range)
        theta = math.radians(rng.uniform(*angle_range_deg))
        junctions.append(
            Junction(x=x, theta=theta, lane_width=lane_width, lanes=lanes, max_width=max_width, max_offset=max_offset)
        )
    return junctions


def build_road_network(
    geometry: RoadGeometry, margin_behind: float, margin_ahead: float, crossing_length: float
):
    """highway-env ``RoadNetwork`` of StraightLanes in the render frame (x, -y).

    Main-road lanes are split at each junction's conflict area, crossing roads are drawn
    up to the main road's edges; only used for rendering (the simulation uses the
    analytic geometry above).
    """
    from highway_env.road.lane import LineType, StraightLane
    from highway_env.road.road import RoadNetwork

    net = RoadNetwork()
    n, w = geometry.lanes, geometry.lane_width
    c_line, s_line, none = LineType.CONTINUOUS_LINE, LineType.STRIPED, LineType.NONE

    def line_types(k: int, first_left: str) -> list:
        left = first_left if k == 0 else none
        right = c_line if k == n - 1 else s_line
        return [left, right]

    x0 = geometry.x_start - margin_behind
    x1 = geometry.x_end + margin_ahead
    for lane in range(2 * n):
        forward = lane < n
        k = lane if forward else lane - n
        y = geometry.lane_centre(lane)
        cuts = [x0]
        for j in geometry.junctions:
            cuts += [float(j.lane_conflict_lo[lane]), float(j.lane_conflict_hi[lane])]
        cuts.append(x1)
        types = line_types(k, c_line if forward else none)
        for seg in range(0, len(cuts), 2):
            a, b = cuts[seg], cuts[seg + 1]
            if b - a < 1.0:
                continue
            start, end = ((a, -y), (b, -y)) if forward else ((b, -y), (a, -y))
            tag = "f" if forward else "o"
            net.add_lane(
                f"{tag}{seg}", f"{tag}{seg + 1}", StraightLane(start, end, width=w, line_types=types)
            )
    for ji, j in enumerate(geometry.junctions):
        for c in range(2 * n):
            k = c if c < n else c - n
            types = line_types(k, c_line if c < n else none)
            for part, (a, b) in enumerate(
                ((-crossing_length, float(j.s_in[c])), (float(j.s_out[c]), crossing_length))
            ):
                if b - a < 1.0:
                    continue
                xa, ya = j.crossing_position(np.array([c]), np.array([a]))
                xb, yb = j.crossing_position(np.array([c]), np.array([b]))
                lane_obj = StraightLane(
                    (float(xa[0]), -float(ya[0])), (float(xb[0]), -float(yb[0])), width=w, line_types=types
                )
                net.add_lane(f"j{ji}c{c}p{part}a", f"j{ji}c{c}p{part}b", lane_obj)
    return net
