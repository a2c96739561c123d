"""``python -m sb3_dsach evaluate MODEL ...``: held-out scenario evaluation from the command line."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from sb3_dsach.workflow.cli_options import (
    add_cost_shield_argument,
    add_model_run_arguments,
    add_progress_argument,
    model_from_args,
    shield_from_args,
)
from sb3_dsach.workflow.evaluation.metrics import format_metrics
from sb3_dsach.workflow.evaluation.results import write_results
from sb3_dsach.workflow.evaluation.runner import evaluate_policy_scenarios, uses_reference_selection
from sb3_dsach.workflow.evaluation.scenarios import HELD_OUT_SEED_BASE, evaluation_config, held_out_seeds
from sb3_dsach.workflow.registry import algorithm_name


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sb3-dsach evaluate",
        description=(
            "Run a saved policy deterministically on held-out multilane-v0 scenarios "
            f"(seeds {HELD_OUT_SEED_BASE} + i) and write DIR/metrics.json and DIR/steps.csv."
        ),
    )
    parser.add_argument("model", nargs="?", help="saved model (.zip); or --pretrained, or --scripted NAME")
    parser.add_argument(
        "--scripted", default=None, metavar="NAME",
        help="run a rule-based driver of sb3_dsach.envs.scripted instead of a model (idm)",
    )  # fmt: skip
    parser.add_argument("--episodes", type=int, default=50, help="number of held-out scenarios (default 50)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument(
        "--long-route", action="store_true", help="12 km route per scenario (50 x 12 km = the paper's 600 km)"
    )
    parser.add_argument("--n-envs", type=int, default=1, help="worker processes, one episode at a time each")
    parser.add_argument(
        "--no-reference-selection",
        action="store_true",
        help="keep the env's reference (no action preferences)",
    )
    parser.add_argument(
        "--selection-period", type=int, default=10, help="steps between reference choices (10 = 1 s)"
    )
    parser.add_argument(
        "--hysteresis", type=float, default=0.01, help="relative switching margin (default 0.01)"
    )
    parser.add_argument(
        "--selection-cost-weight", "--cost-weight", dest="selection_cost_weight", type=float, default=None,
        help="lambda of the lane ranking Q_r - lambda Q_c, Q_c in the critic's units (for a DSAC-H with "
        "normalize_cost: units of its largest training cost); default: the model's, DSAC-H's cost_weight",
    )  # fmt: skip
    add_cost_shield_argument(parser)
    add_model_run_arguments(parser)
    add_progress_argument(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sb3_dsach evaluate``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)  # more threads only add OpenMP overhead for batch-1 inference
    if args.seed_base < HELD_OUT_SEED_BASE:
        print(
            f"warning: --seed-base {args.seed_base} is below {HELD_OUT_SEED_BASE}: these seeds may overlap training seeds",
            file=sys.stderr,
        )
    if args.env_config is not None and not isinstance(args.env_config, dict):
        raise SystemExit(f"--env-config must be a JSON object, got {args.env_config!r}")
    if args.scripted is not None:
        from sb3_dsach.envs.scripted import make_scripted_driver

        if args.model is not None or args.pretrained:
            parser.error("give a model file, --pretrained or --scripted NAME (exactly one)")
        model, model_name = make_scripted_driver(args.scripted), f"scripted:{args.scripted}"
        algo = f"scripted-{args.scripted}"
    else:
        model, model_name = model_from_args(args, parser)
        algo = algorithm_name(model)
    if args.cost_shield is not None and args.scripted is not None:
        parser.error("--cost-shield needs a model with a cost critic, not --scripted")
    model = shield_from_args(model, args)
    config = evaluation_config(args.long_route, args.env_config)
    start = time.time()
    result = evaluate_policy_scenarios(
        model,
        seeds=held_out_seeds(args.episodes, args.seed_base),
        env_config=config,
        reference_selection=not args.no_reference_selection,
        selection_period=args.selection_period,
        hysteresis=args.hysteresis,
        selection_cost_weight=args.selection_cost_weight,
        n_envs=args.n_envs,
        max_steps=args.max_steps,
        progress=args.progress,
    )
    extra = {
        "model": model_name,
        "algo": algo,
        "seeds": [held_out_seeds(args.episodes, args.seed_base)[0], args.seed_base + args.episodes - 1],
        "reference_selection": uses_reference_selection(model, not args.no_reference_selection),
        "cost_shield_budget": args.cost_shield,
        "env_config": config,
        "wall_time_s": round(time.time() - start, 2),
    }
    paths = write_results(result, args.out, extra)
    print(f"Evaluation of {model_name} on {args.episodes} held-out scenarios:")
    print(format_metrics(result.metrics, shielded=args.cost_shield is not None))
    print(f"wrote {paths['metrics']} and {paths['steps']}")
    return 0
