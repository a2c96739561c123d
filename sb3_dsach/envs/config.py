"""Default configuration of ``multilane-v0`` and its validation.

Every tunable of the scene is a key here (highway-env style): a user changes it with
``gym.make("multilane-v0", config={...})`` or ``env.unwrapped.configure({...})``.
Values are SI units. :func:`validate_config` raises a ``ValueError`` naming the key
and the bad value; the env calls it at construction and at every ``reset``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

#: Per-feature multiplicative scales of the observation (see docs/environment.md).
OBSERVATION_SCALES: dict[str, float] = {
    "d": 0.2,  # d_left, d_right [m]
    "v_x": 0.1,  # ego longitudinal speed [m/s]
    "v_y": 1.0,  # ego lateral speed [m/s]
    "r": 1.0,  # yaw rate [rad/s]
    "delta": 10.0,  # front wheel angle [rad]
    "a_x": 1.0,  # longitudinal acceleration [m/s^2]
    "ref_x": 0.1,  # longitudinal error to a reference point [m]
    "ref_y": 0.5,  # lateral error [m]
    "ref_trig": 1.0,  # cos / sin of the heading error
    "ref_v": 0.2,  # speed error [m/s]
    "sur_x": 0.02,  # surrounding vehicle x in the ego frame [m]
    "sur_y": 0.1,  # surrounding vehicle y in the ego frame [m]
    "sur_trig": 1.0,  # cos / sin of the relative heading
    "sur_v": 0.1,  # surrounding vehicle speed [m/s]
    "sur_size": 0.2,  # surrounding vehicle length / width [m]
    "mask": 1.0,
    "conflict_d": 0.02,  # distances to the next conflict area's entry and exit [m] (conflict_observation)
    "conflict_t": 0.1,  # when a committed crossing vehicle enters / leaves the ego's path [s]
}

#: Reward weights of the paper's table.
REWARD_WEIGHTS: dict[str, float] = {
    "rho_y": 2.5,
    "rho_v": 0.4,
    "rho_phi": 0.3,
    "rho_r": 0.3,
    "rho_acc": 0.2,
    "rho_delta": 0.15,
    "r_live": 12.0,
}

#: Cost weights and ranges of the paper's table (plus v_eps, a floor for v_x).
COST_WEIGHTS: dict[str, float] = {
    "rho_ft": 5.0,
    "dt_ft": 0.5,
    "rho_fs": 5.0,
    "rho_ss": 1.0,
    "rho_b": 1.0,
    "d_front": 50.0,
    "d_side": 1.8,
    "d_st": 12.0,
    "d_ss": 2.0,
    "d_b": 0.3,  # the paper's 1.8 m, read on the body's clearance to the edge (docs/environment.md)
    "d_side_window": 2.0,  # [m] longitudinal gap within which an adjacent-lane vehicle is alongside
    "rho_rt": 5.0,  # c_rear weight, as rho_ft (not in the paper, docs/environment.md)
    "t_rt": 2.0,  # [s] c_rear time-to-collision scale
    "d_rear": 50.0,  # [m] c_rear looks this far behind
    "rho_at": 0.0,  # c_approach weight: closing on a vehicle ahead (not in the paper; 0: off, docs/environment.md)
    "t_at": 2.0,  # [s] c_approach time-to-collision scale
    "rho_sg": 0.0,  # c_safe_gap weight: a gap too short to stop behind a braking leader (not in the paper; 0: off)
    "d_sg": 10.0,  # [m] c_safe_gap deficit scale
    "t_sg": 0.5,  # [s] c_safe_gap response time (the actuator needs 0.6 s to reach full braking)
    "b_ego": 1.5,  # [m/s^2] c_safe_gap: the ego's braking (the actuator limit)
    "b_lead": 4.0,  # [m/s^2] c_safe_gap: the leader's braking (traffic yields at up to 4 m/s^2)
    "s_sg": 2.0,  # [m] c_safe_gap: the gap left at standstill
    "rho_yd": 0.0,  # c_yield weight: running a junction a committed crossing vehicle will occupy (not in the paper; 0: off)
    "b_yd": 0.6,  # [m/s^2] c_yield: the deceleration a timely yield needs at most (cost from there to b_ego)
    "s_yd": 0.0,  # [m/s^2] c_yield form: 0 the first (clipped at b_ego); > 0 the second, rho_yd tanh((need - b_yd) / s_yd)
    "path_footprint": 0.0,  # 1: the front area / lane band test the vehicles' footprints, not centres (not in the paper; 0: off)
    "v_eps": 1.0,
    "collision_penalty": 100.0,
    "out_of_area_penalty": 400.0,
}

#: Keys of this env on top of highway-env's AbstractEnv defaults.
MULTILANE_DEFAULTS: dict[str, Any] = {
    # timing: dt = 1 / policy_frequency; the ego model is discretised at dt
    "simulation_frequency": 10,  # [Hz] must equal policy_frequency
    "policy_frequency": 10,  # [Hz]
    "duration": 60.0,  # [s] time limit (truncation)
    # road
    "lanes_per_direction": 3,
    "lane_width": 3.75,  # [m]
    "route_length": 400.0,  # [m] from the ego's start to the arrival line
    # Arrival ends the episode as a *truncation* (the road goes on; bootstrap from the last
    # state), not a termination: with the per-step r_live > 0 and no route end in the
    # observation, a terminal arrival would cost the continuing value r / (1 - gamma) and
    # push the agent towards slowness (docs/environment.md). True restores the spec's terminal arrival.
    "arrival_terminates": False,
    # junctions (crossing 6-lane roads)
    "junctions": 1,  # count on the route; 0 disables junctions
    "first_junction_range": [100.0, 250.0],  # [m] distance of the first junction from the start
    "junction_spacing": [300.0, 600.0],  # [m] distance between consecutive junctions
    "junction_angle_range": [60.0, 120.0],  # [deg] crossing angle, drawn per junction
    "crossing_traffic": True,  # crossing roads carry yielding traffic
    "crossing_flow_range": [600.0, 1200.0],  # [veh/h per lane] of the crossing roads (the paper's flow range)
    "crossing_road_length": 120.0,  # [m] simulated length of each crossing arm
    # gap acceptance (docs/environment.md): in every main-road lane it will cross, each vehicle
    # must reach the conflict area crossing_gap_margin after the crossing vehicle has cleared
    # that lane, or have left it crossing_gap_margin before the crossing vehicle enters it
    "crossing_gap_margin": 0.0,  # [s]
    "crossing_acceleration": 3.0,  # [m/s^2] predicts when a crossing vehicle (from its speed) clears a lane
    "crossing_main_acceleration": 0.5,  # [m/s^2] main-road vehicles are assumed to speed up at most this much
    "crossing_obstacle_lookahead": 1.0,  # [s] main-road traffic brakes for a crossing vehicle this close to its lane
    # traffic (main road)
    "flow_range": [600.0, 1200.0],  # [veh/h per lane] drawn per episode and lane
    "traffic_density_scale": 1.0,  # multiplies the drawn flows
    "traffic_speed_range": [8.0, 16.0],  # [m/s] desired speed of each traffic vehicle
    "min_time_headway": 1.0,  # [s] smallest time headway of the spawn process
    "vehicle_length_range": [4.2, 5.2],  # [m]
    "vehicle_width_range": [1.8, 2.1],  # [m]
    "lateral_offset_range": [-0.3, 0.3],  # [m] per-vehicle offset from the lane centre
    "lane_change_speed": 1.2,  # [m/s] maximum lateral speed of traffic lane changes
    "lane_change_time_constant": 1.0,  # [s] first-order lateral response of traffic
    "window_behind": 150.0,  # [m] traffic is simulated from ego x - window_behind ...
    "window_ahead": 250.0,  # [m] ... to ego x + window_ahead
    "spawn_check_interval": 5,  # [steps] how often the window edges are refilled
    # ego vehicle
    "ego_length": 4.8,  # [m]
    "ego_width": 2.0,  # [m]
    "ego_start_range": 30.0,  # [m] the ego replaces a traffic vehicle within this distance of x = 0
    "initial_lateral_std": 0.2,  # [m] Gaussian bias of the initial state
    "initial_heading_std": 0.02,  # [rad]
    "initial_speed_std": 1.0,  # [m/s]; the initial speed is then clipped to [0, v_ref]
    # reference trajectory
    "desired_speed_range": [8.0, 15.0],  # [m/s] v_ref, drawn per episode
    "reference_redraw_rate": 0.1,  # [1/s] Poisson rate of random reference-lane redraws; 0 disables
    "preview_times": [0.0, 0.1, 0.5, 1.0],  # [s]
    # observation
    "surrounding_vehicles": 8,  # M
    "perception_distance": 80.0,  # [m] vehicles farther than this are not observed
    # o_conf (5 more floats, 98 in all): the next conflict area of the ego's lane within the
    # perception distance, and when committed crossing vehicles enter / leave the ego's path there
    "conflict_observation": False,
    # slots go first to the ego's lane ahead (d_front), then to same-direction neighbours from
    # observation_behind behind to d_front ahead, then to crossing vehicles on the ego's path
    "observation_behind": 30.0,  # [m]
    "observation_scales": dict(OBSERVATION_SCALES),
    # reward and cost
    "reward_weights": dict(REWARD_WEIGHTS),
    "cost_weights": dict(COST_WEIGHTS),
    "braking_threshold": -1.0,  # [m/s^2] a_x below this is a "braking" event
    "braking_gap": 5.0,  # [m] a front gap below this is a "braking" event
    # rendering (highway-env viewer keys)
    "screen_width": 900,  # [px]
    "screen_height": 320,  # [px]
    "scaling": 4.5,  # [px/m]
    "centering_position": [0.35, 0.5],
    "show_reference": True,
}

_NESTED = {
    "observation_scales": OBSERVATION_SCALES,
    "reward_weights": REWARD_WEIGHTS,
    "cost_weights": COST_WEIGHTS,
}


def _number(config: Mapping[str, Any], key: str) -> float:
    value = config[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"config[{key!r}] must be a finite number, got {value!r}")
    return float(value)


def _positive(config: Mapping[str, Any], key: str, strict: bool = True) -> float:
    value = _number(config, key)
    if value < 0 or (strict and value == 0):
        bound = "> 0" if strict else ">= 0"
        raise ValueError(f"config[{key!r}] must be {bound}, got {value!r}")
    return value


def _range(
    config: Mapping[str, Any], key: str, low: float = -math.inf, high: float = math.inf, open_: bool = False
) -> tuple[float, float]:
    value = config[key]
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"config[{key!r}] must be a [low, high] pair, got {value!r}")
    a, b = value
    for v in (a, b):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"config[{key!r}] must hold finite numbers, got {value!r}")
    if a > b:
        raise ValueError(f"config[{key!r}] is reversed (low > high): {value!r}")
    outside = (a <= low or b >= high) if open_ else (a < low or b > high)
    if outside:
        brackets = ("(", ")") if open_ else ("[", "]")
        raise ValueError(f"config[{key!r}] = {value!r} must lie in {brackets[0]}{low}, {high}{brackets[1]}")
    return float(a), float(b)


def _integer(config: Mapping[str, Any], key: str, minimum: int) -> int:
    value = config[key]
    if (
        isinstance(value, bool)
        or not isinstance(value, (int,))
        and not (isinstance(value, float) and value.is_integer())
    ):
        raise ValueError(f"config[{key!r}] must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"config[{key!r}] must be >= {minimum}, got {value!r}")
    return int(value)


def merge_nested(config: dict[str, Any]) -> None:
    """Fill missing entries of the nested weight/scale dicts from the defaults (in place).

    Unknown entries raise a ``ValueError`` (they would otherwise be silently ignored).
    """
    for key, defaults in _NESTED.items():
        given = config.get(key)
        if given is None:
            config[key] = dict(defaults)
            continue
        if not isinstance(given, Mapping):
            raise ValueError(f"config[{key!r}] must be a dict, got {given!r}")
        unknown = sorted(set(given) - set(defaults))
        if unknown:
            raise ValueError(f"config[{key!r}] has unknown entries {unknown}; known: {sorted(defaults)}")
        merged = dict(defaults)
        merged.update(given)
        config[key] = merged


def validate_config(config: dict[str, Any]) -> None:
    """Check every ``multilane-v0`` key; raise ``ValueError`` naming the bad one.

    Also fills missing entries of the nested dicts (``observation_scales``,
    ``reward_weights``, ``cost_weights``) from the defaults.
    """
    missing = sorted(set(MULTILANE_DEFAULTS) - set(config))
    if missing:
        raise ValueError(f"config lacks the keys {missing}")
    merge_nested(config)

    sim_f = _positive(config, "simulation_frequency")
    pol_f = _positive(config, "policy_frequency")
    if sim_f != pol_f:
        raise ValueError(
            "multilane-v0 steps its model once per action: config['simulation_frequency'] "
            f"({sim_f!r}) must equal config['policy_frequency'] ({pol_f!r})"
        )
    _positive(config, "duration")
    lanes = _integer(config, "lanes_per_direction", 1)
    _positive(config, "lane_width")
    route = _positive(config, "route_length")

    n_j = _integer(config, "junctions", 0)
    first = _range(config, "first_junction_range", 0.0)
    spacing = _range(config, "junction_spacing", 0.0)
    _range(config, "junction_angle_range", 0.0, 180.0, open_=True)
    road_half = lanes * float(config["lane_width"])
    if n_j > 0:
        if spacing[0] < 4 * road_half:
            raise ValueError(
                f"config['junction_spacing'] = {config['junction_spacing']!r}: junctions closer than "
                f"{4 * road_half} m (two road widths) would overlap"
            )
        last = first[1] + (n_j - 1) * spacing[1]
        if last + 2 * road_half > route:
            raise ValueError(
                f"{n_j} junctions (first at up to {first[1]} m, spacing up to {spacing[1]} m) do not fit "
                f"on config['route_length'] = {route!r} m; lengthen the route or lower config['junctions']"
            )
    for key in ("crossing_traffic", "arrival_terminates", "conflict_observation"):
        if not isinstance(config[key], bool):
            raise ValueError(f"config[{key!r}] must be a bool, got {config[key]!r}")
    _range(config, "crossing_flow_range", 0.0, 3600.0 / float(config["min_time_headway"]))
    _positive(config, "crossing_road_length")
    if float(config["crossing_road_length"]) < 2 * road_half:
        raise ValueError(
            f"config['crossing_road_length'] = {config['crossing_road_length']!r} must be at least "
            f"{2 * road_half} m (twice the half width of the main road)"
        )
    _positive(config, "crossing_gap_margin", strict=False)
    _positive(config, "crossing_acceleration")
    _positive(config, "crossing_main_acceleration")
    _positive(config, "crossing_obstacle_lookahead", strict=False)

    headway = _positive(config, "min_time_headway")
    flow = _range(config, "flow_range", 0.0)
    scale = _positive(config, "traffic_density_scale", strict=False)
    if flow[1] * scale >= 3600.0 / headway:
        raise ValueError(
            f"config['flow_range'] = {config['flow_range']!r} times traffic_density_scale {scale!r} must stay "
            f"below 3600 / min_time_headway = {3600.0 / headway} veh/h"
        )
    speed = _range(config, "traffic_speed_range", 0.0)
    if speed[0] <= 0:
        raise ValueError(f"config['traffic_speed_range'] must be > 0, got {config['traffic_speed_range']!r}")
    length = _range(config, "vehicle_length_range", 0.0)
    width = _range(config, "vehicle_width_range", 0.0)
    if length[0] <= 0 or width[0] <= 0:
        raise ValueError("config['vehicle_length_range'] and ['vehicle_width_range'] must be > 0")
    lat = _range(config, "lateral_offset_range")
    lane_w = float(config["lane_width"])
    if max(abs(lat[0]), abs(lat[1])) + width[1] / 2 > lane_w / 2:
        raise ValueError(
            f"config['lateral_offset_range'] = {config['lateral_offset_range']!r} with widths up to "
            f"{width[1]} m puts vehicles outside their {lane_w} m lane"
        )
    _positive(config, "lane_change_speed")
    _positive(config, "lane_change_time_constant")
    behind = _positive(config, "window_behind")
    ahead = _positive(config, "window_ahead")
    if behind < 20 or ahead < 20:
        raise ValueError("config['window_behind'] and ['window_ahead'] must be at least 20 m")
    _integer(config, "spawn_check_interval", 1)

    _positive(config, "ego_length")
    ego_w = _positive(config, "ego_width")
    if ego_w >= lane_w:
        raise ValueError(f"config['ego_width'] = {ego_w!r} must be below the lane width {lane_w!r}")
    _positive(config, "ego_start_range")
    for key in ("initial_lateral_std", "initial_heading_std", "initial_speed_std"):
        _positive(config, key, strict=False)

    v_ref = _range(config, "desired_speed_range", 0.0)
    if v_ref[1] <= 0:
        raise ValueError(
            f"config['desired_speed_range'] must reach above 0, got {config['desired_speed_range']!r}"
        )
    _positive(config, "reference_redraw_rate", strict=False)
    previews = config["preview_times"]
    if (
        not isinstance(previews, (list, tuple))
        or len(previews) != 4
        or any(
            isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p) or p < 0
            for p in previews
        )
    ):
        raise ValueError(f"config['preview_times'] must be 4 non-negative numbers, got {previews!r}")

    m = _integer(config, "surrounding_vehicles", 1)
    if m != 8:
        raise ValueError(
            f"config['surrounding_vehicles'] = {m!r}: the 93-float observation is defined for M = 8"
        )
    _positive(config, "perception_distance")
    _positive(config, "observation_behind", strict=False)
    for key, defaults in _NESTED.items():
        for name in defaults:
            value = config[key][name]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"config[{key!r}][{name!r}] must be a finite number, got {value!r}")
            if key == "observation_scales" and value <= 0:
                raise ValueError(f"config[{key!r}][{name!r}] must be > 0, got {value!r}")
            if key != "observation_scales" and value < 0 and name != "r_live":
                raise ValueError(f"config[{key!r}][{name!r}] must be >= 0, got {value!r}")
    for name in ("dt_ft", "d_st", "d_ss", "d_b", "v_eps", "t_rt", "t_at", "d_sg", "b_ego", "b_lead"):
        if config["cost_weights"][name] <= 0:
            raise ValueError(
                f"config['cost_weights'][{name!r}] must be > 0, got {config['cost_weights'][name]!r}"
            )
    cw = config["cost_weights"]
    if cw["path_footprint"] not in (0, 1):
        raise ValueError(f"config['cost_weights']['path_footprint'] must be 0 or 1, got {cw['path_footprint']!r}")
    if cw["rho_yd"] > 0 and cw["s_yd"] == 0 and not cw["b_yd"] < cw["b_ego"]:
        raise ValueError(
            f"config['cost_weights']['b_yd'] = {cw['b_yd']!r} must be below b_ego = {cw['b_ego']!r} "
            "when rho_yd > 0 and s_yd = 0 (the first form of c_yield grows from b_yd to b_ego)"
        )
    _number(config, "braking_threshold")
    _positive(config, "braking_gap", strict=False)
