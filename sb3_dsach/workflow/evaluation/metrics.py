"""Metrics of evaluation episodes: a pure function from per-step records to rates, km and errors."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

OUTCOMES = ("arrival", "collision", "out_of_area", "timeout")


def episode_outcome(last: dict[str, Any]) -> str:
    """Outcome of an episode from its last record: collision, out_of_area, arrival or timeout.

    A collision or leaving the area counts even if the route end was reached on the same step.
    """
    if last["crashed"]:
        return "collision"
    if last["out_of_area"]:
        return "out_of_area"
    if last["arrived"]:
        return "arrival"
    if last["truncated"]:
        return "timeout"
    raise ValueError(
        f"episode {last['episode']} (seed {last['seed']}) ended at step {last['step']} without collision, "
        "out-of-area, arrival or truncation: the records are incomplete"
    )


def _split_episodes(records: Sequence[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    episodes: list[list[dict[str, Any]]] = []
    for rec in records:
        if not episodes or episodes[-1][-1]["episode"] != rec["episode"]:
            episodes.append([])
        episodes[-1].append(rec)
    ids = [ep[0]["episode"] for ep in episodes]
    if len(set(ids)) != len(ids):
        raise ValueError(f"records of an episode are not contiguous (episode ids in order: {ids})")
    return episodes


def _p95(values: np.ndarray) -> float:
    return float(np.percentile(values, 95.0))


def compute_metrics(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Metrics of a set of evaluation episodes from their per-step records.

    Records of one episode are contiguous and share ``episode``; each has the
    :data:`STEP_FIELDS` (``x`` is the cumulative distance along the route in m).
    Rates are fractions of episodes; tracking errors are over all steps (m, rad,
    m/s); ``collisions_per_1000km`` is ``None`` when no distance was driven.
    """
    if len(records) == 0:
        raise ValueError("no records: evaluate at least one episode")
    episodes = _split_episodes(records)
    outcomes = [episode_outcome(ep[-1]) for ep in episodes]
    n = len(episodes)
    km = sum(max(float(ep[-1]["x"]), 0.0) for ep in episodes) / 1000.0
    n_collisions = outcomes.count("collision")

    def column(name: str) -> np.ndarray:
        col = np.array([float(r[name]) for r in records], dtype=np.float64)
        if not np.all(np.isfinite(col)):
            bad = next(r for r in records if not math.isfinite(float(r[name])))
            raise ValueError(
                f"non-finite {name}={bad[name]!r} in episode {bad['episode']} step {bad['step']}"
            )
        return col

    speed, e_v, e_y, e_phi, cost = (column(k) for k in ("speed", "e_v", "e_y", "e_phi", "cost"))
    metrics: dict[str, Any] = {
        "episodes": n,
        "steps": len(records),
        **{f"{o}_rate": outcomes.count(o) / n for o in OUTCOMES},
        "collisions": n_collisions,
        "km_driven": km,
        "collisions_per_1000km": (1000.0 * n_collisions / km) if km > 0 else None,
        "mean_speed": float(speed.mean()),
        "mean_abs_speed_error": float(np.abs(e_v).mean()),
        "mean_abs_lateral_error": float(np.abs(e_y).mean()),
        "p95_abs_lateral_error": _p95(np.abs(e_y)),
        "mean_abs_heading_error": float(np.abs(e_phi).mean()),
        "p95_abs_heading_error": _p95(np.abs(e_phi)),
        "mean_cost_per_step": float(cost.mean()),
        "shielded_step_share": float(np.mean([bool(r.get("shielded", False)) for r in records])),
        "mean_episode_return": float(np.mean([sum(float(r["reward"]) for r in ep) for ep in episodes])),
    }
    metrics["per_episode"] = [
        {
            "episode": int(ep[0]["episode"]),
            "seed": int(ep[0]["seed"]),
            "outcome": outcome,
            "steps": len(ep),
            "distance_m": float(ep[-1]["x"]),
            "cost": float(sum(float(r["cost"]) for r in ep)),
            "lane_changes": sum(1 for a, b in zip(ep, ep[1:]) if b["lane"] != a["lane"]),
        }
        for ep, outcome in zip(episodes, outcomes)
    ]
    return metrics


_SUMMARY_ROWS = (
    ("episodes", "episodes", "{:d}"),
    ("arrival_rate", "arrival rate", "{:.3f}"),
    ("collision_rate", "collision rate", "{:.3f}"),
    ("out_of_area_rate", "out-of-area rate", "{:.3f}"),
    ("timeout_rate", "time-out rate", "{:.3f}"),
    ("km_driven", "km driven", "{:.2f}"),
    ("collisions_per_1000km", "collisions / 1000 km", "{:.2f}"),
    ("mean_speed", "mean speed [m/s]", "{:.2f}"),
    ("mean_abs_speed_error", "mean |e_v| [m/s]", "{:.3f}"),
    ("mean_abs_lateral_error", "mean |e_y| [m]", "{:.3f}"),
    ("p95_abs_lateral_error", "p95 |e_y| [m]", "{:.3f}"),
    ("mean_abs_heading_error", "mean |e_phi| [rad]", "{:.4f}"),
    ("p95_abs_heading_error", "p95 |e_phi| [rad]", "{:.4f}"),
    ("mean_cost_per_step", "mean cost / step", "{:.4f}"),
)


def format_metrics(metrics: dict[str, Any], shielded: bool = False) -> str:
    """The summary table printed by ``evaluate`` (``shielded``: with the share of shielded steps)."""
    lines = []
    rows = _SUMMARY_ROWS + ((("shielded_step_share", "shielded steps", "{:.3f}"),) if shielded else ())
    for key, label, fmt in rows:
        value = metrics[key]
        lines.append(f"  {label:<24} {'n/a' if value is None else fmt.format(value)}")
    return "\n".join(lines)
