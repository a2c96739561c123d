"""The analysis scripts of docs/results/scripts: their maths on hand-made numbers and on a real model."""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_dsach import DSACH

SCRIPTS = Path(__file__).resolve().parent.parent / "docs" / "results" / "scripts"


def _load(name: str):
    if str(SCRIPTS) not in sys.path:  # the scripts import their siblings, as when run from their folder
        sys.path.insert(0, str(SCRIPTS))
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def model() -> DSACH:
    """An untrained DSACH with small networks; the tests only read its critics and policy."""
    return DSACH("MlpPolicy", "multilane-v0", policy_kwargs={"net_arch": [16, 16]}, buffer_size=100, seed=0)


def test_precrash_summary_reads_preferences_and_gradients():
    pc = _load("precrash_critics")
    grid = pc.GRID
    # reward rises with a0 (prefers +1), cost rises with a0 (prefers -1); the policy holds a0 = 0
    s = {
        "a0": np.zeros(2),
        "q_r": np.stack([grid, grid]),
        "d_r": np.array([1.0, 1.0]),
        "q_c": np.stack([0.1 * grid, 0.1 * grid]) + 1.0,
        "d_c": np.array([0.1, -0.1]),
    }
    row = pc.summarise(s)
    assert row["reward_prefers_a0_mean"] == 1.0 and row["reward_says_brake"] == 0.0
    assert row["cost_prefers_a0_mean"] == -1.0
    assert row["cost_says_brake"] == 0.5  # the second state's gradient points the other way
    assert row["Qc_spread_mean"] == pytest.approx(0.2) and row["Qr_spread_mean"] == pytest.approx(2.0)
    assert "Qc_over_budget" not in row  # no budget given
    # Q_c at the policy's a0 (grid value 0: 1.0) against a budget: over in both, then in neither
    assert pc.summarise(s, threshold=0.95)["Qc_over_budget"] == 1.0
    assert pc.summarise(s, threshold=1.05)["Qc_over_budget"] == 0.0
    s["a0"] = np.array([1.0, -1.0])  # Q_c 1.1 and 0.9 at the policies' own a0
    assert pc.summarise(s, threshold=1.0)["Qc_over_budget"] == 0.5


def test_precrash_step_rows_list_each_step_before_the_crash():
    pc = _load("precrash_critics")
    grid = pc.GRID
    s = {
        "a0": np.array([0.5, -0.5]),
        "q_r": np.stack([grid, -grid]),
        "d_r": np.array([1.0, -1.0]),
        "q_c": np.stack([1.0 + 0.1 * grid, 0.2 - 0.1 * grid]),
        "d_c": np.array([0.1, -0.1]),
    }
    rows = pc.step_rows(s, [{"speed": 7.0}, {"speed": 6.5}], threshold=0.5)
    assert [r["ttc"] for r in rows] == [2, 1]  # oldest first, steps to the crash
    assert rows[0]["Qr_prefers"] == 1.0 and rows[1]["Qr_prefers"] == -1.0
    assert rows[0]["Qc_prefers"] == -1.0 and rows[1]["Qc_prefers"] == 1.0
    assert rows[0]["Qc"] == pytest.approx(1.05) and rows[0]["over_budget"] is True  # a0 0.5: grid 0.5
    assert rows[1]["Qc"] == pytest.approx(0.25) and rows[1]["over_budget"] is False
    assert rows[1]["speed"] == 6.5 and rows[0]["Qc_spread"] == pytest.approx(0.2)
    assert "over_budget" not in pc.step_rows(s, [{"speed": 7.0}, {"speed": 6.5}], threshold=None)[0]


def test_preexit_summary_reads_budget_and_steering():
    pe = _load("preexit_critics")
    s = {
        "q_c": np.array([1.0, 3.0, 0.5, 2.5]),
        # reward steering rows (+ wants more a1) and cost steering rows (- wants more a1)
        "d_r1": np.array([2.0, 2.0, -1.0, 1.0]),
        "d_c1": np.array([-0.1, 0.1, 0.2, -0.3]),
        "steer_share_r": np.array([0.9, 0.5, 0.1, 1.0]),
        "steer_share_c": np.array([0.2, 0.4, 0.6, 0.8]),
        "a1": np.array([0.1, 0.0, -0.1, 0.2]),
    }
    row = pe.summarise(s, threshold=2.0)
    assert row["states"] == 4 and row["over_budget_share"] == 0.5
    assert row["median_q_c_over_threshold"] == pytest.approx(0.875)  # median 1.75 / 2
    assert row["steer_agree_share"] == 0.75  # states 0, 2, 3 steer the same way; state 1 not
    assert row["reward_steer_sign_mean"] == pytest.approx(0.5)
    assert row["mean_policy_a1"] == pytest.approx(0.05)
    assert row["median_abs_dQr_da1"] == pytest.approx(1.5)
    assert row["median_abs_dQc_da1"] == pytest.approx(0.15)


def test_preexit_score_matches_the_critics(model):
    pe = _load("preexit_critics")
    obs = np.random.default_rng(1).normal(size=(3, model.observation_space.shape[0])).astype(np.float32)
    actions = np.array([[0.2, 0.1], [-0.4, 0.0], [0.9, -0.3]], dtype=np.float32)
    s = pe.score(model, obs, actions)
    o, a = th.as_tensor(obs), th.as_tensor(actions)
    eps = 1e-3
    up, down = a.clone(), a.clone()
    up[:, 1] += eps
    down[:, 1] -= eps
    with th.no_grad():
        np.testing.assert_allclose(s["q_c"], model.policy.cost_value(o, a).numpy(), rtol=1e-5)
        fd_c = (model.policy.cost_value(o, up) - model.policy.cost_value(o, down)).numpy() / (2 * eps)
        fd_r = (model.policy.reward_value(o, up) - model.policy.reward_value(o, down)).numpy() / (2 * eps)
    np.testing.assert_allclose(s["d_c1"], fd_c, rtol=0.05, atol=1e-4)
    np.testing.assert_allclose(s["d_r1"], fd_r, rtol=0.05, atol=1e-4)
    assert np.all((s["steer_share_r"] >= 0) & (s["steer_share_r"] <= 1))
    np.testing.assert_array_equal(s["a1"], actions[:, 1])


def test_precrash_score_matches_the_critics(model):
    pc = _load("precrash_critics")
    obs = np.random.default_rng(0).normal(size=(3, model.observation_space.shape[0])).astype(np.float32)
    actions = np.array([[0.2, 0.1], [-0.4, 0.0], [0.9, -0.3]], dtype=np.float32)
    s = pc.score(model, obs, actions)
    assert s["q_r"].shape == (3, len(pc.GRID)) and s["q_c"].shape == (3, len(pc.GRID))
    policy = model.policy
    o = th.as_tensor(obs)
    a = th.as_tensor(actions).clone()
    a[:, 0] = float(pc.GRID[1])
    with th.no_grad():
        np.testing.assert_allclose(s["q_r"][:, 1], policy.reward_value(o, a).numpy(), rtol=1e-5)
        np.testing.assert_allclose(s["q_c"][:, 1], policy.cost_value(o, a).numpy(), rtol=1e-5)
        # the action gradient against a central difference
        eps = 1e-3
        up, down = th.as_tensor(actions).clone(), th.as_tensor(actions).clone()
        up[:, 0] += eps
        down[:, 0] -= eps
        fd = (policy.cost_value(o, up) - policy.cost_value(o, down)).numpy() / (2 * eps)
    np.testing.assert_allclose(s["d_c"], fd, rtol=0.05, atol=1e-4)


def test_relabel_safe_gap_script_copies_a_checkpoint_with_the_term_added(tmp_path, monkeypatch):
    from sb3_dsach.envs.multilane import MultiLaneEnv
    from sb3_dsach.envs.relabel import safe_gap_cost_from_observations
    from sb3_dsach.workflow.checkpoint import load_checkpoint, save_checkpoint, verify_checkpoint

    model = DSACH(
        "MlpPolicy",
        "multilane-v0",
        learning_starts=1000,  # no gradient step: only the buffer matters here
        buffer_size=300,
        policy_kwargs={"net_arch": [8]},
        seed=0,
        device="cpu",
    )
    model.learn(200)
    source = save_checkpoint(model, tmp_path / "run")
    monkeypatch.setattr(
        "sys.argv", ["relabel_safe_gap.py", str(source.manifest_path), str(tmp_path / "out"), "--rho-sg", "5"]
    )
    _load("relabel_safe_gap").main()
    copy = verify_checkpoint(tmp_path / "out" / source.manifest_path.name)
    assert copy.extra["relabelled"]["rho_sg"] == 5.0
    before = model.replay_buffer
    after = load_checkpoint(copy, DSACH, device="cpu").replay_buffer
    config = MultiLaneEnv.default_config()
    config["cost_weights"]["rho_sg"] = 5.0
    added = safe_gap_cost_from_observations(before.next_observations[:200, 0], config)
    assert (added > 0).mean() > 0.05  # the random driver of 200 steps did tailgate: the test can fail
    np.testing.assert_allclose(after.costs[:200, 0], before.costs[:200, 0] + added, atol=1e-5)
    np.testing.assert_array_equal(after.observations[:200], before.observations[:200])


def test_bin_diagnostics_means_per_bin_and_skips_empty_cells():
    bd = _load("bin_diagnostics")
    rows = [
        {"time/total_timesteps": "100", "train/q_cost": "1.0", "train/q_reward": ""},
        {"time/total_timesteps": "199", "train/q_cost": "3.0", "train/q_reward": "10"},
        {"time/total_timesteps": "200", "train/q_cost": "", "train/q_reward": "4"},
        {"time/total_timesteps": "", "train/q_cost": "9.0"},  # a row without a step count is dropped
    ]
    table = bd.bin_means(rows, 100, keys=["train/q_cost", "train/q_reward"])
    assert [r["bin"] for r in table] == [100.0, 200.0]
    assert table[0]["train/q_cost"] == 2.0 and table[0]["train/q_reward"] == 10.0
    assert np.isnan(table[1]["train/q_cost"]) and table[1]["train/q_reward"] == 4.0
    with pytest.raises(ValueError, match="--bin must be > 0, got 0"):
        bd.bin_means(rows, 0)


def test_eval_model_refuses_an_unknown_stage_before_it_runs_anything(tmp_path):
    import subprocess

    out = tmp_path / "never"
    result = subprocess.run(
        ["bash", str(SCRIPTS / "eval_model.sh"), "model.zip", str(out), "validation"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert "stage must be all, val or heldout, got 'validation'" in result.stderr
    assert not out.exists()


class _CountingCostEnv(gym.Env):
    """A stand-in env whose step ``k`` reports ``c_safe_gap = k``."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,))
        self.k = 0

    def reset(self, *, seed=None, options=None):
        self.k = 0
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        self.k += 1
        return np.zeros(1, dtype=np.float32), 0.0, False, False, {"cost_terms": {"c_safe_gap": float(self.k)}}


def test_cost_term_trace_keeps_the_last_values_of_a_cost_term():
    trace = _load("cost_trace")
    base = _CountingCostEnv()
    traced = trace.CostTermTrace(base, "c_safe_gap", window=3)
    traced.reset(seed=0)
    for _ in range(5):
        traced.step(np.zeros(1, dtype=np.float32))
    assert list(traced.values) == [3.0, 4.0, 5.0]
    assert list(trace.CostTermTrace(base, "c_safe_gap").values) == []
    unbounded = trace.CostTermTrace(base, "c_safe_gap")
    for _ in range(4):
        unbounded.step(np.zeros(1, dtype=np.float32))
    assert list(unbounded.values) == [6.0, 7.0, 8.0, 9.0]
    with pytest.raises(KeyError, match="no 'c_nothing'"):
        trace.CostTermTrace(base, "c_nothing").step(np.zeros(1, dtype=np.float32))
    with pytest.raises(ValueError, match="window must be >= 1"):
        trace.CostTermTrace(base, "c_safe_gap", window=0)


def test_precrash_braking_reads_the_window_before_each_crash():
    import pandas as pd

    pb = _load("precrash_braking")
    # episode 0 crashes at step 5 after braking to -1.5; episode 1 at step 4 without braking
    steps = pd.DataFrame({
        "episode": [0] * 5 + [1] * 4,
        "step": [1, 2, 3, 4, 5, 1, 2, 3, 4],
        "speed": [9.0, 8.0, 7.0, 6.0, 5.0, 4.0, 4.0, 4.0, 4.0],
        "a_x": [0.0, -1.0, -1.5, -1.5, -1.5, 0.2, 0.2, 0.2, 0.2],
        "crashed": [False] * 4 + [True] + [False] * 3 + [True],
    })  # fmt: skip
    s = pb.precrash_braking(steps, window=3)  # the 2 steps before each crash
    assert s["crashes"] == 2
    assert s["speed_at_crash_median"] == pytest.approx(4.5)
    assert s["min_a_x_before_median"] == pytest.approx((-1.5 + 0.2) / 2)
    assert s["share_full_braking_before"] == 0.5
    assert s["top_speed_before_median"] == pytest.approx((7.0 + 4.0) / 2)


def test_precrash_braking_without_a_file_prints_its_usage(monkeypatch):
    pb = _load("precrash_braking")
    monkeypatch.setattr("sys.argv", ["precrash_braking.py"])
    with pytest.raises(SystemExit, match="usage: precrash_braking.py STEPS.csv"):
        pb.main()


def test_cost_value_quantiles_budget_table():
    cq = _load("cost_value_quantiles")
    q = np.arange(1, 101) / 100.0  # 0.01 ... 1.00
    table = cq.budget_table(q, [0.1, 0.5, 1.0])
    assert table["states"] == 100
    assert table["over_budget"] == {"0.1": 0.9, "0.5": 0.5, "1": 0.0}
    assert table["quantiles"]["0.5"] == pytest.approx(0.505)
    with pytest.raises(ValueError, match="none"):
        cq.budget_table(np.array([]), [0.1])


def test_recorded_episodes_keep_what_the_policy_saw_and_chose(model):
    from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, make_env

    pt = _load("policy_trace")
    env = make_env("multilane-v0", evaluation_config(overrides={"duration": 3.0}))
    episodes = list(pt.recorded_episodes(model, env, [11_000_000, 11_000_001]))
    assert len(episodes) == 2
    for records, pairs in episodes:
        assert len(pairs) == len(records) > 0  # one (obs, action) per step, not carried over
        obs, action = pairs[0]
        assert obs.dtype == np.float32 and obs.shape == model.observation_space.shape
        np.testing.assert_allclose(action, model.predict(obs, deterministic=True)[0], rtol=1e-6)


def test_cost_value_quantiles_refuses_a_model_without_cost_critic(tmp_path, monkeypatch):
    from sb3_dsach import DSAC

    cq = _load("cost_value_quantiles")
    path = tmp_path / "dsac.zip"
    DSAC("MlpPolicy", "multilane-v0", policy_kwargs={"net_arch": [8]}, buffer_size=10, seed=0).save(path)
    monkeypatch.setattr("sys.argv", ["cost_value_quantiles.py", str(path)])
    with pytest.raises(SystemExit, match="dsac.zip has no cost critic"):
        cq.main()


def test_shield_table_counts_the_first_routes_and_tests_the_split():
    table = _load("shield_table")
    per_episode = [
        {"episode": 2, "outcome": "collision", "distance_m": 5000.0},
        {"episode": 0, "outcome": "arrival", "distance_m": 12000.0},
        {"episode": 1, "outcome": "collision", "distance_m": 3000.0},
    ]
    assert table.first_routes({"per_episode": per_episode}, n=2) == (1, 15.0)
    assert table.first_routes({"episodes": 2, "collision_rate": 0.5, "km_driven": 20.0}, n=2) == (1, 20.0)
    with pytest.raises(ValueError, match="only 3 long-route episodes, need 4"):
        table.first_routes({"per_episode": per_episode}, n=4)
    assert table.binomial_tail(0, 3, 0.5) == pytest.approx(0.125)
    assert table.binomial_tail(3, 3, 0.3) == pytest.approx(1.0)
    assert table.long_cell((5, 200.0)) == "5 in 200 km (25)" and table.long_cell(None) == "-"


def test_first_routes_counts_the_first_n_routes(tmp_path):
    fr = _load("first_routes")
    rows = [
        {"episode": 0, "outcome": "collision", "distance_m": 2000.0},
        {"episode": 1, "outcome": "arrival", "distance_m": 12000.0},
        {"episode": 2, "outcome": "out_of_area", "distance_m": 6000.0},
        {"episode": 3, "outcome": "collision", "distance_m": 1000.0},  # past n = 3: not counted
    ]
    path = tmp_path / "metrics.json"
    path.write_text(json.dumps({"per_episode": rows}))
    s = fr.first_routes(path, 3)
    assert (s["collisions"], s["out_of_area"]) == (1, 1)
    assert s["km"] == pytest.approx(20.0)
    assert s["per_1000km"] == pytest.approx(50.0)
    with pytest.raises(SystemExit, match="has 4 routes, fewer than 5"):
        fr.first_routes(path, 5)
    with pytest.raises(SystemExit, match="usage: first_routes.py N"):
        fr.main(["zero", str(path)])


def test_conflict_sensitivity_zero_change_for_a_widened_start_and_refuses_93_floats(tmp_path, monkeypatch, capsys):
    from sb3_dsach.workflow.models import warm_start

    cs = _load("conflict_sensitivity")
    small = dict(policy_kwargs={"net_arch": [16, 16]}, buffer_size=100, seed=0)
    DSACH("MlpPolicy", "multilane-v0", **small).save(tmp_path / "plain.zip")
    monkeypatch.setattr("sys.argv", ["conflict_sensitivity.py", str(tmp_path / "plain.zip")])
    with pytest.raises(SystemExit, match="plain.zip' reads 93 floats: no conflict block"):
        cs.main()
    wide = DSACH("MlpPolicy", gym.make("multilane-v0", config={"conflict_observation": True}), **small)
    warm_start(wide, tmp_path / "plain.zip")  # zero weights on the block: the action cannot depend on it
    wide.save(tmp_path / "wide.zip")
    monkeypatch.setattr(
        "sys.argv", ["conflict_sensitivity.py", str(tmp_path / "wide.zip"), "--episodes", "1", "--max-steps", "150"]
    )
    cs.main()
    out = json.loads(capsys.readouterr().out)
    assert 1 <= out["steps"] <= 150 and out["first_layer_column_norm"]["new"] == [0.0] * 5
    assert out["mean_abs_change_a0"]["no_area"] == 0.0
    assert out["mean_abs_change_a0"]["area_in_reach"] in (0.0, None)


def test_label_generalization_labels_the_models_states_and_fits_them(model, tmp_path, monkeypatch, capsys):
    lg = _load("label_generalization")
    data = lg.label_states(model, episodes=5, seed_base=30_000_000, max_steps=20)
    n = len(data["obs"])
    assert data["obs"].shape == (n, 93) and data["action"].shape == (n, 2) and n <= 100
    assert np.all(np.abs(data["action"]) <= 1.0) and set(np.unique(data["episode"])) <= set(range(5))
    # the driver's a0 is the increment to its desired acceleration: gain 1 of relabel's formula
    a0 = np.clip((data["desired"] - data["a_x"]) / lg.DELTA_AX_MAX, -1.0, 1.0)
    np.testing.assert_allclose(a0, data["action"][:, 0], atol=1e-5)
    soft = lg.relabel(data, 4.0)
    inside, s0 = np.abs(a0) < 1.0, soft["action"][:, 0]
    np.testing.assert_allclose(s0[inside], a0[inside] / 4.0, atol=1e-5)  # a quarter of the driver's step
    assert np.all(np.abs(s0[~inside]) >= 0.25 - 1e-6) and np.all(np.sign(s0[~inside]) == np.sign(a0[~inside]))
    np.testing.assert_array_equal(soft["action"][:, 1], data["action"][:, 1])
    with pytest.raises(ValueError, match="gain must be a finite number >= 1, got 0.5"):
        lg.relabel(data, 0.5)
    trains, test = lg.split(data)
    assert np.all(test["episode"] % 5 == 0) and np.all(trains["all"]["episode"] % 5 != 0)
    assert set(np.unique(trains["quarter"]["episode"])) == {1}  # a quarter of episodes 1-4
    # the test set as the train set: cloning must lower its error (a learnable target)
    rows = lg.fit(model.policy.actor, test, test, steps=300)
    assert [r["step"] for r in rows] == [0, 300]
    assert rows[-1]["test"]["a0"] < 0.5 * rows[0]["test"]["a0"]
    after = lg.test_errors(model.policy.actor, th.as_tensor(test["obs"]), th.as_tensor(test["action"]), test["braking"])
    assert after == rows[0]["test"]  # the fit trained a copy: the model's own actor is unchanged
    model.save(tmp_path / "m.zip")
    monkeypatch.setattr("sys.argv", ["label_generalization.py", str(tmp_path / "m.zip"), "--episodes", "4"])
    with pytest.raises(SystemExit, match="--episodes must be >= 5"):
        lg.main()
    np.savez(tmp_path / "labels.npz", **data)
    argv = [str(tmp_path / "m.zip"), "--fit-steps", "2", "--labels", str(tmp_path / "labels.npz"), "--out", str(tmp_path / "o.json")]
    monkeypatch.setattr("sys.argv", ["label_generalization.py", *argv])
    lg.main()
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert lines[0]["pairs"] == n and lines[0]["labelled_in_s"] >= 0 and lines[0]["gain"] == 1.0
    assert all(r["test"]["r2_a0"] is None or r["test"]["r2_a0"] <= 1.0 for r in lines[1:])
    np.savez(tmp_path / "old.npz", **{k: data[k] for k in ("obs", "action", "braking", "episode")})
    monkeypatch.setattr("sys.argv", ["label_generalization.py", str(tmp_path / "m.zip"), "--gain", "4", "--labels", str(tmp_path / "old.npz")])
    with pytest.raises(SystemExit, match="--gain 4.0 needs labels with the desired acceleration"):
        lg.main()
    assert json.load(open(tmp_path / "o.json"))["fits"]["all"]["train_pairs"] == len(trains["all"]["obs"])


def test_route_crashes_counts_routes_and_sets_aside_the_common_ones(tmp_path, capsys):
    rc = _load("route_crashes")

    def metrics(outcomes):
        rows = [{"seed": 100 + i, "outcome": o, "distance_m": 1000.0 if o == "collision" else 12000.0} for i, o in enumerate(outcomes)]
        return {"per_episode": rows}

    a = metrics(["collision", "arrival", "collision"])
    b = metrics(["collision", "arrival", "arrival"])
    counts = rc.route_counts({"a": a, "b": b})
    assert counts == {100: 2, 102: 1}
    assert rc.without(a, {100}) == (1, pytest.approx(13.0))
    paths = []
    for name, m in (("a", a), ("b", b)):
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps(m))
    rc.main([str(p) for p in paths])
    out = capsys.readouterr().out
    assert "set aside (a collision in >= 100% of them): [100]" in out
    assert "a.json: 2 in 14 km; without those routes 1 in 13 km" in out
    c = metrics(["arrival", "arrival"])
    with pytest.raises(SystemExit, match="seeds differ"):
        rc.route_counts({"a": a, "c": c})
    with pytest.raises(SystemExit, match="--min-share must be in"):
        rc.main(["--min-share", "0", str(paths[0])])


def test_driver_observability_reproduces_the_driver_behind_a_leader_from_the_observation(tmp_path, monkeypatch, capsys):
    from sb3_dsach.envs.scripted import IDMDriver, make_scripted_driver

    do = _load("driver_observability")
    env = gym.make("multilane-v0", config={"junctions": 0, "conflict_observation": True}).unwrapped
    env.reset(seed=0)
    driver = make_scripted_driver("idm", env, follow_reference=True)
    lane1 = -1.5 * env.config["lane_width"]
    obs, desired = [], []
    for gap, speed in ((12.0, 6.0), (25.0, 9.0), (60.0, 10.0), (200.0, 10.0)):  # the last: free road
        o, _ = env.place_scene(ego={"x": 100.0, "y": lane1, "u": 10.0}, vehicles=[{"x": 100.0 + gap, "lane": 1, "speed": speed}], v_ref=10.0)
        driver.reset()
        driver()
        obs.append(o)
        desired.append(float(driver.last["acceleration"]))
    f = do.observed(np.asarray(obs))
    assert f["u"] == pytest.approx(10.0, abs=1e-4) and f["v_ref"] == pytest.approx(10.0, abs=1e-3)
    rules = do.rules_from_observation(f, IDMDriver(None, follow_reference=True), env.config["ego_length"], env.config["lane_width"])
    for name in ("follow", "crossing", "yield"):  # no crossing vehicle, no junction: the same rule
        np.testing.assert_allclose(rules[name], desired, atol=1e-3)
    assert desired[0] <= -1.4 and desired[-1] == pytest.approx(0.0, abs=1e-6)  # brakes hard; cruises at v_ref
    res = do.breakdown(np.asarray(desired), rules, f, 0.5, env.config["lane_width"])
    assert res["follow"]["braking_reproduced"] == 1.0 and res["not_reproduced"]["share_of_braking"] == 0.0
    with pytest.raises(ValueError, match="no state where the driver brakes by 5.0 m/s"):
        do.breakdown(np.asarray(desired), rules, f, 5.0, env.config["lane_width"])
    np.savez(tmp_path / "l.npz", obs=np.asarray(obs), desired=np.asarray(desired))
    monkeypatch.setattr("sys.argv", ["driver_observability.py", str(tmp_path / "l.npz"), "--out", str(tmp_path / "o.json")])
    do.main()
    out = json.load(open(tmp_path / "o.json"))
    assert json.loads(capsys.readouterr().out)["states"] == 4 == out["states"]
    assert out["not_reproduced"]["reference_band_reproduces"] == 0.0 and out["either_band"]["braking_reproduced"] == 1.0
    np.savez(tmp_path / "old.npz", obs=np.asarray(obs))
    monkeypatch.setattr("sys.argv", ["driver_observability.py", str(tmp_path / "old.npz")])
    with pytest.raises(SystemExit, match="has no 'desired'"):
        do.main()
    monkeypatch.setattr("sys.argv", ["driver_observability.py", str(tmp_path / "l.npz"), "--brake", "0"])
    with pytest.raises(SystemExit, match="--brake must be a finite number > 0, got 0.0"):
        do.main()


def test_yield_trace_summarises_the_charge_before_a_collision(model, monkeypatch):
    yt = _load("yield_trace")
    rows = [{"step": k + 1, "speed": 7.0, "c_yield": 30.0 if 3 <= k + 1 <= 7 else 0.0, "a_x": -0.1 * k, "event": "normal"} for k in range(10)]
    rows[-1]["event"] = "collision"
    res = yt.summary(rows, last=8)
    assert res == {
        "end": "collision", "steps": 10, "c_yield_per_step": 15.0, "share_charged": 0.5,
        "charged_from_s_before": 0.7, "charged_until_s_before": 0.3, "min_a_x_in_window": -0.9,
    }  # fmt: skip
    rows[-1]["event"] = "normal"
    assert "charged_from_s_before" not in yt.summary(rows, last=8)
    monkeypatch.setattr("sys.argv", ["yield_trace.py", "m.zip", "11000000", "--rho-yd", "nan"])
    with pytest.raises(SystemExit, match="--rho-yd must be a finite number > 0, got nan"):
        yt.main()
    monkeypatch.setattr("sys.argv", ["yield_trace.py", "m.zip", "11000000", "--s-yd", "-1"])
    with pytest.raises(SystemExit, match="--s-yd must be a finite number >= 0, got -1.0"):
        yt.main()
    traced = yt.trace(model, 11_000_000, long_route=False, rho_yd=30.0)
    assert traced and all(r["c_yield"] >= 0.0 for r in traced) and traced[-1]["step"] == len(traced)


def test_the_min_longitudinal_ensemble_brakes_where_any_member_brakes(model):
    en = _load("ensemble_eval")
    first, second = np.array([[0.4, 0.1], [-0.2, 0.3]]), np.array([[-0.5, 0.9], [0.6, -0.9]])
    np.testing.assert_allclose(en.min_longitudinal([first, second]), [[-0.5, 0.1], [-0.2, 0.3]])
    np.testing.assert_allclose(en.min_longitudinal([np.array([0.3, -0.1])]), [0.3, -0.1])
    with pytest.raises(ValueError, match="at least one model"):
        en.MinLongitudinalEnsemble([])
    # with one real model it is the model; its other attributes are the first member's
    ensemble = en.MinLongitudinalEnsemble([model, model])
    obs = model.observation_space.sample()
    np.testing.assert_allclose(ensemble.predict(obs)[0], model.predict(obs, deterministic=True)[0])
    assert ensemble.policy is model.policy


def test_full_budget_table_rows_from_metrics_files_and_dashes_for_missing_ones(tmp_path):
    fb = _load("full_budget_table")
    short = {
        "arrival_rate": 0.9, "collisions": 3, "timeout_rate": 0.04, "collisions_per_1000km": 157.9,
        "mean_speed": 9.04, "mean_cost_per_step": 0.2, "episodes": 50,
    }  # fmt: skip
    long = {"arrival_rate": 0.5, "collisions": 25, "km_driven": 400.4, "collisions_per_1000km": 62.44}
    (tmp_path / "s.json").write_text(json.dumps(short))
    (tmp_path / "l.json").write_text(json.dumps(long))
    runs = [
        ("A", 0, "4e6", tmp_path / "s.json", tmp_path / "l.json"),
        ("B", 1, "3.6e6", tmp_path / "absent.json", None),
        ("A", 1, "4e6", tmp_path / "s.json", None, "second run"),  # a seed trained twice: the note names the run
    ]  # fmt: skip
    lines = fb.table(runs=runs, references=[]).splitlines()
    assert lines[0].startswith("| arm | seed | env steps |") and lines[1].count("|---") == 11
    assert lines[2] == "| A | 0 | 4e6 | 0.90 | 3 | 0.04 | 158 | 9.0 | 0.200 | 0.50 | 25 in 400 (62.4) |"
    assert lines[3] == "| B | 1 | 3.6e6 | - | - | - | - | - | - | - | - |"
    assert lines[4] == "| A | 1 (second run) | 4e6 | 0.90 | 3 | 0.04 | 158 | 9.0 | 0.200 | - | - |"
    assert fb.pooled(runs)["A"]["seeds"] == [(0, "4e6"), (1, "4e6")]  # the note does not split the seed
    assert all(line.count("|") == 12 for line in lines)
    # a policy that stands still: km below 10 with one decimal, not "0 in 0"
    assert fb.row("C", 0, "4e6", None, {**long, "collisions": 0, "km_driven": 0.451, "collisions_per_1000km": 0.0}).endswith(
        "| 0 in 0.5 (0.0) |"
    )


def test_full_budget_tests_match_fisher_and_the_binomial_and_refuse_zero_km():
    fb = _load("full_budget_table")
    # scipy.stats.fisher_exact([[4, 46], [13, 37]], alternative="less") = 0.015506...
    assert fb.fisher_fewer(4, 50, 13, 50) == pytest.approx(0.0155064, rel=1e-4)
    assert fb.fisher_fewer(0, 10, 3, 10) == pytest.approx(0.1052632, rel=1e-4)
    assert fb.fisher_fewer(13, 50, 4, 50) > 0.99  # the other direction is not "fewer"
    # scipy.stats.binomtest(2, 12, 1 / 3, alternative="less") = 0.181...
    assert fb.rate_fewer(2, 100.0, 10, 200.0) == pytest.approx(0.1811, abs=1e-3)
    assert fb.rate_fewer(0, 50.0, 0, 50.0) == 1.0
    with pytest.raises(ValueError, match="exposures must be positive, got 0.0"):
        fb.rate_fewer(0, 0.0, 3, 10.0)


def test_full_budget_pooled_table_sums_seeds_at_the_budget_and_tests_against_the_chosen_arm(tmp_path):
    fb = _load("full_budget_table")

    def metrics(name, collisions, arrival, km=None):
        d = {"arrival_rate": arrival, "collisions": collisions, "episodes": 50}
        if km is not None:
            d = {"arrival_rate": arrival, "collisions": collisions, "km_driven": km}
        (tmp_path / name).write_text(json.dumps(d))
        return tmp_path / name

    runs = [
        ("C", 0, "4e6", metrics("c0.json", 2, 0.9), metrics("c0l.json", 10, None, 200.0)),
        ("C", 1, "4e6", metrics("c1.json", 1, 0.96), metrics("c1l.json", 5, None, 300.0)),
        ("B", 0, "4e6", metrics("b0.json", 10, 0.7), metrics("b0l.json", 40, None, 100.0)),
        ("B", 1, "3.6e6", metrics("b1.json", 0, 0.0), None),  # below the budget: left out at 4e6
        ("B", 2, "4e6", metrics("b2.json", 8, 0.8), None),  # no long route: the pooled long route is "-"
        ("B", 2, "3.6e6", metrics("b2e.json", 1, 0.1), None),  # an earlier model of seed 2: never pooled
    ]
    arms = fb.pooled(runs)
    assert arms["C"]["seeds"] == [(0, "4e6"), (1, "4e6")] and arms["C"]["n"] == 100 and arms["C"]["collisions"] == 3
    assert arms["C"]["arrivals"] == 93 and arms["C"]["long"] == (15, 500.0)
    assert arms["B"]["seeds"] == [(0, "4e6"), (2, "4e6")] and arms["B"]["collisions"] == 18 and arms["B"]["long"] is None
    lines = fb.pooled_table(runs, chosen="C").splitlines()
    assert lines[1].count("|---") == 6 and all(line.count("|") == 7 for line in lines)
    assert lines[2] == "| C | 0 (4e6), 1 (4e6) | 0.93 | 3 of 100 | 15 in 500 (30.0) | (the chosen arm) |"
    p = fb.fisher_fewer(3, 100, 18, 100)
    assert lines[3] == f"| B | 0 (4e6), 2 (4e6) | 0.75 | 18 of 100 | - | {p:.2g}; - |" and p < 0.001
    # from 3.6e6 on, seed 1 joins at its 3.6e6 model and seed 2 stays at its last (4e6) one
    arms = fb.pooled(runs, min_steps=3.6e6)
    assert sorted(arms["B"]["seeds"]) == [(0, "4e6"), (1, "3.6e6"), (2, "4e6")] and arms["B"]["collisions"] == 18
    assert arms["B"]["n"] == 150 and arms["B"]["arrivals"] == 75


def test_full_budget_500_table_rows_per_model_and_pools_only_arms_with_two_seeds(tmp_path):
    fb = _load("full_budget_table")

    def metrics(name, collisions, arrival, timeout, speed=6.0):
        d = {"episodes": 500, "collisions": collisions, "arrival_rate": arrival, "timeout_rate": timeout, "mean_speed": speed}
        (tmp_path / name).write_text(json.dumps(d))
        return tmp_path / name

    runs = [
        ("X", 0, "4e6", metrics("x0.json", 5, 0.288, 0.702, 5.86)),
        ("X", 1, "4e6", metrics("x1.json", 9, 0.368, 0.614)),
        ("Y", 1, "4e6", metrics("y1.json", 11, 0.006, 0.968)),  # one seed: no pooled row
        ("C", 0, "4e6", metrics("c0.json", 1, 0.98, 0.0)),
        ("C", 1, "4e6", metrics("c1.json", 2, 0.96, 0.02)),
        ("Z", 0, "4e6", tmp_path / "absent.json"),  # not scored (yet): left out
    ]
    lines = fb.table500(runs, chosen="C").splitlines()
    assert lines[1].count("|---") == 8 and all(line.count("|") == 9 for line in lines)
    assert lines[2] == "| X | 0 (4e6) | 500 | 0.288 | 5 | 0.702 | 5.9 | |"
    assert len(lines) == 2 + 5 + 2  # five models, two arms pooled (X and C; Y has one seed, Z none)
    p = fb.fisher_fewer(3, 1000, 14, 1000)
    assert lines[7] == f"| X, pooled | 0 (4e6), 1 (4e6) | 1000 | 0.328 | 14 | 0.658 | | {p:.2g} |" and p < 0.01
    assert lines[8].startswith("| C, pooled | 0 (4e6), 1 (4e6) | 1000 | 0.970 | 3 |") and lines[8].endswith("| (the chosen arm) |")
    assert fb.table500(runs).splitlines()[7].endswith("| - |")  # no chosen arm: no test


def _decision_metrics(tmp_path, name, collisions, arrival=None, km=None, episodes=50):
    """A hand-made metrics file for the bar decisions: collisions and episodes, arrival (with its
    time-out rate) and km where given; returns its path."""
    d = {"collisions": collisions, "episodes": episodes}
    d.update({} if arrival is None else {"arrival_rate": arrival, "timeout_rate": 1.0 - arrival})
    d.update({} if km is None else {"km_driven": km})
    (tmp_path / name).write_text(json.dumps(d))
    return tmp_path / name


def test_bar_decision_checks_plan_txts_four_conditions_and_needs_all_of_them(tmp_path):
    fb = _load("full_budget_table")

    metrics = functools.partial(_decision_metrics, tmp_path)

    runs = [
        ("C", 0, "4e6", metrics("c0.json", 0, 0.98), metrics("c0l.json", 1, km=600.0)),
        ("C", 1, "4e6", metrics("c1.json", 1, 0.96), metrics("c1l.json", 1, km=590.0)),
        ("X", 0, "4e6", metrics("x0.json", 1, 0.30), metrics("x0l.json", 11, km=500.0)),
        ("X", 1, "4e6", metrics("x1.json", 2, 0.32), metrics("x1l.json", 13, km=488.0)),
        ("W", 0, "4e6", metrics("w0.json", 1, 0.04), metrics("w0l.json", 0, km=51.0)),  # waits: few km
        ("W", 1, "4e6", metrics("w1.json", 2, 0.0), metrics("w1l.json", 2, km=84.0)),
    ]
    runs500 = [
        ("X", 0, "4e6", metrics("x0_500.json", 5, 0.288, episodes=500)),
        ("X", 1, "4e6", metrics("x1_500.json", 9, 0.368, episodes=500)),
        ("W", 1, "4e6", metrics("w1_500.json", 11, 0.006, episodes=500)),  # one seed: no 500 condition
        ("C", 0, "4e6", metrics("c0_500.json", 2, 0.97, episodes=500)),
        ("C", 1, "4e6", metrics("c1_500.json", 1, 0.98, episodes=500)),
    ]
    rows = fb.bar_decision("C", "X", runs, runs500)
    assert [met for *_, met in rows] == [True, True, True, True]
    assert rows[0][1] == "97 of 100 against 31 of 100" and rows[1][1] == "1 of 100 against 3 of 100"
    p = fb.rate_fewer(2, 1190.0, 24, 988.0)
    assert rows[2][1] == f"2 in 1190 km against 24 in 988 km, p = {p:.2g}" and p < 1e-6
    assert rows[3][1] == f"3 of 1000 against 14 of 1000, p = {fb.fisher_fewer(3, 1000, 14, 1000):.2g}"
    # against the arm that waits: no 500 condition (one seed), and 2 in 1190 km against 2 in 135 km is not enough
    rows = fb.bar_decision("C", "W", runs, runs500)
    assert len(rows) == 3 and [met for *_, met in rows] == [True, True, False]
    assert fb.rate_fewer(2, 1190.0, 2, 135.0) > 0.05 > fb.rate_fewer(1, 1190.0, 2, 135.0)
    # a 500 condition the chosen arm cannot answer is not met
    rows = fb.bar_decision("C", "X", runs, runs500[:3])
    assert rows[3] == ("fewer collisions on the 500 sets", "the chosen arm has no 500 set for two seeds", False)
    with pytest.raises(ValueError, match="no scored 4e6 model of the arm 'Y'"):
        fb.bar_decision("C", "Y", runs, runs500)
    lines = fb.decision_table("C", runs=runs, runs500=runs500).splitlines()
    assert lines[0] == "| against | condition for C | measurement | met |" and len(lines) == 2 + 5 + 4
    assert lines[6] == "| X | **the bar** | | **met** |" and lines[10] == "| W | **the bar** | | **not met** |"


def test_merge_evaluations_sums_disjoint_long_routes_and_refuses_shared_seeds(tmp_path):
    fb = _load("full_budget_table")
    first = {"episodes": 10, "collisions": 2, "km_driven": 84.0, "arrival_rate": 0.6, "timeout_rate": 0.3, "per_episode": [{"seed": i} for i in range(10)]}
    rest = {"episodes": 40, "collisions": 9, "km_driven": 252.0, "arrival_rate": 0.375, "timeout_rate": 0.375, "per_episode": [{"seed": i} for i in range(10, 50)]}
    merged = fb.merge_evaluations([first, rest])
    assert merged["episodes"] == 50 and merged["collisions"] == 11 and merged["km_driven"] == 336.0
    assert merged["arrival_rate"] == pytest.approx(21 / 50) and merged["timeout_rate"] == pytest.approx(18 / 50)
    assert merged["collisions_per_1000km"] == pytest.approx(1000 * 11 / 336)
    # read() merges a tuple of files, and is None while one of them is missing
    (tmp_path / "a.json").write_text(json.dumps(first))
    (tmp_path / "b.json").write_text(json.dumps(rest))
    assert fb.read((tmp_path / "a.json", tmp_path / "b.json")) == merged
    assert fb.read((tmp_path / "a.json", tmp_path / "missing.json")) is None
    with pytest.raises(ValueError, match=r"share episode seeds \[9\]"):
        fb.merge_evaluations([first, {**rest, "per_episode": [{"seed": i} for i in range(9, 49)]}])


def test_second_test_decision_adds_the_unseen_seed_alone_at_the_halved_level(tmp_path):
    fb = _load("full_budget_table")

    metrics = functools.partial(_decision_metrics, tmp_path)

    runs = [
        ("C", 0, "4e6", metrics("c0.json", 0, 0.98), metrics("c0l.json", 1, km=588.0)),
        ("C", 1, "4e6", metrics("c1.json", 0, 1.0), metrics("c1l.json", 1, km=597.0)),
        ("W", 0, "4e6", metrics("w0.json", 1, 0.0), metrics("w0l.json", 3, km=300.0)),  # the unseen seed
        ("W", 1, "4e6", metrics("w1.json", 2, 0.0), metrics("w1l.json", 11, km=336.0)),
    ]
    runs500 = [
        ("C", 0, "4e6", metrics("c0_500.json", 1, 0.972, episodes=500)),
        ("C", 1, "4e6", metrics("c1_500.json", 0, 0.982, episodes=500)),
        ("W", 0, "4e6", metrics("w0_500.json", 4, 0.0, episodes=500)),
        ("W", 1, "4e6", metrics("w1_500.json", 11, 0.006, episodes=500)),
    ]
    rows = fb.second_test_decision("C", "W", 0, runs, runs500)
    assert len(rows) == 6 and [met for *_, met in rows] == [True, True, True, True, False, False]
    assert rows[2][0] == "fewer collisions per km on the long route, one-sided p < 0.025"
    p_long0 = fb.rate_fewer(2, 1185.0, 3, 300.0)
    assert rows[4] == (
        "fewer collisions per km on the long route than its seed 0 alone, one-sided p < 0.025",
        f"2 in 1185 km against 3 in 300 km, p = {p_long0:.2g}",
        False,
    )
    # 1 of 1000 against 4 of 500: p = 0.045 meets the first test's 0.05, not the second's 0.025
    assert 0.025 < fb.fisher_fewer(1, 1000, 4, 500) < 0.05 and rows[5][1].startswith("1 of 1000 against 4 of 500")
    table = fb.rows_table("C", {"W": rows}).splitlines()
    assert len(table) == 2 + 6 + 1 and table[-1] == "| W | **the bar** | | **not met** |"
    # more collisions on the unseen seed: all six hold
    runs[2] = ("W", 0, "4e6", metrics("w0.json", 1, 0.0), metrics("w0l.json", 6, km=300.0))
    runs500[2] = ("W", 0, "4e6", metrics("w0_500.json", 7, 0.0, episodes=500))
    assert all(met for *_, met in fb.second_test_decision("C", "W", 0, runs, runs500))
    # without the unseen seed's 500 set the test cannot be met
    rows = fb.second_test_decision("C", "W", 0, runs, runs500[:2] + runs500[3:])
    assert rows[3] == ("fewer collisions on the 500 sets, one-sided p < 0.025", "the other arm has no 500 set for two seeds", False)
    assert rows[5] == ("fewer collisions on the 500 sets than its seed 0 alone", "seed 0 has no 500 set", False)
    with pytest.raises(ValueError, match="for seed 2"):
        fb.second_test_decision("C", "W", 2, runs, runs500)


def test_second_test_power_on_hand_cases_and_against_a_simulation():
    sp = _load("second_test_power")
    fb = _load("full_budget_table")
    # the retrained seed 0's 128 km needed 3 collisions against the chosen arm's 2 in 1185 km
    assert fb.rate_fewer(2, 1185.0, 2, 128.0) > 0.025 > fb.rate_fewer(2, 1185.0, 3, 128.0)
    assert sp.min_events_to_pass(2, 1185.0, 128.0) == 3
    assert sp.min_events_to_pass(2, 1185.0, 128.0, alpha=0.05) == 2  # p = 0.0499 with 2
    assert sp.min_events_to_pass(0, 100.0, 100.0) == 6  # p = 0.5^k: 0.031 at 5, 0.016 at 6
    assert sp.min_events_to_pass(50, 1.0, 1e6, max_events=10) is None  # the chosen arm collides far more
    assert sum(sp.poisson_pmf(k, 3.5) for k in range(60)) == pytest.approx(1.0)
    # a chosen arm that never collides: p = 128 / (km + 128) against 1 in 128 km, so km > 4992
    assert sp.km_to_pass_without_collisions(1, 128.0) == pytest.approx(128.0 * 39.0)
    for events in (1, 3):
        km = sp.km_to_pass_without_collisions(events, 128.0)
        assert fb.rate_fewer(0, 1.001 * km, events, 128.0) < 0.025 <= fb.rate_fewer(0, 0.999 * km, events, 128.0)
    assert sp.km_to_pass_without_collisions(0, 128.0) is None
    # chosen arm with no collisions in equal km: power = P(K >= 6), K ~ Poisson(rate * km)
    mean = 0.02 * 300.0
    tail = 1.0 - sum(math.exp(-mean) * mean**k / math.factorial(k) for k in range(6))
    assert sp.rate_test_power(0.02, 300.0, 300.0, chosen_events=0) == pytest.approx(tail)
    # both arms drawn anew: against a simulation of the same test
    rng = np.random.default_rng(0)
    a, k = rng.poisson(0.002 * 1185.0, 4000), rng.poisson(0.02 * 300.0, 4000)
    simulated = np.mean([fb.rate_fewer(int(x), 1185.0, int(y), 300.0) < 0.025 for x, y in zip(a, k)])
    assert sp.rate_test_power(0.02, 300.0, 1185.0, chosen_rate=0.002) == pytest.approx(simulated, abs=0.03)
    # more km, more power here; the scan returns a km that reaches the power and one 10 km short that does not
    assert sp.rate_test_power(0.02, 600.0, 1185.0, chosen_events=2) > sp.rate_test_power(0.02, 150.0, 1185.0, chosen_events=2)
    need = sp.km_for_power(0.02, 1185.0, chosen_events=2)
    assert sp.rate_test_power(0.02, need, 1185.0, chosen_events=2) >= 0.8 > sp.rate_test_power(0.02, need - 10.0, 1185.0, chosen_events=2)
    assert sp.km_for_power(0.0, 1185.0, chosen_events=2, max_km=200.0) is None  # an arm that never collides
    with pytest.raises(ValueError, match="exactly one of chosen_events and chosen_rate"):
        sp.rate_test_power(0.02, 300.0, 1185.0, chosen_events=2, chosen_rate=0.002)
    with pytest.raises(ValueError, match="other_rate must be >= 0, got -0.1"):
        sp.rate_test_power(-0.1, 300.0, 1185.0, chosen_events=2)


def test_score_grid_run_prints_its_usage_without_two_arguments(tmp_path):
    import subprocess

    result = subprocess.run(["bash", str(SCRIPTS / "score_grid_run.sh"), str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 2 and "usage: score_grid_run.sh RUN OUTDIR" in result.stderr


def test_score_grid_run_refuses_a_bad_long_routes_count_before_it_waits(tmp_path):
    import os
    import subprocess

    # no model.zip in tmp_path: a script that did not check LONG_ROUTES first would wait forever
    env = os.environ | {"LONG_ROUTES": "0"}
    result = subprocess.run(
        ["bash", str(SCRIPTS / "score_grid_run.sh"), str(tmp_path), str(tmp_path / "out")], capture_output=True, text=True, env=env, timeout=30
    )
    assert result.returncode == 2 and "LONG_ROUTES must be a positive whole number, got '0'" in result.stderr


def test_multiplier_phases_on_a_hand_made_progress_csv(tmp_path):
    mp = _load("multiplier_phases")
    path = tmp_path / "progress.csv"
    # SB3 writes empty cells where a key was not logged; the row without an episode cost is skipped
    path.write_text(
        "time/total_timesteps,train/episode_cost,train/lagrange_multiplier\n"
        "100,300,1.5\n200,100,2.5\n300,,\n1000,20,9\n2000,40,8\n"
    )
    p = mp.phases(mp.read_progress(path), early=250, late=1000, cost_limit=25)
    assert p["early_cost"] == pytest.approx(200.0)
    assert p["early_lambda_end"] == 2.5
    assert p["late_cost"] == pytest.approx(30.0)
    assert p["late_share_below"] == pytest.approx(0.5)
    assert p["late_lambda"] == (9.0, 8.0)
    # a resumed run's two files are read as one run
    second = tmp_path / "progress_resumed.csv"
    second.write_text("time/total_timesteps,train/episode_cost,train/lagrange_multiplier\n3000,0,7\n")
    assert mp.table({"0": [path, second]}, 250, 1000, 25).splitlines()[-1] == "| 0 | 200 | 2 | 20 (67 %) | 9 -> 7 |"
    with pytest.raises(ValueError, match="no logged episode cost"):
        mp.phases(mp.read_progress(path), early=50, late=1000, cost_limit=25)
    other = tmp_path / "other.csv"
    other.write_text("time/total_timesteps,train/actor_loss\n100,1\n")
    with pytest.raises(ValueError, match="not a DSACLag progress.csv"):
        mp.read_progress(other)
