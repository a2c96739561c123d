"""The scripted IDM driver (sb3_dsach.envs.scripted): held-out scenarios, its rules on hand-built scenes."""

import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.dynamics import AX_MIN
from sb3_dsach.envs.scripted import (
    SCRIPTED_DRIVERS,
    IDMDriver,
    idm_desired_acceleration,
    make_scripted_driver,
    travel_time,
)
from sb3_dsach.envs.traffic import CS
from sb3_dsach.workflow.evaluation import evaluation_config, held_out_seeds

W = 3.75
LANE1_Y = -1.5 * W


def _run(env, driver, steps):
    """Step ``steps`` times (or until the episode ends); per-step (x, u, a_x, reason, info)."""
    out = []
    for _ in range(steps):
        action = driver(None)
        assert action.shape == (2,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1.0)
        _, _, terminated, truncated, info = env.step(action)
        e = env.unwrapped
        out.append((e.state[0], e.state[3], e.a_x, driver.last["reason"], info))
        if terminated or truncated:
            break
    return out


def test_idm_driver_arrives_without_collision_on_held_out_scenarios():
    env = gym.make("multilane-v0", config=evaluation_config())
    driver = make_scripted_driver("idm", env)
    outcomes = []
    for seed in held_out_seeds(20):
        obs, info = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(driver(obs))
            if terminated or truncated:
                break
        outcomes.append("collision" if info["crashed"] else "arrival" if info["arrived"] else "other")
    env.close()
    assert outcomes.count("collision") == 0, outcomes
    assert outcomes.count("arrival") >= 19, outcomes


def test_make_scripted_driver_names_a_bad_name():
    env = gym.make("multilane-v0")
    assert isinstance(make_scripted_driver("idm", env), IDMDriver)
    assert set(SCRIPTED_DRIVERS) == {"idm"}
    with pytest.raises(ValueError, match=r"unknown scripted driver 'idn'; known: \['idm'\]"):
        make_scripted_driver("idn", env)


def test_unbound_driver_pickles_and_binds():
    import pickle

    env = gym.make("multilane-v0")
    driver = make_scripted_driver("idm", env, time_gap=3.0)
    copy = pickle.loads(pickle.dumps(driver))
    assert copy.env is None and copy.time_gap == 3.0
    with pytest.raises(RuntimeError, match="not bound"):
        copy(None)
    env.reset(seed=1)
    assert copy.bind(env)(None).shape == (2,)


def test_travel_time_and_idm_law():
    assert travel_time(0.0, 5.0, 1.0, 10.0) == 0.0
    assert travel_time(10.0, 0.0, 0.0, 10.0) == math.inf
    assert travel_time(20.0, 10.0, 0.0, 10.0) == pytest.approx(2.0)
    assert travel_time(8.0, 0.0, 1.0, 10.0) == pytest.approx(4.0)  # s = t^2 / 2
    # accelerates to 2 m/s in 2 s (2 m), then 8 m at 2 m/s
    assert travel_time(10.0, 0.0, 1.0, 2.0) == pytest.approx(6.0)
    # IDM: free road at the desired speed is 0, a leader at the desired gap halves nothing: -a_max
    assert idm_desired_acceleration(10.0, 10.0, None, 0.0, 0.8, 1.0, 2.5, 10.0) == pytest.approx(0.0)
    gap = 10.0 + 10.0 * 2.5  # s0 + v T, same speed
    assert idm_desired_acceleration(10.0, 10.0, gap, 10.0, 0.8, 1.0, 2.5, 10.0) == pytest.approx(-0.8)


@pytest.fixture()
def straight_env():
    env = gym.make("multilane-v0", config={"junctions": 0, "reference_redraw_rate": 0.0})
    env.reset(seed=0)
    yield env
    env.close()


def test_brakes_early_and_stops_behind_a_standing_leader(straight_env):
    e = straight_env.unwrapped
    e.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": 12.0},
        vehicles=[{"x": 190.0, "lane": 1, "speed": 0.0}],
        v_ref=12.0,
    )
    driver = IDMDriver(straight_env)
    trace = _run(straight_env, driver, 600)
    assert not any(info["crashed"] for *_, info in trace)
    # braking starts at once (the leader is 85 m ahead: 60 m of stopping distance at 1.2 m/s^2)
    assert min(a for _, _, a, _, _ in trace[:30]) < -0.5
    assert all(a >= AX_MIN for _, _, a, _, _ in trace)
    # the "standing" leader (v_des 0) creeps at 0.15 m/s (IDM at v_des ~ 0): the ego creeps
    # behind it at the standstill gap
    x, u, *_ = trace[-1]
    gap = e.traffic.main[0, 0] - 2.4 - (x + 2.4)
    assert u < 0.3
    assert driver.standstill - 1.0 <= gap <= driver.standstill + 2.0
    assert {r for *_, r, _ in trace} == {"follow"}


def test_follows_a_slower_leader_at_its_speed_and_time_gap(straight_env):
    e = straight_env.unwrapped
    e.place_scene(
        ego={"x": 100.0, "y": LANE1_Y, "u": 12.0},
        vehicles=[{"x": 160.0, "lane": 1, "speed": 8.0}],
        v_ref=14.0,
    )
    driver = IDMDriver(straight_env)
    trace = _run(straight_env, driver, 400)
    x, u, *_ = trace[-1]
    lead_x = e.traffic.main[0, 0]
    gap = lead_x - 2.4 - (x + 2.4)
    assert u == pytest.approx(8.0, abs=0.3)
    assert gap > driver.standstill + 8.0 * driver.time_gap * 0.9


def test_keeps_the_lane_centre_from_an_offset(straight_env):
    e = straight_env.unwrapped
    e.place_scene(ego={"x": 100.0, "y": LANE1_Y + 0.6, "u": 10.0, "phi": 0.02}, v_ref=10.0)
    driver = IDMDriver(straight_env)
    trace = _run(straight_env, driver, 100)
    e_y = np.array([info["e_y"] for *_, info in trace])
    assert driver.lane == 1
    assert np.abs(e_y).max() < 0.7 and np.abs(e_y[-30:]).max() < 0.05
    assert not any(info["out_of_area"] for *_, info in trace)


def test_yields_to_a_committed_crossing_vehicle():
    env = gym.make("multilane-v0", config={"junctions": 1, "reference_redraw_rate": 0.0})
    env.reset(seed=3)
    e = env.unwrapped
    jn = e.geometry.junctions[0]
    lane, lane_c = 1, 4  # a crossing vehicle from the far side, just over its stop line, standing
    s0 = float(jn.s_stop[lane_c]) + 1.2 - 2.4
    x0 = float(jn.lane_conflict_lo[lane]) - 60.0
    e.place_scene(
        ego={"x": x0, "y": e.geometry.lane_centre(lane), "u": 8.0},
        crossing=[{"junction": 0, "lane": lane_c, "s": s0, "speed": 0.0, "v_des": 8.0}],
        v_ref=12.0,
    )
    driver = IDMDriver(env)
    trace = _run(env, driver, 400)
    assert not any(info["crashed"] for *_, info in trace)
    reasons = [r for *_, r, _ in trace]
    assert "yield j0" in reasons
    # the ego was behind its stop position while the crossing vehicle crossed, then drove through
    k = reasons.index("yield j0")
    assert trace[k][0] + 2.4 < float(jn.lane_conflict_lo[lane])
    assert e.traffic.cross[CS].max() > float(jn.s_exit[lane_c]) and trace[-1][0] > jn.box_hi
    env.close()


def test_evaluate_cli_runs_the_scripted_driver(tmp_path):
    """``evaluate --scripted idm`` writes the same metrics.json as for a model, serially and on a pool."""
    import json

    from sb3_dsach.envs import make_scripted_driver as exported
    from sb3_dsach.workflow.evaluation.command import main

    assert exported is make_scripted_driver
    out = tmp_path / "idm"
    assert main(["--scripted", "idm", "--episodes", "2", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["episodes"] == 2 and metrics["collision_rate"] == 0.0
    assert metrics["algo"] == "scripted-idm" and metrics["model"] == "scripted:idm"
    assert metrics["reference_selection"] is False  # a scripted driver has no critics to rank lanes with
    pooled = tmp_path / "pool"
    assert main(["--scripted", "idm", "--episodes", "2", "--n-envs", "2", "--out", str(pooled), "--no-progress"]) == 0
    again = json.loads((pooled / "metrics.json").read_text())
    assert again["arrival_rate"] == metrics["arrival_rate"] and again["km_driven"] == metrics["km_driven"]


def test_evaluate_cli_rejects_a_bad_scripted_name(tmp_path, capsys):
    from sb3_dsach.workflow.cli import main

    assert main(["evaluate", "--scripted", "idn", "--episodes", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "idn" in err and len(err.strip().splitlines()) == 1


def test_evaluate_cli_rejects_a_model_beside_scripted(tmp_path, capsys):
    from sb3_dsach.workflow.evaluation.command import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--scripted", "idm", "--pretrained", "--episodes", "1", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "exactly one" in capsys.readouterr().err
