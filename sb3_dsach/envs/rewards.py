"""Reward and safety-cost terms, and the collision test (pure functions).

Reward (per step, ``h`` = Huber loss with delta 1, errors at preview 0)::

    r_trac = -rho_y h(e_y) - rho_v h(e_v) - rho_phi h(e_phi)
    r_act  = -rho_acc a_x^2 - rho_delta delta^2
    r_comf = -rho_r h(r) - rho_acc (Delta a_x)^2 - rho_delta (Delta delta)^2
    r_live = 12

Cost (per step, >= 0): positions of the other vehicles in the ego frame, bumper gap
``gap_x = max(|x| - (L_ego + L) / 2, 0)``; the worst vehicle of each term::

    c_front = rho_ft (1 - tanh(gap_x / (max(v_x, v_eps) dt_ft)))   0 <= x <= d_front, |y| <= d_side
    c_space = rho_fs (1 - tanh(x / d_st))                           same front area
            + rho_ss (1 - tanh(|y| / d_ss))                         A_side (below)
    c_rear  = rho_rt (1 - tanh(TTC / t_rt))                         nearest closing follower in the lane, within d_rear
    c_approach = rho_at (1 - tanh(TTC_f / t_at))                    the front area's vehicle the ego closes on fastest
    c_safe_gap = rho_sg tanh(max(D_sg, 0) / d_sg)                   the worst safe-gap deficit in the lane ahead
    c_b     = rho_b  (1 - tanh(g_b / d_b))

- ``c_front`` measures the bumper gap (a time headway that still bites at low speed), the
  ``c_space`` terms the paper's centre coordinates ``x_sur``, ``y_sur``.
- ``A_side``: same-direction vehicles in the lanes next to the ego's whose longitudinal
  gap is below ``d_side_window`` (|x| < (L_ego + L) / 2 + d_side_window).
- ``TTC`` = bumper gap / closing speed of a same-direction follower in the ego's lane.
  ``c_rear`` is not in the paper: it makes a standstill or a needless hard stop on a busy
  road cost what it risks.
- ``TTC_f`` = bumper gap / closing speed (the ego's ``v_x`` minus the vehicle's speed along the
  ego's heading) of the vehicles in the front area that the ego closes on; the smallest.
  ``c_approach`` is not in the paper and is off by default (``rho_at`` = 0): ``c_front`` scores
  the time headway only, so closing fast on a slower leader costs nothing until the gap is
  under about one headway, later than a -1.5 m/s^2 brake can still stop the closing.
- ``D_sg`` = max over the vehicles ahead in the ego's lane band (``0 <= x <= perception``,
  ``|y| <= d_side``) of ``d_safe - gap_x``, with the safe gap of a braking leader
  (the longitudinal safe distance of Responsibility-Sensitive Safety, Shalev-Shwartz et al. 2017)
  ``d_safe = v t_sg + v^2 / (2 b_ego) - v_l^2 / (2 b_lead) + s_sg`` (``v = max(v_x, 0)``, ``v_l``
  the vehicle's speed along the ego's heading, >= 0): the gap the ego needs to stop behind a
  leader that brakes at ``b_lead`` when the ego brakes at ``b_ego`` after ``t_sg``. The ego brakes
  at most 1.5 m/s^2 and traffic at up to 4-6 m/s^2, so a time headway that ``c_front`` finds
  free (2 s) is not safe behind a leader that stops. A driver that keeps the gap pays 0.
- The front area and the lane band test a vehicle's centre, ``|y| <= d_side``, as the paper
  does; a crossing vehicle (heading across the road) whose nose stands in the ego's path with
  its centre beyond ``d_side`` then costs nothing until the collision. ``path_footprint`` = 1
  (not in the paper; 0: off) tests its footprint instead: ``|y| - e_y + W_ego / 2 <= d_side``
  and ``gap_x = max(|x| - L_ego / 2 - e_x, 0)``, with ``e_x``, ``e_y`` the rectangle's half
  extents along the ego's axes (:func:`footprint_extents`); for a vehicle aligned with the ego
  and as wide as it, the same test as the paper's.
  ``c_safe_gap`` is not in the paper and is off by default (``rho_sg`` = 0).
- ``g_b = max(min(d_left, d_right) - W_ego / 2, 0)`` is the clearance between the ego's
  body and the nearer road edge (the centre line or the right edge): a centred ego in any
  lane pays ``c_b`` < 0.01 with ``d_b`` = 0.3 m (docs/environment.md, "Cost").

plus ``collision`` (100) and ``out_of_area`` (400) penalties.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

_any = np.logical_or.reduce  # faster than ndarray.any() on small arrays


def huber(x: float, delta: float = 1.0) -> float:
    """Huber loss: x^2 / 2 for |x| <= delta, delta (|x| - delta / 2) beyond."""
    a = abs(x)
    return 0.5 * a * a if a <= delta else delta * (a - 0.5 * delta)


def reward_terms(
    e_y: float,
    e_v: float,
    e_phi: float,
    r: float,
    a_x: float,
    delta: float,
    d_a_x: float,
    d_delta: float,
    weights: Mapping[str, float],
) -> dict[str, float]:
    """The paper's reward terms; ``reward`` is their sum."""
    r_trac = (
        -weights["rho_y"] * huber(e_y) - weights["rho_v"] * huber(e_v) - weights["rho_phi"] * huber(e_phi)
    )
    r_act = -weights["rho_acc"] * a_x * a_x - weights["rho_delta"] * delta * delta
    r_comf = (
        -weights["rho_r"] * huber(r)
        - weights["rho_acc"] * d_a_x * d_a_x
        - weights["rho_delta"] * d_delta * d_delta
    )
    r_live = weights["r_live"]
    return {
        "r_trac": r_trac,
        "r_act": r_act,
        "r_comf": r_comf,
        "r_live": r_live,
        "reward": r_trac + r_act + r_comf + r_live,
    }


def footprint_extents(length: np.ndarray, width: np.ndarray, h_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half extents along the ego's x and y of rectangles ``length`` x ``width`` at headings ``h_rel``
    (ego frame): ``e_x = (L |cos h| + W |sin h|) / 2``, ``e_y = (L |sin h| + W |cos h|) / 2``."""
    c, s = np.abs(np.cos(h_rel)), np.abs(np.sin(h_rel))
    return 0.5 * (length * c + width * s), 0.5 * (length * s + width * c)


def safe_gap(v_x: float | np.ndarray, v_lead: np.ndarray, weights: Mapping[str, float]) -> np.ndarray:
    """``d_safe = v t_sg + v^2 / (2 b_ego) - v_l^2 / (2 b_lead) + s_sg`` (``v``, ``v_l`` clipped at 0):
    the bumper gap in which the ego, braking at ``b_ego`` after ``t_sg``, stops behind a leader
    braking at ``b_lead`` (RSS's longitudinal safe distance without the response-time acceleration).
    ``v_x`` and ``v_lead`` broadcast (the batched env and the replay relabelling pass arrays)."""
    v = np.maximum(v_x, 0.0)
    v_l = np.maximum(v_lead, 0.0)
    return (
        v * weights["t_sg"]
        + v * v / (2.0 * weights["b_ego"])
        - v_l * v_l / (2.0 * weights["b_lead"])
        + weights["s_sg"]
    )


def cost_terms(
    x_e: np.ndarray,
    y_e: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    ego_length: float,
    ego_width: float,
    v_x: float,
    d_left: float,
    d_right: float,
    weights: Mapping[str, float],
    side: np.ndarray | None = None,
    rear: np.ndarray | None = None,
    v_along: np.ndarray | None = None,
    look_ahead: float = 0.0,
    h_rel: np.ndarray | None = None,
) -> dict[str, float]:
    """Safety cost terms (without the collision / out-of-area penalties).

    ``side`` marks the vehicles that may belong to ``A_side`` (same direction, adjacent
    lane); None: every vehicle may. ``rear`` marks the same-direction vehicles in the
    ego's lane behind it; ``v_along`` are the speeds of all vehicles along the ego's heading;
    None: no ``c_rear``, ``c_approach`` and ``c_safe_gap``. ``look_ahead`` is how far ahead
    ``c_safe_gap`` looks (the env passes its ``perception_distance``). ``h_rel``, the vehicles'
    headings in the ego frame, switches on the footprint test of the front area and the lane
    band (:func:`footprint_extents`; the env passes them when ``path_footprint`` is 1); None: the
    paper's test on the vehicles' centres.

    Returns ``c_front``, ``c_space_front``, ``c_space_side``, ``c_space`` (their sum),
    ``c_rear``, ``c_approach``, ``c_safe_gap``, ``c_b`` and ``front_gap`` (smallest front bumper gap in the front
    area, inf if none).
    """
    c_front = c_space_front = c_space_side = c_rear = c_approach = c_safe_gap = 0.0
    front_gap = math.inf
    if x_e.size:
        half_l = 0.5 * (ego_length + length)
        if h_rel is None:
            gap_x = np.maximum(np.abs(x_e) - half_l, 0.0)
            y_band = np.abs(y_e)
        else:
            e_x, e_y = footprint_extents(length, width, h_rel)
            gap_x = np.maximum(np.abs(x_e) - (0.5 * ego_length + e_x), 0.0)
            y_band = np.abs(y_e) - e_y + 0.5 * ego_width  # = |y_e| for an aligned vehicle of the ego's width
        front = (x_e >= 0.0) & (x_e <= weights["d_front"]) & (y_band <= weights["d_side"])
        if _any(front):
            front_gap = float(gap_x[front].min())
            v = max(v_x, weights["v_eps"])
            c_front = weights["rho_ft"] * (1.0 - math.tanh(front_gap / (v * weights["dt_ft"])))
            x_front = float(x_e[front].min())  # the paper's x_sur: centre distance
            c_space_front = weights["rho_fs"] * (1.0 - math.tanh(x_front / weights["d_st"]))
            if v_along is not None and weights["rho_at"] > 0.0:
                closing = v_x - v_along[front]
                approaching = closing > 0.0
                if _any(approaching):
                    ttc_f = float((gap_x[front][approaching] / closing[approaching]).min())
                    c_approach = weights["rho_at"] * (1.0 - math.tanh(ttc_f / weights["t_at"]))
        if v_along is not None and weights["rho_sg"] > 0.0:
            lane_ahead = (x_e >= 0.0) & (x_e <= look_ahead) & (y_band <= weights["d_side"])
            if _any(lane_ahead):
                deficit = float((safe_gap(v_x, v_along[lane_ahead], weights) - gap_x[lane_ahead]).max())
                c_safe_gap = weights["rho_sg"] * math.tanh(max(deficit, 0.0) / weights["d_sg"])
        alongside = np.abs(x_e) < half_l + weights["d_side_window"]
        if side is not None:
            alongside &= side
        if _any(alongside):
            y_min = float(np.abs(y_e[alongside]).min())
            c_space_side = weights["rho_ss"] * (1.0 - math.tanh(y_min / weights["d_ss"]))
        if rear is not None and v_along is not None:
            behind = rear & (x_e < 0.0) & (x_e >= -weights["d_rear"])
            if _any(behind):
                closing = v_along[behind] - v_x
                approaching = closing > 0.0
                if _any(approaching):
                    ttc = gap_x[behind][approaching] / closing[approaching]
                    c_rear = weights["rho_rt"] * (1.0 - math.tanh(float(ttc.min()) / weights["t_rt"]))
    g_b = max(min(d_left, d_right) - 0.5 * ego_width, 0.0)
    c_b = weights["rho_b"] * (1.0 - math.tanh(g_b / weights["d_b"]))
    return {
        "c_front": c_front,
        "c_space_front": c_space_front,
        "c_space_side": c_space_side,
        "c_space": c_space_front + c_space_side,
        "c_rear": c_rear,
        "c_approach": c_approach,
        "c_safe_gap": c_safe_gap,
        "c_b": c_b,
        "front_gap": front_gap,
    }


def rectangles_overlap(
    x_e: np.ndarray,
    y_e: np.ndarray,
    h_rel: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    ego_length: float,
    ego_width: float,
) -> np.ndarray:
    """Separating-axis test of the ego rectangle (centred at 0, axis-aligned in its frame)
    against oriented rectangles at (x_e, y_e) with relative headings ``h_rel``.

    Returns a bool array: True where the interiors overlap (touching is not a collision).
    """
    c, s = np.abs(np.cos(h_rel)), np.abs(np.sin(h_rel))
    cr, sr = np.cos(h_rel), np.sin(h_rel)
    hl, hw, el, ew = 0.5 * length, 0.5 * width, 0.5 * ego_length, 0.5 * ego_width
    ax_ego_x = np.abs(x_e) < el + hl * c + hw * s
    ax_ego_y = np.abs(y_e) < ew + hl * s + hw * c
    ax_o_1 = np.abs(x_e * cr + y_e * sr) < el * c + ew * s + hl
    ax_o_2 = np.abs(-x_e * sr + y_e * cr) < el * s + ew * c + hw
    return ax_ego_x & ax_ego_y & ax_o_1 & ax_o_2
