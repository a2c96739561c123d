"""multilane-v0 as a gymnasium / SB3 env: registration, checkers, seeding, config and action checks."""

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401
from sb3_dsach.envs import register_envs
from sb3_dsach.envs.multilane import MultiLaneEnv

INFO_KEYS = {
    "cost",
    "cost_terms",
    "reward_terms",
    "crashed",
    "out_of_area",
    "arrived",
    "event",
    "speed",
    "v_ref",
    "e_y",
    "e_phi",
    "e_v",
    "a_x",
    "delta",
    "distance",
    "route_length",
    "reference",
}


def test_registration_and_spaces():
    register_envs()  # idempotent
    register_envs()
    env = gym.make("sb3_dsach:multilane-v0")
    assert isinstance(env.unwrapped, MultiLaneEnv)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert env.observation_space.shape == (93,) and env.observation_space.dtype == np.float32
    cfg = MultiLaneEnv.default_config()
    for key in (
        "route_length",
        "duration",
        "junctions",
        "reference_redraw_rate",
        "desired_speed_range",
        "flow_range",
        "traffic_density_scale",
        "screen_width",
        "scaling",
    ):
        assert key in cfg
    obs, info = env.reset(seed=0)
    assert INFO_KEYS <= set(info)
    assert env.unwrapped.n_vehicles > 10
    env.close()


def test_gymnasium_and_sb3_checkers():
    import warnings

    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("multilane-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # both checkers raise on an API violation and warn on questionable choices
        assert gym_check(env.unwrapped, skip_render_check=True) is None
        assert sb3_check(env, warn=True) is None
    env.close()
    # the only accepted remark: the observation Box is unbounded (the features are scaled, not clipped)
    unexpected = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert unexpected == []


def test_info_fields_every_step():
    env = gym.make("multilane-v0")
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    dist = 0.0
    for _ in range(40):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        assert INFO_KEYS <= set(info)
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        assert info["cost"] >= 0.0 and info["event"] in {"normal", "braking", "collision", "out_of_area"}
        assert info["reference"] in {"left", "keep", "right"}
        assert isinstance(info["crashed"], bool) and isinstance(info["arrived"], bool)
        assert info["distance"] >= dist - 1e-6
        dist = info["distance"]
        assert set(info["cost_terms"]) >= {"c_front", "c_space", "c_b", "collision", "out_of_area"}
        assert set(info["reward_terms"]) >= {"r_trac", "r_act", "r_comf", "r_live"}
        if terminated or truncated:
            break


def _rollout(seed, steps=60):
    env = gym.make("multilane-v0")
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(123)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(np.append(obs, [reward, info["cost"]]))
        if terminated or truncated:
            obs, _ = env.reset()
            out.append(obs)
    return out


def test_same_seed_same_episode():
    a, b = _rollout(7), _rollout(7)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    c = _rollout(8, steps=5)
    assert not np.array_equal(a[0], c[0])
    env = gym.make("multilane-v0")
    o1, _ = env.reset(seed=5)
    env.step(env.action_space.sample())
    o2, _ = env.reset(seed=5)
    assert np.array_equal(o1, o2)


def test_nan_action_raises_and_out_of_range_is_clipped():
    env = gym.make("multilane-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="2 entries"):
        env.step(np.zeros(3))
    a0, d0 = env.a_x, env.delta
    _, _, _, _, info = env.step(np.array([5.0, -5.0]))
    assert info["a_x"] == pytest.approx(min(a0 + 0.25, 0.8))
    assert info["delta"] == pytest.approx(max(d0 - 0.0065, -0.065))


@pytest.mark.parametrize(
    "bad,match",
    [
        ({"lanes_per_direction": -1}, "lanes_per_direction"),
        ({"flow_range": [1200.0, 600.0]}, "reversed"),
        ({"junction_angle_range": [0.0, 120.0]}, "junction_angle_range"),
        ({"junction_angle_range": [60.0, 190.0]}, "junction_angle_range"),
        ({"route_length": -5.0}, "route_length"),
        ({"desired_speed_range": [15.0, 8.0]}, "reversed"),
        ({"lane_width": float("nan")}, "lane_width"),
        ({"junctions": 5, "route_length": 400.0}, "do not fit"),
        ({"cost_weights": {"rho_ft": -1.0}}, "rho_ft"),
        ({"cost_weights": {"typo": 1.0}}, "unknown"),
        ({"no_such_key": 1}, "unknown"),
        ({"simulation_frequency": 15}, "simulation_frequency"),
        ({"flow_range": [600.0, 5000.0]}, "flow_range"),
        ({"crossing_gap_margin": -0.5}, "crossing_gap_margin"),
        ({"crossing_acceleration": 0.0}, "crossing_acceleration"),
        ({"crossing_main_acceleration": "fast"}, "crossing_main_acceleration"),
        ({"crossing_obstacle_lookahead": float("inf")}, "crossing_obstacle_lookahead"),
        ({"observation_behind": -1.0}, "observation_behind"),
        ({"cost_weights": {"t_rt": 0.0}}, "t_rt"),
        ({"cost_weights": {"t_at": 0.0}}, "t_at"),
        ({"cost_weights": {"b_lead": 0.0}}, "b_lead"),
        ({"cost_weights": {"d_sg": -1.0}}, "d_sg"),
        ({"cost_weights": {"d_side_window": -2.0}}, "d_side_window"),
        ({"cost_weights": {"rho_rt": float("nan")}}, "rho_rt"),
        ({"cost_weights": {"path_footprint": 0.5}}, "path_footprint"),
    ],
)
def test_config_validation(bad, match):
    with pytest.raises(ValueError, match=match):
        gym.make("multilane-v0", config=bad)
    env = gym.make("multilane-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(options={"config": bad})


def test_partial_nested_config_keeps_other_defaults():
    env = gym.make("multilane-v0", config={"cost_weights": {"rho_ft": 2.0}}).unwrapped
    assert env.config["cost_weights"]["rho_ft"] == 2.0 and env.config["cost_weights"]["rho_fs"] == 5.0


def test_reference_redraws_only_when_enabled():
    env = gym.make("multilane-v0", config={"reference_redraw_rate": 0.0, "duration": 30.0}).unwrapped
    env.reset(seed=3)
    lane = env.ref_lane
    for _ in range(100):
        env.step(np.zeros(2))
        assert env.ref_lane == lane
    env = gym.make("multilane-v0", config={"reference_redraw_rate": 5.0, "duration": 30.0}).unwrapped
    env.reset(seed=3)
    seen = set()
    for _ in range(100):
        *_, info = env.step(np.zeros(2))
        seen.add(env.ref_lane)
    assert len(seen) >= 2


def test_streaming_window_keeps_traffic_bounded_on_a_long_route():
    env = gym.make(
        "multilane-v0",
        config={
            "route_length": 12000.0,
            "junctions": 20,
            "duration": 1000.0,
            "desired_speed_range": [15.0, 15.0],
        },
    ).unwrapped
    env.reset(seed=0)
    env.place_scene(ego={"x": 0.0, "y": -1.5 * 3.75, "u": 15.0}, v_ref=15.0, streaming=True)
    counts, xs = [], []
    for _ in range(400):
        _, _, terminated, _, info = env.step(np.zeros(2))
        counts.append(env.n_vehicles)
        assert not terminated or info["crashed"]
        if terminated:
            break
        tr = env.traffic
        if tr.n_main == 0:  # the scene starts empty; the edges refill it every few steps
            continue
        xs.append((tr.main[0].min() - env.state[0], tr.main[0].max() - env.state[0]))
    lo = np.array(xs)
    # removal runs every spawn_check_interval (0.5 s): vehicles overshoot the edges by at most that
    slack = 0.5 * 35.0
    assert lo[:, 0].min() >= -env.config["window_behind"] - slack
    assert lo[:, 1].max() <= env.config["window_ahead"] + slack
    assert 20 < np.mean(counts) < 200
    # every lane carries traffic through the window (refilled at both edges)
    assert set(env.traffic.lane.tolist()) == set(range(6))


def test_crossing_vehicle_yields_then_crosses():
    from sb3_dsach.envs.traffic import CCOMMIT, CS

    cfg = {"junctions": 1, "crossing_traffic": True, "junction_angle_range": [75.0, 75.0], "duration": 60.0}
    env = gym.make("multilane-v0", config=cfg).unwrapped
    env.reset(seed=0)
    jn = env.geometry.junctions[0]
    s_stop = float(jn.s_stop[0])
    # ego 1.5 s from the conflict area at a steady 12 m/s in lane 1: the crossing car (lane 0,
    # which crosses main lanes 2, 1, 0, then the oncoming ones) must not go before the ego
    env.place_scene(
        ego={"x": jn.box_lo - 18.0, "y": -1.5 * 3.75, "u": 12.0},
        crossing=[{"junction": 0, "lane": 0, "s": s_stop - 12.0, "speed": 6.0}],
        v_ref=12.0,
    )
    tr = env.traffic
    s_enter_lane_1 = float(tr._lane_intervals(jn, np.array([0]))[0][0, 1])
    ego_clear_x = float(jn.pair_conflict_hi[0, 1]) + 0.5 * env.config["ego_length"]
    committed_at = None
    for k in range(250):
        _, _, _, _, info = env.step(np.zeros(2))
        assert not info["crashed"]
        if committed_at is None and tr.cross[CCOMMIT, 0] > 0:
            committed_at = k
        if env.state[0] < ego_clear_x:  # the ego still occupies lane 1's conflict area or comes to it
            assert tr.cross[CS, 0] < s_enter_lane_1
    assert committed_at is not None and committed_at >= 10  # it waited at first
    assert tr.cross[CS, 0] > float(jn.s_exit[0])  # and it has crossed the whole road
    assert tr.crossings == 1


def test_main_traffic_stops_for_a_committed_crossing_car():
    cfg = {"junctions": 1, "junction_angle_range": [90.0, 90.0]}
    env = gym.make("multilane-v0", config=cfg).unwrapped
    env.reset(seed=0)
    jn = env.geometry.junctions[0]
    # a slow crossing car already past its stop line, a main-road car approaching lane 2
    env.place_scene(
        ego={"x": jn.x - 200.0, "y": -1.5 * 3.75, "u": 0.0},
        vehicles=[{"x": jn.x - 45.0, "lane": 2, "speed": 10.0}],
        crossing=[{"junction": 0, "lane": 0, "s": float(jn.s_stop[0]) + 2.0, "speed": 0.5, "v_des": 0.5}],
    )
    env.traffic.lane[:] = 2
    for _ in range(60):
        env.step(np.array([-1.0, 0.0]))
    front = env.traffic.main[0, 0] + 2.4
    assert front < float(jn.lane_conflict_lo[2]) + 0.5


def _overlapping_pairs(xs, ys, hs, ls, ws):
    """Pairs (i < j) of traffic rectangles that overlap (separating-axis test, broadcast)."""
    from sb3_dsach.envs.rewards import rectangles_overlap

    dx, dy = xs[None, :] - xs[:, None], ys[None, :] - ys[:, None]
    c, s = np.cos(hs)[:, None], np.sin(hs)[:, None]
    xe, ye = dx * c + dy * s, -dx * s + dy * c
    hit = rectangles_overlap(
        xe, ye, hs[None, :] - hs[:, None], ls[None, :], ws[None, :], ls[:, None], ws[:, None]
    )
    return np.argwhere(np.triu(hit, k=1))


def test_traffic_does_not_run_into_itself():
    cfg = {"duration": 100.0, "route_length": 2000.0, "junctions": 3, "crossing_flow_range": [400.0, 800.0]}
    env = gym.make("multilane-v0", config=cfg).unwrapped
    env.reset(seed=0)
    main_main = main_cross = 0
    steps = 600
    for _ in range(steps):
        env.step(np.array([-0.2, 0.0]))  # the ego stops: traffic queues behind it and passes it
        xs, ys, hs, _, ls, ws = env.traffic.vehicles()
        pairs = _overlapping_pairs(xs, ys, hs, ls, ws)
        n_main = env.traffic.n_main
        cross = (pairs >= n_main).any(axis=1)
        main_cross += int(cross.sum())
        main_main += int((~cross).sum())
    # crossing traffic accepts gaps, waits before a lane it cannot enter, and main-road traffic
    # stops for a crossing vehicle inside its lane: they never overlap ...
    assert main_cross == 0
    assert env.traffic.crossings >= 10  # ... although crossing vehicles do cross
    assert main_main <= steps * 0.02  # rare side scrapes at the end of aborted lane changes at most


def test_junction_conflict_areas_follow_the_vehicle_size_config():
    """The crossing strips' conflict areas are as wide as the widest, most offset crossing vehicle."""
    cfg = {"junction_angle_range": [80.0, 80.0]}
    base = gym.make("multilane-v0", config=cfg).unwrapped
    base.reset(seed=0)
    wide = gym.make("multilane-v0", config={**cfg, "lateral_offset_range": [-0.5, 0.5], "vehicle_width_range": [1.8, 2.4]}).unwrapped
    wide.reset(seed=0)
    jb, jw = base.geometry.junctions[0], wide.geometry.junctions[0]
    assert (jb.max_width, jb.max_offset) == (2.1, 0.3) and (jw.max_width, jw.max_offset) == (2.4, 0.5)
    widen = (0.15 + 0.2) / jb.sin  # half the extra width plus the extra offset, along the main road
    assert np.allclose(jb.pair_conflict_lo - jw.pair_conflict_lo, widen)
    assert np.allclose(jw.pair_conflict_hi - jb.pair_conflict_hi, widen)
