"""Figures from training logs and evaluation records (matplotlib PNGs).

- :func:`plot_training_curves`: arrival and collision rate vs environment steps for
  several runs (``<run>/eval_curve.csv`` written by
  :class:`sb3_dsach.workflow.callbacks.ScenarioEvalCallback`); runs sharing a label are seeds
  of one method: their mean is drawn with a min-max band (or mean +- std).
- :func:`plot_statistics`: the paper's statistics figures from an evaluation's
  ``steps.csv``: histograms (probability density) of lateral and heading tracking
  error, longitudinal acceleration and steering angle, and 2-D histograms of
  acceleration vs speed and steering angle vs heading error.

Command line: ``python -m sb3_dsach plot curves RUN_DIR... --labels ... --out FILE``
and ``python -m sb3_dsach plot stats EVAL_DIR --out DIR``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
from collections.abc import Sequence
from typing import Union

import numpy as np

__all__ = [
    "DIAGNOSTICS",
    "STAT_FIGURES",
    "group_curves",
    "main",
    "plot_statistics",
    "plot_training_curves",
    "plot_training_diagnostics",
    "read_eval_curve",
    "read_progress",
]

PathLike = Union[str, os.PathLike]

# file name -> (column, scale, x label, density unit, title) for the 1-D histograms
_HISTOGRAMS = {
    "stats_lateral_error.png": (
        "e_y",
        1.0,
        "lateral tracking error $e_y$ [m]",
        "1/m",
        "Lateral position tracking error",
    ),
    "stats_heading_error.png": (
        "e_phi",
        180.0 / np.pi,
        "heading tracking error $e_\\varphi$ [deg]",
        "1/deg",
        "Heading angle tracking error",
    ),
    "stats_acceleration.png": (
        "a_x",
        1.0,
        "longitudinal acceleration $a_x$ [m/s$^2$]",
        "s$^2$/m",
        "Longitudinal acceleration",
    ),
    "stats_steering.png": (
        "delta",
        180.0 / np.pi,
        "front-wheel steering angle $\\delta$ [deg]",
        "1/deg",
        "Front-wheel steering angle",
    ),
}
# file name -> ((x column, scale, label), (y column, scale, label), density unit, title)
_JOINT = {
    "stats_acceleration_vs_speed.png": (
        ("speed", 1.0, "ego speed $v$ [m/s]"),
        ("a_x", 1.0, "longitudinal acceleration $a_x$ [m/s$^2$]"),
        "s$^3$/m$^2$",
        "Joint distribution: acceleration vs speed",
    ),
    "stats_steering_vs_heading_error.png": (
        ("e_phi", 180.0 / np.pi, "heading tracking error $e_\\varphi$ [deg]"),
        ("delta", 180.0 / np.pi, "front-wheel steering angle $\\delta$ [deg]"),
        "1/deg$^2$",
        "Joint distribution: steering vs heading error",
    ),
}
STAT_FIGURES = (*_HISTOGRAMS, *_JOINT, "stats_overview.png")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# --------------------------------------------------------------------------- training curves


def _read_run_csv(path: PathLike, name: str, hint: str) -> tuple[str, list[dict[str, str]]]:
    """Rows of ``name`` in a run directory (or of the csv file ``path`` itself)."""
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, name)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no {name} at {path!r} ({hint})")
    with open(path, newline="") as fh:
        return path, list(csv.DictReader(fh))


def read_eval_curve(path: PathLike) -> dict[str, np.ndarray]:
    """Columns of an ``eval_curve.csv`` (a run directory or the file itself), sorted by timesteps."""
    path, rows = _read_run_csv(path, "eval_curve.csv", "run training with ScenarioEvalCallback")
    if not rows:
        raise ValueError(f"{path!r} has no evaluation rows yet")
    for key in ("timesteps", "arrival_rate", "collision_rate"):
        if key not in rows[0]:
            raise ValueError(f"{path!r} has no {key!r} column (columns: {list(rows[0])})")
    columns = {key: np.array([float(row[key]) for row in rows]) for key in rows[0] if key != "wall_time"}
    order = np.argsort(columns["timesteps"], kind="stable")
    return {key: value[order] for key, value in columns.items()}


def group_curves(
    curves: Sequence[dict[str, np.ndarray]], labels: Sequence[str], key: str, band: str = "minmax"
) -> dict[str, dict[str, np.ndarray]]:
    """Mean and spread of ``key`` over the runs of each label, on a common step grid.

    Runs of one label are interpolated (linearly) onto the union of their evaluation
    steps, restricted to the range all of them cover. Returns, per label,
    ``{"steps", "mean", "low", "high", "n_runs"}``; ``band`` is "minmax" or "std".
    """
    if len(curves) != len(labels):
        raise ValueError(f"{len(curves)} runs but {len(labels)} labels: give one label per run")
    if band not in ("minmax", "std"):
        raise ValueError(f"band must be 'minmax' or 'std', got {band!r}")
    out: dict[str, dict[str, np.ndarray]] = {}
    for label in dict.fromkeys(labels):
        runs = [c for c, lab in zip(curves, labels) if lab == label]
        start = max(r["timesteps"][0] for r in runs)
        stop = min(r["timesteps"][-1] for r in runs)
        grid = np.unique(np.concatenate([r["timesteps"] for r in runs]))
        grid = grid[(grid >= start) & (grid <= stop)]
        values = np.stack([np.interp(grid, r["timesteps"], r[key]) for r in runs])
        mean = values.mean(axis=0)
        if band == "minmax":
            low, high = values.min(axis=0), values.max(axis=0)
        else:
            std = values.std(axis=0)
            low, high = mean - std, mean + std
        out[label] = {"steps": grid, "mean": mean, "low": low, "high": high, "n_runs": np.array(len(runs))}
    return out


def training_curves_figure(
    curves: Sequence[dict[str, np.ndarray]],
    labels: Sequence[str],
    band: str = "minmax",
    title: str | None = None,
):
    """The figure of ``plot_training_curves`` from curves already read (``read_eval_curve``).

    One legend for both panels, below them, so that it covers no curve however many arms there are.
    """
    if not curves:
        raise ValueError("no runs to plot: give at least one eval_curve.csv")
    plt = _pyplot()
    groups = {key: group_curves(curves, labels, key, band) for key in ("arrival_rate", "collision_rate")}
    n_entries = sum(1 + (int(g["n_runs"]) > 1) for g in groups["arrival_rate"].values())
    ncols = 2 if n_entries > 4 else n_entries
    legend_rows = -(-n_entries // ncols)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2 + 0.22 * legend_rows), layout="constrained")
    band_name = "min-max" if band == "minmax" else "$\\pm$1 std"
    for ax, (key, name) in zip(
        axes, (("arrival_rate", "Arrival rate"), ("collision_rate", "Collision rate"))
    ):
        for i, (label, g) in enumerate(groups[key].items()):
            color = f"C{i}"
            n = int(g["n_runs"])
            ax.plot(
                g["steps"],
                g["mean"],
                color=color,
                lw=2,
                marker="o" if len(g["steps"]) < 30 else None,
                ms=3,
                label=f"{label} (mean of {n} run{'s' if n > 1 else ''})",
            )
            if n > 1:
                ax.fill_between(
                    g["steps"], g["low"], g["high"], color=color, alpha=0.2, label=f"{label} {band_name}"
                )
        ax.set_xlabel("environment steps")
        ax.set_ylabel(f"{name.lower()} [fraction of episodes]")
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(f"{name} on validation scenarios (held out)")
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=ncols, fontsize=8)
    fig.suptitle(title or "Training curves (evaluation during training)")
    return fig


def plot_training_curves(
    run_dirs: Sequence[PathLike],
    labels: Sequence[str] | None = None,
    out: PathLike = "training_curves.png",
    band: str = "minmax",
    title: str | None = None,
) -> str:
    """Arrival rate and collision rate vs environment steps, one line (+ band) per label."""
    plt = _pyplot()
    labels = list(labels) if labels else [os.path.basename(os.path.normpath(os.fspath(d))) for d in run_dirs]
    fig = training_curves_figure([read_eval_curve(d) for d in run_dirs], labels, band, title)
    out = os.fspath(out)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


# --------------------------------------------------------------------------- training diagnostics

#: ``progress.csv`` columns of the diagnostics figure, with their panel titles
DIAGNOSTICS = (
    ("train/grad_cosine", "cos(g_r, g_c)"),
    ("train/conflict_fraction", "fraction of actor steps in conflict"),
    ("train/harmonic_w", "dual weight w*"),
    ("train/q_reward", "Q_r (batch mean)"),
    ("train/q_cost", "Q_c (batch mean)"),
    ("train/lagrange_multiplier", "Lagrange multiplier (DSACLag)"),
)


def read_progress(path: PathLike, keys: Sequence[str]) -> dict[str, np.ndarray]:
    """The given columns of an SB3 ``progress.csv`` against ``time/total_timesteps``.

    Returns ``{key: array of shape (2, n)}`` (steps, values; the rows where the key is logged)
    for the keys present in the file.
    """
    path, rows = _read_run_csv(path, "progress.csv", "SB3's csv logger writes it")
    if not rows or "time/total_timesteps" not in rows[0]:
        raise ValueError(f"{path!r} has no time/total_timesteps column")
    out: dict[str, np.ndarray] = {}
    for key in keys:
        if key not in rows[0]:
            continue
        pairs = [
            (float(r["time/total_timesteps"]), float(r[key]))
            for r in rows
            if r.get(key) not in (None, "") and r.get("time/total_timesteps") not in (None, "")
        ]
        if pairs:
            out[key] = np.array(pairs, dtype=float).T
    return out


def _smooth(steps: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Bin means of ``values`` on ``grid`` bins (NaN where a bin is empty)."""
    idx = np.digitize(steps, grid) - 1
    out = np.full(len(grid) - 1, np.nan)
    for i in range(len(grid) - 1):
        sel = values[idx == i]
        if sel.size:
            out[i] = sel.mean()
    return out


def plot_training_diagnostics(
    run_dirs: Sequence[PathLike],
    labels: Sequence[str] | None = None,
    out: PathLike = "training_diagnostics.png",
    bins: int = 40,
) -> str:
    """The harmonic gradient's statistics and the critics' values vs environment steps.

    One panel per :data:`DIAGNOSTICS` column that some run logged; one line per run
    (bin means over ``bins`` step intervals), coloured by label.
    """
    plt = _pyplot()
    labels = list(labels) if labels else [os.path.basename(os.path.normpath(os.fspath(d))) for d in run_dirs]
    if len(labels) != len(run_dirs):
        raise ValueError(f"{len(run_dirs)} runs but {len(labels)} labels: give one label per run")
    keys = [k for k, _ in DIAGNOSTICS]
    data = [read_progress(d, keys) for d in run_dirs]
    present = [(k, t) for k, t in DIAGNOSTICS if any(k in d for d in data)]
    if not present:
        raise ValueError(f"none of {keys} is logged in {[os.fspath(d) for d in run_dirs]}")
    ncols = min(3, len(present))
    nrows = -(-len(present) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.4 * nrows), constrained_layout=True, squeeze=False)
    colors = {label: f"C{i}" for i, label in enumerate(dict.fromkeys(labels))}
    for ax, (key, title) in zip(axes.flat, present):
        seen: set[str] = set()
        for label, run in zip(labels, data):
            if key not in run:
                continue
            steps, values = run[key]
            grid = np.linspace(steps.min(), steps.max() + 1, bins + 1)
            centres = 0.5 * (grid[1:] + grid[:-1])
            ax.plot(centres, _smooth(steps, values, grid), color=colors[label], lw=1.5, alpha=0.85,
                    label=label if label not in seen else None)  # fmt: skip
            seen.add(label)
        ax.set_title(title)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
        if key == "train/grad_cosine":
            ax.axhline(0.0, color="k", lw=0.8)
        low, high = ax.get_ylim()
        if key.startswith("train/q_") and max(abs(low), abs(high)) > 2000:
            ax.set_yscale("symlog", linthresh=100.0)  # one diverging run would flatten the others
            ax.set_title(f"{title}, symlog scale")
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[len(present) :]:
        ax.axis("off")
    fig.suptitle("Training diagnostics (bin means of the logged values; one line per run)")
    out = os.fspath(out)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


# --------------------------------------------------------------------------- statistics figures


def _load_steps(eval_dir: PathLike) -> tuple[dict[str, np.ndarray], str]:
    from sb3_dsach.workflow.evaluation import read_steps

    eval_dir = os.fspath(eval_dir)
    steps_path = os.path.join(eval_dir, "steps.csv") if os.path.isdir(eval_dir) else eval_dir
    if not os.path.isfile(steps_path):
        raise FileNotFoundError(
            f"no steps.csv at {steps_path!r} (run `python -m sb3_dsach evaluate ... --out DIR`)"
        )
    columns = read_steps(steps_path)
    metrics_path = os.path.join(os.path.dirname(steps_path), "metrics.json")
    subtitle = f"{len(columns['step'])} steps"
    if os.path.isfile(metrics_path):
        with open(metrics_path) as fh:
            metrics = json.load(fh)
        subtitle = f"{metrics['episodes']} held-out scenarios, {metrics['km_driven']:.1f} km, {subtitle}"
    return columns, subtitle


def _hist(ax, values: np.ndarray, xlabel: str, unit: str, title: str, bins: int = 60) -> None:
    ax.hist(
        values,
        bins=bins,
        density=True,
        color="C0",
        alpha=0.85,
        label=f"mean {values.mean():.3g}, std {values.std():.3g}\np95 |.| {np.percentile(np.abs(values), 95):.3g}",
    )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"probability density [{unit}]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, title=f"{len(values)} steps", title_fontsize=8)


def _hist2d(
    fig, ax, x: np.ndarray, y: np.ndarray, xlabel: str, ylabel: str, unit: str, title: str, bins: int = 50
) -> None:
    from matplotlib.colors import LogNorm

    _, _, _, image = ax.hist2d(x, y, bins=bins, density=True, cmap="viridis", norm=LogNorm(), cmin=1e-12)
    ax.plot([], [], "s", color="gold", label=f"{len(x)} steps (log colour scale)")
    fig.colorbar(image, ax=ax, label=f"probability density [{unit}]")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)


def plot_statistics(eval_dir: PathLike, out_dir: PathLike | None = None) -> list[str]:
    """The paper's statistics figures from ``eval_dir/steps.csv``; one PNG each plus an overview.

    Returns the written paths (:data:`STAT_FIGURES` under ``out_dir``, default ``eval_dir``).
    """
    plt = _pyplot()
    columns, subtitle = _load_steps(eval_dir)
    out_dir = os.fspath(out_dir if out_dir is not None else eval_dir)
    os.makedirs(out_dir, exist_ok=True)
    for key in ("e_y", "e_phi", "a_x", "delta", "speed"):
        if key not in columns or not np.all(np.isfinite(columns[key])):
            raise ValueError(f"steps.csv column {key!r} is missing or not finite")
    written = []
    overview, axes = plt.subplots(2, 3, figsize=(16, 9), constrained_layout=True)
    for ax, (name, (key, scale, xlabel, unit, title)) in zip(axes.flat[:4], _HISTOGRAMS.items()):
        fig, single = plt.subplots(figsize=(6, 4.2), constrained_layout=True)
        for target in (single, ax):
            _hist(target, columns[key] * scale, xlabel, unit, title)
        fig.suptitle(subtitle, fontsize=9)
        fig.savefig(os.path.join(out_dir, name), dpi=120)
        plt.close(fig)
        written.append(os.path.join(out_dir, name))
    for ax, (name, ((kx, sx, lx), (ky, sy, ly), unit, title)) in zip(axes.flat[4:], _JOINT.items()):
        fig, single = plt.subplots(figsize=(6.5, 4.8), constrained_layout=True)
        for f, target in ((fig, single), (overview, ax)):
            _hist2d(f, target, columns[kx] * sx, columns[ky] * sy, lx, ly, unit, title)
        fig.suptitle(subtitle, fontsize=9)
        fig.savefig(os.path.join(out_dir, name), dpi=120)
        plt.close(fig)
        written.append(os.path.join(out_dir, name))
    overview.suptitle(f"Driving statistics on held-out scenarios ({subtitle})")
    overview_path = os.path.join(out_dir, "stats_overview.png")
    overview.savefig(overview_path, dpi=100)
    plt.close(overview)
    written.append(overview_path)
    return written


# --------------------------------------------------------------------------- command line


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sb3-dsach plot", description="Figures as PNG files.")
    sub = parser.add_subparsers(dest="figure", required=True)
    curves = sub.add_parser("curves", help="arrival / collision rate vs env steps from runs' eval_curve.csv")
    curves.add_argument("runs", nargs="+", help="run directories (containing eval_curve.csv) or csv files")
    curves.add_argument(
        "--labels", nargs="+", default=None, help="one label per run; equal labels = seeds of one method"
    )
    curves.add_argument("--out", required=True, help="output PNG file")
    curves.add_argument("--band", choices=["minmax", "std"], default="minmax", help="spread over seeds")
    curves.add_argument("--title", default=None)
    diag = sub.add_parser("diagnostics", help="gradient conflict, w*, Q_r, Q_c, multiplier vs env steps (progress.csv)")
    diag.add_argument("runs", nargs="+", help="run directories (containing progress.csv)")
    diag.add_argument("--labels", nargs="+", default=None, help="one label per run")
    diag.add_argument("--out", required=True, help="output PNG file")
    stats = sub.add_parser("stats", help="histograms and joint distributions from an evaluation's steps.csv")
    stats.add_argument(
        "eval_dir", help="directory written by `python -m sb3_dsach evaluate` (or its steps.csv)"
    )
    stats.add_argument("--out", default=None, help="output directory (default: EVAL_DIR)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sb3_dsach plot curves|stats ...``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.figure == "curves":
        if args.labels is not None and len(args.labels) != len(args.runs):
            parser.error(f"--labels has {len(args.labels)} entries for {len(args.runs)} runs")
        print(f"wrote {plot_training_curves(args.runs, args.labels, args.out, args.band, args.title)}")
    elif args.figure == "diagnostics":
        if args.labels is not None and len(args.labels) != len(args.runs):
            parser.error(f"--labels has {len(args.labels)} entries for {len(args.runs)} runs")
        print(f"wrote {plot_training_diagnostics(args.runs, args.labels, args.out)}")
    else:
        for path in plot_statistics(args.eval_dir, args.out):
            print(f"wrote {path}")
    return 0
