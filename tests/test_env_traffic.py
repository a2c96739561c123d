"""multilane-v0 traffic: IDM against highway-env, MOBIL lane changes, flow-consistent streaming."""

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401
from sb3_dsach.envs.traffic import idm_acceleration

W = 3.75


@pytest.mark.parametrize(
    "v,v_lead,d", [(10.0, 8.0, 30.0), (12.0, 12.0, 20.0), (5.0, 9.0, 60.0), (15.0, 0.0, 40.0)]
)
def test_idm_matches_highway_env_idm_vehicle(v, v_lead, d):
    from highway_env.road.road import Road, RoadNetwork
    from highway_env.vehicle.behavior import IDMVehicle

    road = Road(RoadNetwork.straight_road_network(1, length=1000.0))
    ego = IDMVehicle(road, [100.0, 0.0], speed=v, target_speed=14.0)
    front = IDMVehicle(road, [100.0 + d, 0.0], speed=v_lead)
    expected = ego.acceleration(ego, front)
    # centre distance d, half lengths (5 + 5) / 2: highway-env's DISTANCE_WANTED = 5 m + LENGTH
    ours = idm_acceleration(np.array([v]), np.array([14.0]), np.array([d]), np.array([v_lead]), True, 5.0)
    assert v * 1.5 + v * (v - v_lead) / (2 * np.sqrt(15.0)) >= 0  # (we floor this term at 0)
    assert ours[0] == pytest.approx(expected, rel=1e-9)
    free = idm_acceleration(np.array([v]), np.array([14.0]), np.array([1.0]), np.array([0.0]), False, 5.0)
    assert free[0] == pytest.approx(ego.acceleration(ego, None), rel=1e-9)


def _scene(vehicles, steps, **cfg):
    env = gym.make("multilane-v0", config={"junctions": 0, **cfg}).unwrapped
    env.reset(seed=0)
    env.place_scene(ego={"x": -100.0, "y": -2.5 * W, "u": 0.0}, vehicles=vehicles)
    for _ in range(steps):
        env.step(np.array([-1.0, 0.0]))
    return env


def test_follower_settles_behind_a_slow_leader_without_collision():
    env = _scene(
        [
            {"x": 60.0, "lane": 0, "speed": 6.0, "v_des": 6.0},
            {"x": 0.0, "lane": 0, "speed": 14.0, "v_des": 14.0},
        ],
        1,
    )
    env.traffic.lane[:] = (
        0  # no lane changes: lane 0's left neighbour is the centre line, block the right one
    )
    env.traffic.main[2] = [6.0, 14.0]
    min_gap = np.inf
    for _ in range(300):
        env.traffic.lane[:] = 0
        env.step(np.array([-1.0, 0.0]))
        m = env.traffic.main
        lead, fol = (0, 1) if m[0, 0] > m[0, 1] else (1, 0)
        min_gap = min(min_gap, m[0, lead] - m[0, fol] - 4.8)
    assert min_gap > 2.0
    assert m[2, fol] == pytest.approx(6.0, abs=0.3)  # it has adopted the leader's speed


def test_mobil_overtakes_a_slow_leader_when_the_next_lane_is_free():
    env = _scene(
        [
            {"x": 40.0, "lane": 1, "speed": 5.0, "v_des": 5.0},
            {"x": 10.0, "lane": 1, "speed": 14.0, "v_des": 14.0},
        ],
        80,
    )
    m = env.traffic.main
    fast = int(np.argmax(m[3]))
    assert env.traffic.lane[fast] in (0, 2)  # changed lane
    assert abs(m[1, fast] - (-(env.traffic.lane[fast] + 0.5) * W)) < 0.5
    assert m[0, fast] > m[0, 1 - fast]  # and passed the slow one


def test_mobil_does_not_cut_in_front_of_a_close_follower():
    # the fast car behind the slow one would like lane 0, but a car is right behind it there
    env = _scene(
        [
            {"x": 40.0, "lane": 1, "speed": 5.0, "v_des": 5.0},
            {"x": 25.0, "lane": 1, "speed": 12.0, "v_des": 14.0},
            {"x": 17.0, "lane": 0, "speed": 14.0, "v_des": 14.0},
            {"x": 17.0, "lane": 2, "speed": 14.0, "v_des": 14.0},
        ],
        5,
    )
    assert env.traffic.lane[1] == 1


def test_streaming_density_follows_the_flow():
    counts = {}
    for q in (600.0, 1200.0):
        env = gym.make(
            "multilane-v0", config={"junctions": 0, "flow_range": [q, q], "duration": 100.0}
        ).unwrapped
        env.reset(seed=1)
        n = []
        for _ in range(200):
            _, _, terminated, truncated, _ = env.step(np.array([0.0, 0.0]))
            n.append(env.n_vehicles)
            if terminated or truncated:
                env.reset()
        counts[q] = np.mean(n)
    # expected count = 6 lanes * 400 m * q / v (v ~ 12 m/s): about 33 and 67
    assert 20 < counts[600.0] < 50
    assert 1.6 < counts[1200.0] / counts[600.0] < 3.0  # (denser traffic is also a bit slower)


def test_a_simple_lane_keeping_driver_mostly_arrives():
    """The training scene is drivable: lane keeping plus IDM on the observed front car arrives."""
    from sb3_dsach.envs.traffic import idm_acceleration

    env = gym.make("multilane-v0", config={"reference_redraw_rate": 0.0}).unwrapped
    outcomes = []
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        while True:
            _, y, phi, u, _, w = env.state
            y_ref = env.geometry.lane_centre(env.ref_lane)
            delta = -0.04 * (y - y_ref) - 0.6 * phi - 0.1 * w
            sur = (obs / env.observation_scale)[29:].reshape(8, 8)
            ahead = [(s[0], s[4], s[5]) for s in sur if s[7] > 0 and s[0] > 0 and abs(s[1]) < 1.8]
            if ahead:
                fx, fv, fl = min(ahead)
                a = idm_acceleration(
                    np.array([u]),
                    np.array([env.v_ref]),
                    np.array([fx]),
                    np.array([fv]),
                    True,
                    0.5 * (4.8 + fl),
                )[0]
            else:
                a = idm_acceleration(
                    np.array([u]), np.array([env.v_ref]), np.array([1.0]), np.array([0.0]), False, 0.0
                )[0]
            action = np.array(
                [np.clip((a - env.a_x) / 0.25, -1, 1), np.clip((delta - env.delta) / 0.0065, -1, 1)]
            )
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                outcomes.append(info["arrived"])
                break
    assert sum(outcomes) >= 8
