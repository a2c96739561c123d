"""The deployment cost shield: the cost critic vetoes the policy's action when over the budget."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from sb3_dsach import DSAC, DSACH
from sb3_dsach.workflow.cost_shield import DEFAULT_GRID, CostShield, shield_choice

TINY = dict(
    learning_starts=10, batch_size=16, buffer_size=500, policy_kwargs=dict(net_arch=[16]), device="cpu"
)


def test_choice_keeps_the_policy_within_budget_and_prefers_reward_among_safe_candidates() -> None:
    q_r = np.array([[5.0, 1.0, 2.0, 3.0], [5.0, 1.0, 2.0, 3.0], [5.0, 1.0, 2.0, 3.0]])
    q_c = np.array(
        [
            [0.2, 0.9, 0.9, 0.9],  # within budget: the policy's action
            [0.9, 0.1, 0.2, 0.8],  # over: the best reward among the safe ones (index 2)
            [0.9, 0.7, 0.6, 0.8],  # over, none safe: the least cost (index 2)
        ]
    )
    np.testing.assert_array_equal(shield_choice(q_r, q_c, 0.5), [0, 2, 2])
    q_c[2] = [0.9, 0.55, 0.6, 0.8]
    np.testing.assert_array_equal(shield_choice(q_r, q_c, 0.5), [0, 2, 1])
    with pytest.raises(ValueError, match=r"q_r \(3, 4\) and q_c \(3, 3\)"):
        shield_choice(q_r, q_c[:, :3], 0.5)


@pytest.fixture(scope="module")
def model() -> DSACH:
    import sb3_dsach  # noqa: F401  (registers multilane-v0)

    m = DSACH("MlpPolicy", "multilane-v0", seed=0, **TINY)
    m.learn(40)
    return m


def candidate_values(model: DSACH, obs: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    policy = model.policy
    cand = np.repeat(policy.scale_action(action[None].astype(np.float32)), 1 + len(DEFAULT_GRID), axis=0)
    cand[1:, 0] = DEFAULT_GRID
    o = th.as_tensor(np.repeat(obs[None], len(cand), axis=0))
    with th.no_grad():
        a = th.as_tensor(cand)
        return policy.reward_value(o, a).numpy(), policy.cost_value(o, a).numpy()


def test_shield_acts_only_over_budget_and_then_picks_per_the_critics(model: DSACH) -> None:
    env = model.get_env()
    obs = env.reset()[0]
    action = model.predict(obs, deterministic=True)[0]
    q_r, q_c = candidate_values(model, obs, action)
    loose = CostShield(model, budget=float(q_c.max()) + 1.0)  # cost_scale is 400 here: threshold >> Q_c
    np.testing.assert_allclose(loose.predict(obs)[0], action)
    assert (loose.steps, loose.interventions) == (1, 0)

    strict = CostShield(model, budget=0.0)
    strict.threshold = float(q_c.min()) - 1.0  # nothing is within: the least-cost candidate
    shielded = strict.predict(obs)[0]
    expect = int(np.argmin(q_c))
    expected_a0 = action[0] if expect == 0 else DEFAULT_GRID[expect - 1]
    np.testing.assert_allclose(shielded, [expected_a0, action[1]], rtol=0, atol=1e-6)
    assert strict.interventions == (1 if expect != 0 else 0)


def test_shield_threshold_is_the_budget_in_cost_units(model: DSACH) -> None:
    shield = CostShield(model, budget=0.25)
    assert model.cost_scale > 0 and shield.threshold == pytest.approx(
        0.25 * model.cost_scale / model.cost_value_unit()
    )
    assert (
        shield.cost_weight == model.cost_weight and shield.policy is model.policy
    )  # the rest is the model's


def test_bad_shield_input_is_a_one_line_error(model: DSACH) -> None:
    with pytest.raises(ValueError, match="budget must be a finite number >= 0, got -1"):
        CostShield(model, -1.0)
    with pytest.raises(ValueError, match=r"grid must be values in \[-1, 1\], got \[2.0\]"):
        CostShield(model, 0.5, grid=(2.0,))
    dsac = DSAC("MlpPolicy", "Pendulum-v1", **TINY)
    with pytest.raises(ValueError, match="needs a model with reward and cost critics .* got DSAC"):
        CostShield(dsac, 0.5)


def test_evaluation_logs_the_shielded_steps_and_workers_rebuild_the_shield(model: DSACH) -> None:
    from sb3_dsach.workflow.evaluation import evaluate_policy_scenarios, evaluation_config

    config = evaluation_config(overrides={"duration": 4.0})
    shield = CostShield(model, budget=0.0)  # every non-zero Q_c is over: the shield acts often
    serial = evaluate_policy_scenarios(shield, n_episodes=2, env_config=config, progress=False)
    parallel = evaluate_policy_scenarios(shield, n_episodes=2, env_config=config, n_envs=2, progress=False)
    share = serial.metrics["shielded_step_share"]
    assert share == pytest.approx(np.mean([r["shielded"] for r in serial.records])) and share > 0.0
    assert shield.interventions == sum(r["shielded"] for r in serial.records)
    assert parallel.records == serial.records  # the workers shield too


def test_evaluate_cli_cost_shield(model: DSACH, tmp_path, capsys) -> None:
    import json

    from sb3_dsach.workflow.evaluation.command import main

    model.save(tmp_path / "m.zip")
    args = [str(tmp_path / "m.zip"), "--episodes", "1", "--max-steps", "30", "--out", str(tmp_path / "ev")]
    assert main([*args, "--cost-shield", "0.0", "--no-progress"]) == 0
    assert "shielded steps" in capsys.readouterr().out
    metrics = json.loads((tmp_path / "ev" / "metrics.json").read_text())
    assert metrics["cost_shield_budget"] == 0.0 and metrics["algo"] == "dsach"
    with pytest.raises(
        SystemExit, match=r"--cost-shield -0.5: cost shield budget must be a finite number >= 0"
    ):
        main([*args, "--cost-shield", "-0.5"])


def test_record_cli_takes_the_cost_shield(tmp_path, monkeypatch, model: DSACH) -> None:
    from sb3_dsach.workflow import video

    seen = {}

    def fake_record(agent, out, **kwargs):
        seen["agent"] = agent
        return {"videos": [], "frames": [], "episodes": []}

    monkeypatch.setattr(video, "record_videos", fake_record)
    model.save(tmp_path / "m.zip")
    assert video.main([str(tmp_path / "m.zip"), "--out", str(tmp_path / "v"), "--cost-shield", "0.3"]) == 0
    assert isinstance(seen["agent"], CostShield) and seen["agent"].budget == 0.3
    assert video.main([str(tmp_path / "m.zip"), "--out", str(tmp_path / "v")]) == 0
    assert not isinstance(seen["agent"], CostShield)


def test_the_printed_table_shows_shielded_steps_only_with_a_shield(model: DSACH) -> None:
    from sb3_dsach.workflow.evaluation import evaluate_policy_scenarios, evaluation_config, format_metrics

    config = evaluation_config(overrides={"duration": 2.0})
    metrics = evaluate_policy_scenarios(model, n_episodes=1, env_config=config, progress=False).metrics
    assert metrics["shielded_step_share"] == 0.0
    assert "shielded steps" not in format_metrics(metrics)
    assert "shielded steps           0.000" in format_metrics(metrics, shielded=True)


def test_evaluate_cli_refuses_the_shield_for_a_scripted_driver(tmp_path, capsys) -> None:
    from sb3_dsach.workflow.evaluation.command import main

    with pytest.raises(SystemExit):
        main(["--scripted", "idm", "--episodes", "1", "--out", str(tmp_path / "ev"), "--cost-shield", "0.5"])
    assert "--cost-shield needs a model with a cost critic, not --scripted" in capsys.readouterr().err
