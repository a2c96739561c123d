"""Figures from synthetic training curves and evaluation records: files exist and are non-trivial."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from sb3_dsach.workflow.evaluation import EvaluationResult, compute_metrics, write_results
from sb3_dsach.workflow.plots import (
    STAT_FIGURES,
    group_curves,
    main,
    plot_statistics,
    plot_training_curves,
    read_eval_curve,
    training_curves_figure,
)


def write_curve(path, steps, arrival, collision):
    path.mkdir(parents=True, exist_ok=True)
    with open(path / "eval_curve.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["timesteps", "arrival_rate", "collision_rate", "out_of_area_rate"])
        writer.writerows(zip(steps, arrival, collision, np.zeros(len(steps))))


def test_group_curves_mean_and_band_on_common_grid(tmp_path):
    write_curve(tmp_path / "a0", [0, 10, 20], [0.0, 0.5, 1.0], [1.0, 0.5, 0.0])
    write_curve(tmp_path / "a1", [0, 20], [0.2, 0.6], [0.8, 0.2])  # interpolated at 10 -> 0.4
    write_curve(tmp_path / "b0", [0, 30], [0.0, 0.3], [0.0, 0.0])
    curves = [read_eval_curve(tmp_path / d) for d in ("a0", "a1", "b0")]
    groups = group_curves(curves, ["A", "A", "B"], "arrival_rate")
    assert list(groups) == ["A", "B"]
    np.testing.assert_allclose(groups["A"]["steps"], [0, 10, 20])
    np.testing.assert_allclose(groups["A"]["mean"], [0.1, 0.45, 0.8])
    np.testing.assert_allclose(groups["A"]["low"], [0.0, 0.4, 0.6])
    np.testing.assert_allclose(groups["A"]["high"], [0.2, 0.5, 1.0])
    assert int(groups["A"]["n_runs"]) == 2 and int(groups["B"]["n_runs"]) == 1
    std = group_curves(curves, ["A", "A", "B"], "arrival_rate", band="std")
    np.testing.assert_allclose(std["A"]["high"] - std["A"]["mean"], [0.1, 0.05, 0.2])
    with pytest.raises(ValueError, match="one label per run"):
        group_curves(curves, ["A"], "arrival_rate")


def test_training_curves_png(tmp_path):
    rng = np.random.default_rng(0)
    runs, labels = [], []
    for label in ("DSAC", "DSAC-H"):
        for seed in range(2):
            steps = np.arange(0, 50_001, 5_000)
            write_curve(
                tmp_path / f"{label}_{seed}",
                steps,
                rng.uniform(0, 1, steps.size),
                rng.uniform(0, 1, steps.size),
            )
            runs.append(tmp_path / f"{label}_{seed}")
            labels.append(label)
    out = tmp_path / "fig" / "curves.png"
    assert main(["curves", *map(str, runs), "--labels", *labels, "--out", str(out)]) == 0
    assert out.stat().st_size > 20_000
    with pytest.raises(SystemExit):
        main(["curves", str(runs[0]), str(runs[1]), "--labels", "x", "--out", str(out)])
    with pytest.raises(FileNotFoundError, match="eval_curve.csv"):
        plot_training_curves([tmp_path / "missing"], None, out)


def test_training_curves_one_legend_below_the_panels(tmp_path):
    """Many arms: one figure legend outside both panels (none inside a panel), one entry per line
    and per band, and the figure taller by the legend's rows."""
    labels = [f"arm {i}" for i in range(5) for _ in range(2)]
    curves = []
    for i in range(len(labels)):
        write_curve(tmp_path / f"r{i}", [0, 10, 20], [0.1 * (i % 3)] * 3, [0.0, 0.1, 0.2])
        curves.append(read_eval_curve(tmp_path / f"r{i}"))
    import matplotlib.pyplot

    fig = training_curves_figure(curves, labels)
    try:
        assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
        assert len(fig.legends[0].get_texts()) == 10  # 5 means + 5 min-max bands
        fig.canvas.draw()
        legend_box = fig.legends[0].get_window_extent()
        for ax in fig.axes:  # below the panels, their tick labels and axis labels
            assert legend_box.y1 <= ax.get_tightbbox(fig.canvas.get_renderer()).y0
        assert fig.get_figheight() > 4.2
    finally:
        matplotlib.pyplot.close(fig)
    with pytest.raises(ValueError, match="no runs to plot"):
        training_curves_figure([], [])


def synthetic_eval(tmp_path, n_steps=600):
    rng = np.random.default_rng(1)
    records = []
    for step in range(1, n_steps + 1):
        e_phi = rng.normal(0, 0.01)
        records.append(
            {
                "episode": 0,
                "seed": 0,
                "step": step,
                "t": 0.1 * step,
                "x": float(step),
                "speed": 10 + rng.normal(),
                "v_ref": 10.0,
                "e_y": rng.normal(0, 0.1),
                "e_phi": e_phi,
                "e_v": rng.normal(),
                "a_x": rng.uniform(-1, 0.8),
                "delta": -0.5 * e_phi,
                "reward": 1.0,
                "cost": 0.0,
                "event": "normal",
                "reference": "keep",
                "lane": 1,
                "pref_left": None,
                "pref_keep": None,
                "pref_right": None,
                "shielded": False,
                "n_vehicles": 0,
                "crashed": False,
                "out_of_area": False,
                "arrived": step == n_steps,
                "terminated": step == n_steps,
                "truncated": False,
            }
        )
    write_results(EvaluationResult(compute_metrics(records), records), tmp_path / "eval")
    return tmp_path / "eval"


def test_statistics_figures(tmp_path):
    eval_dir = synthetic_eval(tmp_path)
    paths = plot_statistics(eval_dir, tmp_path / "figs")
    assert [p.rsplit("/", 1)[1] for p in paths] == list(STAT_FIGURES)
    import matplotlib.image

    for path in paths:
        image = matplotlib.image.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 500
        assert image[..., :3].std() > 0.05, f"{path} looks blank"


def test_statistics_rejects_non_finite_columns(tmp_path):
    eval_dir = synthetic_eval(tmp_path, n_steps=20)
    text = (eval_dir / "steps.csv").read_text().splitlines()
    header = text[0].split(",")
    row = text[1].split(",")
    row[header.index("a_x")] = "nan"
    (eval_dir / "steps.csv").write_text("\n".join([text[0], ",".join(row), *text[2:]]) + "\n")
    with pytest.raises(ValueError, match="a_x"):
        plot_statistics(eval_dir, tmp_path / "figs")


def _write_progress(path, rows):
    keys = sorted({k for r in rows for k in r})
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        for r in rows:
            writer.writerow({k: r.get(k, "") for k in keys})


def test_training_diagnostics_png_from_progress_csv(tmp_path):
    import matplotlib.image

    from sb3_dsach.workflow.plots import plot_training_diagnostics, read_progress

    for name, extra in (("dsach", "train/harmonic_w"), ("lag", "train/lagrange_multiplier")):
        run = tmp_path / name
        run.mkdir()
        rows = [{"time/total_timesteps": 100 * i, "train/grad_cosine": -0.5, "train/q_cost": float(i), extra: 0.1 * i,
                 "train/q_reward": -100.0 * i if name == "lag" else float(i)}  # a diverging run: symlog panel
                for i in range(1, 60)]  # fmt: skip
        rows.insert(3, {"time/total_timesteps": "", "train/grad_cosine": 0.3})  # a row without steps is skipped
        _write_progress(run / "progress.csv", rows)
    data = read_progress(tmp_path / "dsach", ["train/grad_cosine", "train/absent"])
    assert set(data) == {"train/grad_cosine"} and data["train/grad_cosine"].shape == (2, 59)
    assert (data["train/grad_cosine"][1] == -0.5).all()
    out = plot_training_diagnostics([tmp_path / "dsach", tmp_path / "lag"], ["DSAC-H", "DSACLag"], tmp_path / "d.png")
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 300 and image.shape[1] > 900 and image[..., :3].std() > 0.05
    with pytest.raises(ValueError, match="labels"):
        plot_training_diagnostics([tmp_path / "dsach"], ["a", "b"], tmp_path / "x.png")
    with pytest.raises(FileNotFoundError, match="progress.csv"):
        read_progress(tmp_path / "nowhere", ["train/q_cost"])
