"""``python -m sb3_dsach``: dispatch and argument parsing of each command."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sb3_dsach.workflow.cli import COMMANDS, main
from sb3_dsach.workflow.demo import build_parser as demo_parser
from sb3_dsach.workflow.evaluation import HELD_OUT_SEED_BASE
from sb3_dsach.workflow.evaluation.command import build_parser as evaluate_parser
from sb3_dsach.workflow.plots import build_parser as plot_parser
from sb3_dsach.workflow.video import build_parser as record_parser


def test_usage_lists_every_command(capsys):
    assert main([]) == 2
    out = capsys.readouterr().out
    for name in ("train", "evaluate", "plot", "record", "demo"):
        assert name in out and name in COMMANDS


def test_unknown_command_is_an_error(capsys):
    assert main(["evaluat"]) == 2
    assert "unknown command 'evaluat'" in capsys.readouterr().err


def test_evaluate_defaults_and_options():
    args = evaluate_parser().parse_args(["m.zip", "--out", "d"])
    assert args.episodes == 50 and args.n_envs == 1 and not args.long_route
    assert args.seed_base == HELD_OUT_SEED_BASE and args.algo is None and not args.no_reference_selection
    args = evaluate_parser().parse_args(
        ["m.zip", "--out", "d", "--episodes", "3", "--long-route", "--n-envs", "2", "--no-reference-selection",
         "--algo", "dsac", "--env-config", '{"flow_range": [0, 0]}']
    )  # fmt: skip
    assert (args.episodes, args.long_route, args.n_envs, args.no_reference_selection, args.algo) == (
        3, True, 2, True, "dsac"
    )  # fmt: skip
    assert args.env_config == {"flow_range": [0, 0]}
    assert args.selection_cost_weight is None  # the lane ranking's lambda: the model's unless given
    for spelling in ("--selection-cost-weight", "--cost-weight"):  # the second: the 0.1 spelling
        assert evaluate_parser().parse_args(["m.zip", "--out", "d", spelling, "2.5"]).selection_cost_weight == 2.5
    with pytest.raises(SystemExit):
        evaluate_parser().parse_args(["m.zip", "--out", "d", "--algo", "ppo"])
    with pytest.raises(SystemExit):
        evaluate_parser().parse_args(["m.zip"])  # --out is required


def test_plot_record_demo_parsers():
    args = plot_parser().parse_args(["curves", "r1", "r2", "--labels", "a", "b", "--out", "f.png"])
    assert args.figure == "curves" and args.runs == ["r1", "r2"] and args.labels == ["a", "b"]
    args = plot_parser().parse_args(["stats", "ev", "--out", "figs"])
    assert args.figure == "stats" and args.eval_dir == "ev"
    args = record_parser().parse_args(["m.zip", "--out", "v"])
    assert args.episodes == 2
    args = demo_parser().parse_args([])
    assert args.out == "demo_output" and args.timesteps > 0


def test_missing_model_file_is_one_line_naming_the_path_and_status_2(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path / "nope.zip"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nope.zip" in err and err.startswith("sb3-dsach evaluate: error:")


def test_a_bad_hyperparameter_is_one_line_naming_it_and_status_2(tmp_path, capsys):
    argv = ["train", "--algo", "dsac", "--env", "Pendulum-v1", "--timesteps", "10", "--out", str(tmp_path / "r"),
            "--hyperparams", "batch_size:-5", "--verbose", "0"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "batch_size" in err and "-5" in err, err


def test_python_dash_m_runs_a_command_help():
    proc = subprocess.run(
        [sys.executable, "-m", "sb3_dsach", "evaluate", "--help"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert "--long-route" in proc.stdout and "--n-envs" in proc.stdout


@pytest.mark.parametrize("command", ["train", "evaluate", "plot", "record", "demo", "critic-accuracy", "experiment", "export"])
def test_each_command_dispatches_to_its_module(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    assert f"sb3-dsach {command}" in capsys.readouterr().out
