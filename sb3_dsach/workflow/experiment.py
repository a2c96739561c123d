"""``python -m sb3_dsach experiment``: the algorithm x seed grid, its evaluation and its figures.

Each run is one ``python -m sb3_dsach train`` process (its own folder under
``OUT/runs/<arm>_seed<k>``, checkpoints, an evaluation curve logged during training). An arm is
an algorithm (``dsach``), or an algorithm with another config, ``ALGO:CONF`` (``dsach:dsach_tuned``).
Locally the runs share a pool of ``--workers`` processes; with ``--ray-address`` each run
is a Ray task instead (``pip install sb3_dsach[distributed]``): it trains in a scratch
folder on whichever node Ray picks and ships the run's small files (model, curves,
logs; not the replay buffer) back to ``OUT``, so no shared file system is needed.

When all runs are done, every final model is evaluated on the same held-out scenarios
(:func:`sb3_dsach.workflow.evaluation.held_out_seeds`) and the command writes::

    OUT/comparison.json, OUT/comparison.md   final metrics per run and per algorithm (mean, min, max)
    OUT/training_curves.png                  arrival and collision rate vs env steps, mean and band over seeds
    OUT/eval/<run>/metrics.json, steps.csv   the per-run evaluations
    OUT/eval_long_route/<run>/               the same on 12 km routes (--long-route-episodes N)
    OUT/stats/                               the paper's statistics figures for the best DSACH run

A run whose ``model.zip`` exists is not trained again, and an interrupted run resumes from
its last checkpoint, so re-running the same command after a crash continues the grid.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: metrics shown in the comparison table, in order, with their column titles
TABLE_METRICS = (
    ("arrival_rate", "arrival"),
    ("collision_rate", "collision"),
    ("out_of_area_rate", "out of area"),
    ("timeout_rate", "time-out"),
    ("collisions_per_1000km", "collisions / 1000 km"),
    ("km_driven", "km"),
    ("mean_speed", "speed [m/s]"),
    ("mean_abs_speed_error", "|e_v| mean [m/s]"),
    ("mean_abs_lateral_error", "|e_y| mean [m]"),
    ("p95_abs_lateral_error", "|e_y| p95 [m]"),
    ("mean_abs_heading_error", "|e_phi| mean [rad]"),
    ("mean_cost_per_step", "cost / step"),
)
#: files of a run that travel back from a Ray worker (checkpoints and replay buffers stay there)
RUN_ARTIFACTS = ("model.zip", "eval_curve.csv", "config.yml", "progress.csv", "0.monitor.csv")


@dataclass
class RunSpec:
    """One training run of the grid."""

    algo: str
    seed: int
    timesteps: int
    env: str = "multilane-v0"
    eval_freq: int = 0
    eval_episodes: int = 5
    checkpoint_freq: int = 50_000
    conf_file: str | None = None
    hyperparams: list[str] = field(default_factory=list)
    #: the arm's name when it is not the algorithm's (``dsach_tuned``: DSACH with another config)
    label: str = ""

    @property
    def arm(self) -> str:
        return self.label or self.algo

    @property
    def name(self) -> str:
        return f"{self.arm}_seed{self.seed}"

    def train_argv(self, log_dir: str | os.PathLike, resume: bool = False) -> list[str]:
        """Arguments of ``python -m sb3_dsach train`` for this run."""
        argv = [
            "train", "--algo", self.algo, "--env", self.env, "--seed", str(self.seed),
            "--timesteps", str(self.timesteps), "--out", os.fspath(log_dir),
            "--eval-freq", str(self.eval_freq), "--eval-episodes", str(self.eval_episodes),
            "--checkpoint-freq", str(self.checkpoint_freq), "--verbose", "0",
        ]  # fmt: skip
        if self.conf_file:
            argv += ["--conf-file", self.conf_file]
        if self.hyperparams:
            argv += ["--hyperparams", *self.hyperparams]
        if resume:
            argv.append("--resume")
        return argv


def _train_process(spec: RunSpec, log_dir: Path, threads: int) -> None:
    """Train one run in a child process (resuming it when it has checkpoints but no final model)."""
    resume = (log_dir / "checkpoints").is_dir() and not (log_dir / "model.zip").exists()
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    log_dir.mkdir(parents=True, exist_ok=True)
    with open(log_dir / "train.log", "a") as log:
        proc = subprocess.run(
            [sys.executable, "-m", "sb3_dsach", *spec.train_argv(log_dir, resume=resume)],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
        )
    if proc.returncode != 0:
        tail = (log_dir / "train.log").read_text().splitlines()[-15:]
        raise RuntimeError(f"run {spec.name} failed (exit {proc.returncode}); end of its train.log:\n" + "\n".join(tail))


def _ray_train(spec_dict: dict[str, Any], threads: int) -> dict[str, bytes]:
    """Ray task body: train in a scratch folder on the worker, return the run's small files."""
    spec = RunSpec(**spec_dict)
    with tempfile.TemporaryDirectory(prefix=f"sb3_dsach_{spec.name}_") as tmp:
        run_dir = Path(tmp) / spec.name
        _train_process(spec, run_dir, threads)
        return {name: (run_dir / name).read_bytes() for name in (*RUN_ARTIFACTS, "train.log") if (run_dir / name).exists()}


def run_grid(
    specs: Sequence[RunSpec],
    out_dir: str | os.PathLike,
    workers: int | None = None,
    ray_address: str | None = None,
) -> list[Path]:
    """Train every run that has no final model yet; returns the run folders in ``specs`` order."""
    runs_root = Path(out_dir) / "runs"
    run_dirs = [runs_root / spec.name for spec in specs]
    todo = [(spec, d) for spec, d in zip(specs, run_dirs) if not (d / "model.zip").exists()]
    if not todo:
        return run_dirs
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    threads = max(1, (os.cpu_count() or 1) // workers)
    if ray_address is None:
        with ThreadPoolExecutor(max_workers=workers) as pool:  # each thread waits on one child process
            for future in [pool.submit(_train_process, spec, d, threads) for spec, d in todo]:
                future.result()
        return run_dirs
    try:
        import ray
    except ImportError as error:
        raise ImportError("--ray-address needs Ray: pip install 'sb3_dsach[distributed]'") from error
    if not ray.is_initialized():
        ray.init(address=None if ray_address == "local" else ray_address, log_to_driver=False)
    task = ray.remote(num_cpus=threads)(_ray_train)
    refs = [task.remote(asdict(spec), threads) for spec, _ in todo]
    for (_, run_dir), files in zip(todo, ray.get(refs)):
        run_dir.mkdir(parents=True, exist_ok=True)
        for name, blob in files.items():
            (run_dir / name).write_bytes(blob)
    return run_dirs


def evaluate_runs(
    specs: Sequence[RunSpec],
    run_dirs: Sequence[Path],
    out_dir: str | os.PathLike,
    episodes: int,
    n_envs: int = 1,
    long_route: bool = False,
) -> dict[str, dict[str, Any]]:
    """Evaluate each final model on the same held-out scenarios (``OUT/eval/<run>``; with
    ``long_route`` their 12 km versions, ``OUT/eval_long_route/<run>``); returns metrics per run name."""
    from sb3_dsach.workflow.evaluation import evaluate_policy_scenarios, evaluation_config, write_results
    from sb3_dsach.workflow.models import load_model

    results: dict[str, dict[str, Any]] = {}
    for spec, run_dir in zip(specs, run_dirs):
        eval_dir = Path(out_dir) / ("eval_long_route" if long_route else "eval") / spec.name
        metrics_file = eval_dir / "metrics.json"
        if metrics_file.exists() and metrics_file.stat().st_mtime >= (run_dir / "model.zip").stat().st_mtime:
            results[spec.name] = json.loads(metrics_file.read_text())
            continue
        model = load_model(run_dir / "model.zip", algo=spec.algo)
        config = evaluation_config(long_route=long_route)
        result = evaluate_policy_scenarios(
            model, n_episodes=episodes, env_id=spec.env, env_config=config, n_envs=n_envs, progress=False
        )
        extra = {"run": spec.name, "arm": spec.arm, "algo": spec.algo, "seed": spec.seed}
        write_results(result, eval_dir, extra={**extra, "long_route": long_route, "env_config": config})
        results[spec.name] = json.loads(metrics_file.read_text())
    return results


def summarise(specs: Sequence[RunSpec], metrics: dict[str, dict[str, Any]]) -> dict[str, dict[str, dict[str, float]]]:
    """Per arm (algorithm, or algorithm with a named config) and metric: mean, min and max over its seeds."""
    summary: dict[str, dict[str, dict[str, float]]] = {}
    for arm in dict.fromkeys(spec.arm for spec in specs):
        rows = [metrics[s.name] for s in specs if s.arm == arm]
        summary[arm] = {}
        for key, _ in TABLE_METRICS:
            values = np.array([row[key] for row in rows if row.get(key) is not None], dtype=float)
            if values.size:
                summary[arm][key] = {"mean": float(values.mean()), "min": float(values.min()), "max": float(values.max())}
    return summary


def comparison_markdown(
    specs: Sequence[RunSpec], metrics: dict[str, dict[str, Any]], episodes: int, long_route: bool = False
) -> str:
    """The comparison table: one row per arm (mean [min, max] over seeds), then one per run."""
    header = "| | " + " | ".join(title for _, title in TABLE_METRICS) + " |"
    rule = "|---" * (len(TABLE_METRICS) + 1) + "|"
    what = f"{episodes} held-out scenarios" + (" on the 12 km long route" if long_route else "")
    lines = [f"Final evaluation on {what} (deterministic policy).", "", header, rule]
    for arm, table in summarise(specs, metrics).items():
        n = sum(spec.arm == arm for spec in specs)
        cells = [
            f"{table[k]['mean']:.3g} [{table[k]['min']:.3g}, {table[k]['max']:.3g}]" if k in table else "-"
            for k, _ in TABLE_METRICS
        ]
        lines.append(f"| **{arm}** ({n} seed{'s' if n != 1 else ''}) | " + " | ".join(cells) + " |")
    for spec in specs:
        row = metrics[spec.name]
        cells = ["-" if row.get(k) is None else f"{row[k]:.3g}" for k, _ in TABLE_METRICS]
        lines.append(f"| {spec.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def best_run(specs: Sequence[RunSpec], metrics: dict[str, dict[str, Any]], algo: str = "dsach") -> RunSpec | None:
    """Of the runs of ``algo`` (any arm): highest arrival rate, then lowest collision rate, then lowest cost per step."""
    candidates = [s for s in specs if s.algo == algo]
    if not candidates:
        return None
    return max(
        candidates,
        key=lambda s: (
            metrics[s.name]["arrival_rate"],
            -metrics[s.name]["collision_rate"],
            -metrics[s.name]["mean_cost_per_step"],
        ),
    )


def run_experiment(
    specs: Sequence[RunSpec],
    out_dir: str | os.PathLike,
    episodes: int = 50,
    workers: int | None = None,
    ray_address: str | None = None,
    eval_envs: int = 1,
    long_route_episodes: int = 0,
) -> dict[str, Any]:
    """Train the grid, evaluate the final models (also on ``long_route_episodes`` 12 km routes),
    write the comparison and the figures."""
    from sb3_dsach.workflow.plots import plot_statistics, plot_training_curves

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run_dirs = run_grid(specs, out, workers=workers, ray_address=ray_address)
    metrics = evaluate_runs(specs, run_dirs, out, episodes, n_envs=eval_envs)
    report: dict[str, Any] = {
        "runs": {s.name: {"spec": asdict(s), "metrics": metrics[s.name]} for s in specs},
        "summary": summarise(specs, metrics),
        "episodes": episodes,
    }
    table = comparison_markdown(specs, metrics, episodes)
    if long_route_episodes > 0:
        long_metrics = evaluate_runs(specs, run_dirs, out, long_route_episodes, n_envs=eval_envs, long_route=True)
        report["long_route"] = {
            "episodes": long_route_episodes,
            "runs": {s.name: long_metrics[s.name] for s in specs},
            "summary": summarise(specs, long_metrics),
        }
        table += "\n" + comparison_markdown(specs, long_metrics, long_route_episodes, long_route=True)
    (out / "comparison.md").write_text(table)
    with_curves = [(s, d) for s, d in zip(specs, run_dirs) if (d / "eval_curve.csv").exists()]
    if with_curves:
        report["training_curves"] = plot_training_curves(
            [d for _, d in with_curves],
            labels=[s.arm for s, _ in with_curves],
            out=out / "training_curves.png",
            title=f"{specs[0].env}: evaluation during training",
        )
    best = best_run(specs, metrics)
    if best is not None:
        stats_dir = out / "stats"
        if stats_dir.exists():
            shutil.rmtree(stats_dir)
        report["best_dsach"] = best.name
        report["statistics_figures"] = plot_statistics(out / "eval" / best.name, stats_dir)
    (out / "comparison.json").write_text(json.dumps(report, indent=2, default=str) + "\n")
    return report


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sb3-dsach experiment",
        description="Train an algorithm x seed grid, evaluate every final model on the same held-out "
        "scenarios and draw the comparison figures.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--algos",
        nargs="+",
        default=["dsac", "dsach", "dsaclag"],
        metavar="ALGO[:CONF]",
        help="arms: an algorithm (train name), or ALGO:CONF for the algorithm with another config file "
        "(a path or a bundled name; the arm is named after it: dsach:dsach_tuned)",
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1], help="training seeds")
    parser.add_argument("--timesteps", type=int, required=True, help="env steps per run")
    parser.add_argument("--env", default="multilane-v0", help="gymnasium env id")
    parser.add_argument("--out", default="experiments/comparison", help="output folder")
    parser.add_argument("--episodes", type=int, default=50, help="held-out scenarios for the final evaluation")
    parser.add_argument("--eval-freq", type=int, default=50_000, help="env steps between evaluations during training")
    parser.add_argument("--eval-episodes", type=int, default=10, help="scenarios per evaluation during training")
    parser.add_argument("--checkpoint-freq", type=int, default=50_000, help="env steps between checkpoints")
    parser.add_argument("--conf-dir", default=None, help="folder of <algo>.yml configs (default: the bundled sb3_dsach/zoo_configs/)")
    parser.add_argument(
        "--hyperparams", "-params", nargs="+", default=[], metavar="KEY:VALUE", help="overrides for every run"
    )
    parser.add_argument("--workers", type=int, default=None, help="parallel runs (default: number of CPUs)")
    parser.add_argument("--eval-envs", type=int, default=1, help="parallel processes for each final evaluation")
    parser.add_argument(
        "--long-route-episodes",
        type=int,
        default=0,
        help="also evaluate every final model on this many 12 km held-out routes (50: the paper's 600 km)",
    )
    parser.add_argument(
        "--ray-address",
        default=None,
        help="run each training as a Ray task on this cluster ('auto', 'ray://host:10001', or 'local' "
        "for a local Ray instance) instead of the local process pool",
    )
    return parser


def parse_arms(items: Sequence[str], conf_dir: str | None = None) -> list[tuple[str, str, str | None]]:
    """``--algos`` entries as (algorithm, arm label, config file): ``dsach`` -> ("dsach", "", conf_dir's
    dsach.yml or None: the bundled one); ``dsach:dsach_tuned`` -> ("dsach", "dsach_tuned", its path)."""
    from sb3_dsach.workflow.registry import ALGORITHMS
    from sb3_dsach.workflow.training import resolve_conf_file

    arms = []
    for item in items:
        algo, sep, conf = item.partition(":")
        if algo not in ALGORITHMS:
            raise SystemExit(f"unknown algorithm {algo!r} in --algos {item!r}; expected one of {sorted(ALGORITHMS)}")
        if sep:
            try:
                path = resolve_conf_file(conf)
            except ValueError as error:
                raise SystemExit(f"--algos {item!r}: {error}") from None
            arms.append((algo, Path(conf).stem, str(path)))
        else:
            arms.append((algo, "", os.path.join(conf_dir, f"{algo}.yml") if conf_dir else None))
    names = [label or algo for algo, label, _ in arms]
    if len(set(names)) != len(names):
        raise SystemExit(f"--algos names an arm twice: {names}")
    return arms


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    for name, value in (("--timesteps", args.timesteps), ("--episodes", args.episodes)):
        if value < 1:
            raise SystemExit(f"{name} must be >= 1, got {value}")
    if args.long_route_episodes < 0:
        raise SystemExit(f"--long-route-episodes must be >= 0, got {args.long_route_episodes}")
    arms = parse_arms(args.algos, args.conf_dir)
    specs = [
        RunSpec(
            algo=algo,
            label=label,
            seed=seed,
            timesteps=args.timesteps,
            env=args.env,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            conf_file=conf_file,
            hyperparams=list(args.hyperparams),
        )
        for seed in args.seeds  # seed-major: a grid cut short still has every arm's first seed
        for algo, label, conf_file in arms
    ]
    report = run_experiment(
        specs, args.out, episodes=args.episodes, workers=args.workers, ray_address=args.ray_address,
        eval_envs=args.eval_envs, long_route_episodes=args.long_route_episodes,
    )  # fmt: skip
    print((Path(args.out) / "comparison.md").read_text())
    for key in ("training_curves", "best_dsach"):
        if key in report:
            print(f"{key}: {report[key]}")
    print(f"wrote {Path(args.out) / 'comparison.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
