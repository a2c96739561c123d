"""An evaluation's files: ``metrics.json`` and ``steps.csv``."""

from __future__ import annotations

import csv
import json
import os
from typing import TYPE_CHECKING

import numpy as np

from sb3_dsach.workflow.evaluation.rollout import STEP_FIELDS

if TYPE_CHECKING:  # pragma: no cover
    from sb3_dsach.workflow.evaluation.runner import EvaluationResult


def write_results(result: EvaluationResult, out_dir: str | os.PathLike, extra: dict | None = None) -> dict:
    """Write ``out_dir/metrics.json`` and ``out_dir/steps.csv``; returns their paths."""
    os.makedirs(out_dir, exist_ok=True)
    metrics_path = os.path.join(out_dir, "metrics.json")
    steps_path = os.path.join(out_dir, "steps.csv")
    with open(metrics_path, "w") as fh:
        json.dump({**(extra or {}), **result.metrics}, fh, indent=2)
        fh.write("\n")
    with open(steps_path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(STEP_FIELDS))
        writer.writeheader()
        for rec in result.records:
            writer.writerow({k: ("" if rec[k] is None else rec[k]) for k in STEP_FIELDS})
    return {"metrics": metrics_path, "steps": steps_path}


def read_steps(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Columns of a ``steps.csv`` as float arrays (numeric columns) or string arrays."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{os.fspath(path)!r} has no step records")
    columns: dict[str, np.ndarray] = {}
    for key in rows[0]:
        raw = [row[key] for row in rows]
        try:
            columns[key] = np.array([float(v) if v != "" else np.nan for v in raw])
        except ValueError:
            columns[key] = np.array(raw)
    return columns

