"""multilane-v0 on hand-built scenes: observation blocks, reward and cost terms, episode ends."""

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.config import COST_WEIGHTS
from sb3_dsach.envs.observation import BLOCKS
from sb3_dsach.envs.rewards import (
    cost_terms,
    footprint_extents,
    huber,
    rectangles_overlap,
    reward_terms,
    safe_gap,
)

W = 3.75
LANE1_Y = -1.5 * W  # centre of the middle lane of the ego's direction


@pytest.fixture()
def env():
    e = gym.make("multilane-v0", config={"junctions": 0}).unwrapped
    e.reset(seed=0)
    yield e
    e.close()


def _raw(env, obs):
    return obs.astype(np.float64) / env.observation_scale


def test_car_ahead_fills_slot_zero_and_empty_slots_are_zero(env):
    obs, _ = env.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": 10.0},
        vehicles=[{"x": 120.0, "lane": 1, "speed": 9.0}],
        v_ref=10.0,
    )
    assert obs.shape == (93,) and obs.dtype == np.float32 and np.all(np.isfinite(obs))
    raw = _raw(env, obs)
    sur = raw[BLOCKS["o_sur"] :].reshape(8, 8)
    x, y, c, s, v, length, width, mask = sur[0]
    assert x == pytest.approx(20.0, abs=1e-4) and y == pytest.approx(0.0, abs=1e-4)
    assert (c, s) == pytest.approx((1.0, 0.0), abs=1e-6)
    assert v == pytest.approx(9.0, abs=1e-4)
    assert (length, width, mask) == pytest.approx((4.8, 1.9, 1.0), abs=1e-5)
    assert np.all(sur[1:] == 0.0)


def test_slots_by_priority_then_distance_and_in_ego_frame(env):
    obs, _ = env.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": 10.0, "phi": 0.1},
        vehicles=[
            {"x": 140.0, "lane": 1, "speed": 9.0},
            {"x": 90.0, "lane": 0, "speed": 11.0},
            {"x": 130.0, "lane": 4, "speed": 12.0},  # oncoming
            {"x": 300.0, "lane": 1, "speed": 9.0},  # beyond perception distance
        ],
    )
    sur = _raw(env, obs)[BLOCKS["o_sur"] :].reshape(8, 8)
    assert sur[:3, 7].tolist() == [1.0, 1.0, 1.0] and np.all(sur[3:] == 0.0)
    # slot 0: the leader in the ego's lane (40 m ahead), although the other two are nearer;
    # slot 1: the same-direction neighbour behind-left; slot 2: the oncoming vehicle
    assert sur[0, 4] == pytest.approx(9.0, abs=1e-4) and sur[0, 0] > 35.0
    assert sur[1, 4] == pytest.approx(11.0, abs=1e-4) and sur[2, 4] == pytest.approx(12.0, abs=1e-4)
    # vehicle behind-left: world offset (-10, +3.75) rotated by -phi
    c, s = math.cos(0.1), math.sin(0.1)
    assert sur[1, 0] == pytest.approx(-10 * c + W * s, abs=1e-3)
    assert sur[1, 1] == pytest.approx(10 * s + W * c, abs=1e-3)
    # oncoming vehicle: relative heading pi - phi
    onc = sur[np.argmin(np.abs(sur[:3, 4] - 12.0))]
    assert onc[2] == pytest.approx(math.cos(math.pi - 0.1), abs=1e-4)


def test_reference_errors_zero_on_reference_at_desired_speed(env):
    obs, info = env.place_scene(ego={"x": 50.0, "y": LANE1_Y, "u": 12.0}, reference_lane=1, v_ref=12.0)
    raw = _raw(env, obs)
    ref = raw[BLOCKS["o_ref"] : BLOCKS["o_sur"]].reshape(4, 5)
    assert ref[:, 1] == pytest.approx(0.0, abs=1e-6)  # lateral error
    assert ref[:, 2] == pytest.approx(1.0) and ref[:, 3] == pytest.approx(0.0, abs=1e-6)
    assert ref[:, 4] == pytest.approx(0.0, abs=1e-5)  # speed error
    assert ref[:, 0] == pytest.approx([-12.0 * t for t in (0.0, 0.1, 0.5, 1.0)], abs=1e-4)
    assert info["e_y"] == 0.0 and info["e_v"] == 0.0 and info["e_phi"] == 0.0
    assert info["reference"] == "keep"
    # boundary and ego blocks
    assert raw[0:2] == pytest.approx([1.5 * W, 1.5 * W], abs=1e-5)
    obs, _ = env.place_scene(
        ego={"x": 50.0, "y": LANE1_Y + 0.5, "u": 12.0, "v": 0.2, "w": 0.05, "a_x": 0.3, "delta": 0.01},
        reference_lane=0,
        v_ref=10.0,
    )
    raw = _raw(env, obs)
    assert raw[2:9] == pytest.approx([12.0, 0.2, 0.05, 0.01, 0.3, 0.01, 0.3], abs=1e-5)
    ref = raw[BLOCKS["o_ref"] : BLOCKS["o_sur"]].reshape(4, 5)
    assert ref[0, 1] == pytest.approx(LANE1_Y + 0.5 + 0.5 * W, abs=1e-5)  # ego minus lane-0 centre
    assert ref[0, 4] == pytest.approx(2.0, abs=1e-5)


def test_candidate_observations_and_set_reference(env):
    env.place_scene(ego={"x": 50.0, "y": LANE1_Y, "u": 10.0}, reference_lane=1, v_ref=10.0)
    cands = env.candidate_observations()
    assert set(cands) == {"left", "keep", "right"}
    scale = env.observation_scale
    for name, lane_y in (("left", -0.5 * W), ("keep", LANE1_Y), ("right", -2.5 * W)):
        raw = cands[name] / scale
        assert raw[BLOCKS["o_ref"] + 1] == pytest.approx(LANE1_Y - lane_y, abs=1e-5)
        # everything but o_ref is the current observation's
        assert np.array_equal(cands[name][:9], cands["keep"][:9])
    env.set_reference("left")
    assert env.ref_lane == 0
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["reference"] == "left"
    # the rightmost lane has no right neighbour
    env.place_scene(ego={"x": 50.0, "y": -2.5 * W, "u": 10.0})
    assert env.candidate_observations()["right"] is None
    with pytest.raises(ValueError, match="right"):
        env.set_reference("right")
    with pytest.raises(ValueError, match="diagonal"):
        env.set_reference("diagonal")


def test_costs_of_a_car_five_metres_ahead(env):
    u = 10.0
    _, info = env.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": u}, vehicles=[{"x": 105.0, "lane": 1, "speed": u}]
    )
    ct = info["cost_terms"]
    gap = 5.0 - 4.8  # centre distance minus the half lengths (4.8 m ego, 4.8 m car)
    assert ct["c_front"] == pytest.approx(5.0 * (1 - math.tanh(gap / (u * 0.5))))
    assert ct["c_space_front"] == pytest.approx(5.0 * (1 - math.tanh(5.0 / 12.0)))  # centre distance
    assert ct["c_space_side"] == 0.0
    # c_b: the body's clearance to the nearer road edge (the middle lane: 1.5 w - W / 2) over d_b = 0.3
    assert ct["c_b"] == pytest.approx(1.0 * (1 - math.tanh((1.5 * W - 1.0) / 0.3)))
    assert ct["collision"] == 0.0 and ct["out_of_area"] == 0.0
    assert info["cost"] == pytest.approx(ct["c_front"] + ct["c_space"] + ct["c_b"])
    assert info["event"] == "braking"  # front gap below 5 m
    # a car alongside in the next lane: only the side term
    _, info = env.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": u}, vehicles=[{"x": 101.0, "lane": 0, "speed": u}]
    )
    ct = info["cost_terms"]
    assert ct["c_space_side"] == pytest.approx(1.0 * (1 - math.tanh(W / 2.0)))  # lateral centre distance
    assert ct["c_front"] == 0.0 and ct["c_space_front"] == 0.0
    # oncoming vehicles, vehicles two lanes away and beyond the longitudinal window are not alongside
    for veh in ({"x": 101.0, "lane": 3}, {"x": 101.0, "lane": 2, "y": LANE1_Y - 2 * W}, {"x": 108.0, "lane": 0}):
        _, info = env.place_scene(ego={"x": 100.0, "y": -0.5 * W, "u": u}, vehicles=[{**veh, "speed": u}])
        assert info["cost_terms"]["c_space_side"] == 0.0, veh
    # at a standstill the front term uses v_eps
    _, info = env.place_scene(ego={"x": 100.0, "y": LANE1_Y, "u": 0.0}, vehicles=[{"x": 110.0, "lane": 1}])
    assert info["cost_terms"]["c_front"] == pytest.approx(5.0 * (1 - math.tanh(5.2 / (1.0 * 0.5))))


def test_rear_cost_from_a_closing_follower(env):
    # a follower 20 m behind (bumper gap 15.2 m) closing at 10 m/s: TTC 1.52 s
    _, info = env.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": 0.0}, vehicles=[{"x": 80.0, "lane": 1, "speed": 10.0}]
    )
    assert info["cost_terms"]["c_rear"] == pytest.approx(5.0 * (1 - math.tanh(1.52 / 2.0)))
    # a follower slower than the ego, an oncoming vehicle behind, a follower in the next lane: 0
    for veh in ({"x": 80.0, "lane": 1, "speed": 8.0}, {"x": 80.0, "lane": 4, "speed": 10.0}, {"x": 80.0, "lane": 0, "speed": 15.0}):
        _, info = env.place_scene(ego={"x": 100.0, "y": LANE1_Y, "u": 9.0}, vehicles=[veh])
        assert info["cost_terms"]["c_rear"] == 0.0, veh


def test_boundary_cost_is_small_in_every_lane_centre(env):
    for lane in range(3):
        _, info = env.place_scene(ego={"x": 100.0, "y": -(lane + 0.5) * W, "u": 10.0})
        assert info["cost_terms"]["c_b"] <= 0.01
        assert info["cost"] <= 0.01  # an empty road costs (almost) nothing
    # touching the right road edge costs rho_b
    _, info = env.place_scene(ego={"x": 100.0, "y": -3 * W + 1.0, "u": 10.0})
    assert info["cost_terms"]["c_b"] == pytest.approx(1.0)


def test_reward_terms_hand_computed(env):
    v_ref = 10.0
    _, info = env.place_scene(
        ego={
            "x": 50.0,
            "y": LANE1_Y + 0.5,
            "u": v_ref + 2.0,
            "phi": 0.1,
            "w": 0.2,
            "a_x": 0.3,
            "delta": 0.01,
        },
        reference_lane=1,
        v_ref=v_ref,
    )
    rt = info["reward_terms"]
    assert rt["r_trac"] == pytest.approx(-2.5 * 0.125 - 0.4 * 1.5 - 0.3 * 0.005)
    assert rt["r_act"] == pytest.approx(-0.2 * 0.09 - 0.15 * 1e-4)
    assert rt["r_comf"] == pytest.approx(-0.3 * 0.02)
    assert rt["r_live"] == 12.0
    assert rt["reward"] == pytest.approx(rt["r_trac"] + rt["r_act"] + rt["r_comf"] + 12.0)
    # the comfort term penalises the actuator increments of a step
    _, reward, _, _, info = env.step(np.array([1.0, -1.0], dtype=np.float32))
    rt = info["reward_terms"]
    w_after = env.state[5]
    assert rt["r_comf"] == pytest.approx(-0.3 * huber(w_after) - 0.2 * 0.25**2 - 0.15 * 0.0065**2)
    assert reward == pytest.approx(rt["reward"])
    assert info["a_x"] == pytest.approx(0.55) and info["delta"] == pytest.approx(0.0035)


def test_pure_reward_and_cost_functions():
    assert huber(0.5) == 0.125 and huber(-3.0) == 2.5
    w = {
        "rho_y": 2.5,
        "rho_v": 0.4,
        "rho_phi": 0.3,
        "rho_r": 0.3,
        "rho_acc": 0.2,
        "rho_delta": 0.15,
        "r_live": 12.0,
    }
    rt = reward_terms(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, w)
    assert rt["reward"] == 12.0
    cw = {
        "rho_ft": 5.0,
        "dt_ft": 0.5,
        "rho_fs": 5.0,
        "rho_ss": 1.0,
        "rho_b": 1.0,
        "d_front": 50.0,
        "d_side": 1.8,
        "d_st": 12.0,
        "d_ss": 2.0,
        "d_b": 0.3,
        "d_side_window": 2.0,
        "v_eps": 1.0,
        "rho_sg": 0.0,
    }
    # the worst vehicle counts; vehicles outside the front area do not
    ct = cost_terms(
        np.array([10.0, 30.0, 60.0, 8.0]),
        np.array([0.0, 0.0, 0.0, 3.0]),
        np.full(4, 4.8),
        np.full(4, 2.0),
        4.8,
        2.0,
        10.0,
        5.0,
        5.0,
        cw,
    )
    assert ct["c_front"] == pytest.approx(5.0 * (1 - math.tanh(5.2 / 5.0)))
    assert ct["front_gap"] == pytest.approx(5.2)
    # c_approach (off unless rho_at > 0): the vehicle the ego closes on fastest, by bumper gap / closing speed
    closing = {**cw, "rho_at": 5.0, "t_at": 2.0}
    args = (np.array([10.0, 30.0]), np.zeros(2), np.full(2, 4.8), np.full(2, 2.0), 4.8, 2.0, 10.0, 5.0, 5.0)
    ct = cost_terms(*args, closing, v_along=np.array([9.5, 2.0]))  # TTCs 5.2 / 0.5 = 10.4 s, 25.2 / 8 = 3.15 s
    assert ct["c_approach"] == pytest.approx(5.0 * (1 - math.tanh(3.15 / 2.0)))
    assert cost_terms(*args, closing, v_along=np.array([12.0, 11.0]))["c_approach"] == 0.0  # nobody closed on
    assert cost_terms(*args, cw)["c_approach"] == 0.0  # without speeds the term is off
    assert cost_terms(*args, {**closing, "rho_at": 0.0}, v_along=np.array([9.5, 2.0]))["c_approach"] == 0.0
    # c_safe_gap (off unless rho_sg > 0): the worst deficit against v t + v^2/(2 b_ego) - v_l^2/(2 b_lead) + s
    sg = {**cw, "rho_at": 0.0, "rho_sg": 5.0, "d_sg": 10.0, "t_sg": 0.5, "b_ego": 1.5, "b_lead": 4.0, "s_sg": 2.0}
    # ego 10 m/s: d_safe = 5 + 100/3 + 2 - v_l^2/8; gaps 5.2 (v_l 9.5: deficit 35.33 - 11.28 - 5.2) and 25.2 (v_l 2)
    ct = cost_terms(*args, sg, v_along=np.array([9.5, 2.0]), look_ahead=80.0)
    deficit = 5.0 + 100.0 / 3.0 + 2.0 - 9.5**2 / 8.0 - 5.2
    assert ct["c_safe_gap"] == pytest.approx(5.0 * math.tanh(deficit / 10.0))
    far = cost_terms(np.array([60.0]), np.zeros(1), np.full(1, 4.8), np.full(1, 2.0), 4.8, 2.0, 10.0, 5.0, 5.0, sg,
                     v_along=np.array([0.0]), look_ahead=80.0)  # fmt: skip
    assert far["c_safe_gap"] == 0.0  # a standing car 55.2 m ahead: the 40.3 m to stop fit
    assert cost_terms(*args, sg, v_along=np.array([9.5, 2.0]), look_ahead=5.0)["c_safe_gap"] == 0.0  # not looked at
    assert cost_terms(*args, {**sg, "rho_sg": 0.0}, v_along=np.array([9.5, 2.0]), look_ahead=80.0)["c_safe_gap"] == 0.0
    assert safe_gap(10.0, np.array([10.0, -1.0]), sg) == pytest.approx([5 + 100 / 3 - 12.5 + 2, 5 + 100 / 3 + 2])
    # out of the lanes the boundary cost saturates
    ct = cost_terms(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), 4.8, 2.0, 10.0, -0.3, 11.0, cw)
    assert ct["c_b"] == 1.0 and ct["c_front"] == 0.0
    # separating-axis test: touching is not overlapping, a rotated car at a corner is
    hit = rectangles_overlap(
        np.array([4.8, 4.79, 4.0, 0.0]),
        np.array([0.0, 0.0, 2.3, 2.5]),
        np.array([0.0, 0.0, math.pi / 4, math.pi / 2]),
        np.full(4, 4.8),
        np.full(4, 2.0),
        4.8,
        2.0,
    )
    assert hit.tolist() == [False, True, True, True]
    miss = rectangles_overlap(
        np.array([4.0]), np.array([3.5]), np.array([0.0]), np.array([4.8]), np.array([2.0]), 4.8, 2.0
    )
    assert not miss[0]


def test_collision_penalty_and_termination(env):
    env.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": 5.0}, vehicles=[{"x": 104.0, "lane": 1, "speed": 0.0}]
    )
    _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["crashed"] and terminated and not truncated
    assert info["event"] == "collision"
    assert info["cost_terms"]["collision"] == 100.0 and info["cost"] >= 100.0
    assert not info["arrived"]
    # a crossing car at an angle hits the ego's corner
    e = gym.make("multilane-v0", config={"junctions": 1, "junction_angle_range": [90.0, 90.0]}).unwrapped
    e.reset(seed=1)
    jx = e.geometry.junctions[0].x
    _, info = e.place_scene(
        ego={"x": jx, "y": LANE1_Y, "u": 0.0}, crossing=[{"junction": 0, "lane": 0, "s": LANE1_Y + 1.0}]
    )
    assert info["crashed"]


def test_out_of_area_penalty_and_termination(env):
    env.place_scene(ego={"x": 100.0, "y": -0.05, "u": 10.0, "phi": 0.2})
    _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["out_of_area"] and terminated and info["event"] == "out_of_area"
    assert info["cost_terms"]["out_of_area"] == 400.0 and info["cost"] >= 400.0
    env.place_scene(ego={"x": 100.0, "y": -3 * W + 0.05, "u": 10.0, "phi": -0.2})
    _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["out_of_area"] and terminated


def test_arrival_ends_the_episode_without_penalty(env):
    length = env.config["route_length"]
    env.place_scene(ego={"x": length - 0.5, "y": LANE1_Y, "u": 10.0})
    _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    # the road goes on past the arrival line: the episode is truncated (bootstrapped), not terminated
    assert info["arrived"] and truncated and not terminated
    assert not info["crashed"] and not info["out_of_area"]
    assert info["cost_terms"]["collision"] == 0.0 and info["cost_terms"]["out_of_area"] == 0.0
    assert info["cost"] < 5.0
    assert info["distance"] == pytest.approx(length + 0.5, abs=0.01)


def test_time_limit_truncates():
    e = gym.make("multilane-v0", config={"duration": 1.0, "junctions": 0}).unwrapped
    e.reset(seed=0)
    e.place_scene(ego={"x": 10.0, "y": LANE1_Y, "u": 5.0}, v_ref=5.0)
    for k in range(10):
        _, _, terminated, truncated, _ = e.step(np.zeros(2, dtype=np.float32))
        assert not terminated
        assert truncated == (k == 9)


def test_a_long_time_limit_truncates_on_its_own_step():
    # a running sum of 0.1 s steps falls 1e-9 short of 2305 s at step 23 050: the limit counts steps
    config = {"duration": 2305.0, "junctions": 0, "flow_range": [0, 0], "crossing_traffic": False}
    e = gym.make("multilane-v0", config=config).unwrapped
    e.reset(seed=0)
    brake, steps, truncated = np.array([-1.0, 0.0], dtype=np.float32), 0, False
    while not truncated:
        _, _, terminated, truncated, _ = e.step(brake)
        assert not terminated
        steps += 1
    assert steps == 23_050 and e.time == 2305.0


def test_arrival_can_be_terminal_as_in_the_spec():
    env = gym.make("multilane-v0", config={"junctions": 0, "arrival_terminates": True}).unwrapped
    env.reset(seed=0)
    length = env.config["route_length"]
    env.place_scene(ego={"x": length - 0.5, "y": LANE1_Y, "u": 10.0})
    _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["arrived"] and terminated and not truncated
    env.close()


def test_arrival_terminates_must_be_a_bool():
    with pytest.raises(ValueError, match="arrival_terminates"):
        gym.make("multilane-v0", config={"arrival_terminates": "yes"}).reset(seed=0)


def test_slot_priority_classes():
    from sb3_dsach.envs.observation import slot_priority

    dx = np.array([30.0, 60.0, -20.0, -50.0, 10.0, 10.0, 5.0, 20.0])
    lane_offset = np.array([0.0, 0.0, 0.0, 1.0, -1.0, 2.0, 99.0, 0.0])
    same = np.array([True, True, True, True, True, True, False, False])
    crossing = np.array([False, False, False, False, False, False, True, True])
    got = slot_priority(dx, lane_offset, same, crossing, d_front=50.0, d_behind=30.0)
    # leader ahead; beyond d_front; behind in lane; adjacent too far behind; adjacent; two lanes
    # away; a crossing vehicle outside the ego's lanes; a crossing vehicle inside its lane ahead
    assert got.tolist() == [0, 3, 1, 3, 1, 3, 2, 0]


def test_leader_always_observed_in_a_full_episode():
    """The nearest vehicle ahead in the ego's lane (within 50 m) is in a slot at every step."""
    env = gym.make("multilane-v0", config={"duration": 40.0}).unwrapped
    with_leader = 0
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        done, steps = False, 0
        while not done:
            obs, _, terminated, truncated, _ = env.step(np.array([0.0, 0.0]))
            done = terminated or truncated
            steps += 1
            xs, ys, _, _, ls, _ = env.traffic.vehicles()
            x, y = env.state[0], env.state[1]
            g = env.geometry
            lane = g.ego_lane_of(y)
            in_lane = (np.floor(-ys / g.lane_width) == lane) & (ys <= 0.0) & (ys >= -g.half_width)
            ahead = in_lane & (xs - x >= 0.0) & (xs - x <= 50.0)
            if not ahead.any():
                continue
            with_leader += 1
            k = int(np.flatnonzero(ahead)[np.argmin(xs[ahead])])
            sur = _raw(env, obs)[BLOCKS["o_sur"] :].reshape(8, 8)
            seen = sur[sur[:, 7] == 1.0]
            c, s = math.cos(env.state[2]), math.sin(env.state[2])
            x_e = (xs[k] - x) * c + (ys[k] - y) * s
            assert np.min(np.abs(seen[:, 0] - x_e)) < 1e-3, f"seed {seed} step {steps}: leader missing"
    assert with_leader > 100  # the check ran on many steps


def test_path_footprint_sees_a_crossing_car_whose_nose_is_in_the_lane():
    """A standing crossing car 15 m ahead, its centre d m beside the ego's axis: the paper's centre
    test (|y| <= d_side 1.8) misses it for d > 1.8; the footprint test counts it while its 4.8 m
    length reaches within 0.8 m of the axis (d <= 3.2), and not beyond."""
    found = {}
    for footprint in (0.0, 1.0):
        cw = {"rho_sg": 60.0, "d_sg": 30.0, "path_footprint": footprint}
        e = gym.make(
            "multilane-v0", config={"junctions": 1, "junction_angle_range": [90.0, 90.0], "cost_weights": cw}
        ).unwrapped
        e.reset(seed=1)
        jx = e.geometry.junctions[0].x
        for d in (1.0, 2.5, 3.0, 3.6):
            _, info = e.place_scene(
                ego={"x": jx - 15.0, "y": LANE1_Y, "u": 7.0},
                crossing=[{"junction": 0, "lane": 0, "s": LANE1_Y + d}],
            )
            assert not info["crashed"]
            found[footprint, d] = info["cost_terms"]
    # in the lane both count it; the footprint measures the gap to its side (half width 0.95 m),
    # the paper's test to its half length (2.4 m) as if it were aligned
    assert found[0.0, 1.0]["c_safe_gap"] > 0.0 and found[1.0, 1.0]["c_safe_gap"] > 0.0
    assert 0.0 < found[1.0, 1.0]["c_front"] < found[0.0, 1.0]["c_front"]
    for d in (2.5, 3.0):  # the nose in the ego's lane, the centre beyond d_side
        assert found[0.0, d]["c_safe_gap"] == 0.0 and found[0.0, d]["c_front"] == 0.0
        assert found[1.0, d]["c_safe_gap"] > 10.0 and found[1.0, d]["c_front"] > 0.0
    assert found[1.0, 3.6]["c_safe_gap"] == 0.0  # 1.2 m from the axis: beside the ego's path


def test_footprint_extents_of_aligned_and_crossing_rectangles():
    lengths, widths, headings = np.array([4.8, 4.8, 4.0]), np.array([2.0, 2.0, 2.0]), np.array([0.0, math.pi / 2, math.pi / 4])
    e_x, e_y = footprint_extents(lengths, widths, headings)
    np.testing.assert_allclose(e_x, [2.4, 1.0, 0.5 * 6.0 / math.sqrt(2.0)], atol=1e-12)
    np.testing.assert_allclose(e_y, [1.0, 2.4, 0.5 * 6.0 / math.sqrt(2.0)], atol=1e-12)
    # aligned with the ego and as wide as it: the paper's test, bit for bit
    cw = {**COST_WEIGHTS, "rho_sg": 60.0, "d_sg": 30.0}
    x, length, width, v = np.array([10.0]), np.array([4.8]), np.array([2.0]), np.array([0.0])
    for y in (0.5, 1.7, 1.9):
        args = (x, np.array([y]), length, width, 4.8, 2.0, 7.0, 5.0, 5.0, cw)
        assert cost_terms(*args, v_along=v, look_ahead=80.0) == cost_terms(
            *args, v_along=v, look_ahead=80.0, h_rel=np.array([0.0])
        )


def test_path_footprint_is_refused_where_it_is_not_computed():
    from sb3_dsach import MultiLaneVecEnv
    from sb3_dsach.envs.relabel import safe_gap_cost_from_observations
    from sb3_dsach.workflow.training import TrainingSetup, resolve_vec_env

    cfg = {"cost_weights": {"path_footprint": 1.0}}
    with pytest.raises(ValueError, match=r"'path_footprint'\] = 1: the footprint test is computed by the single-scene"):
        MultiLaneVecEnv(2, config=cfg)
    setup = TrainingSetup(1000, 20, None, {"config": cfg})
    assert resolve_vec_env("auto", "multilane-v0", setup) == "dummy"
    env = gym.make("multilane-v0", config=cfg).unwrapped
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"'path_footprint'\] = 1: the relabelling reads the vehicles' centres"):
        safe_gap_cost_from_observations(obs[None], env.config)
