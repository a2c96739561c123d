"""Evaluation of a driving policy on held-out ``multilane-v0`` scenarios.

A *scenario* is one episode of ``multilane-v0`` reset with one seed. Held-out
scenarios use the seeds ``HELD_OUT_SEED_BASE + i`` (10_000_000, 10_000_001, ...);
the training-time evaluation callback uses ``VALIDATION_SEED_BASE + i``. Training
must use seeds below ``HELD_OUT_SEED_BASE``: SB3 and rl-zoo3 seed their training
envs with small integers (``seed + rank``), so this holds unless a user passes a
seed of ten million or more.

The pieces:

- :func:`evaluation_config` - the env config used for evaluation (no random
  reference redraws; optionally the paper's 12 km routes);
- :func:`rollout_episode` - one deterministic episode, one record per step;
- :func:`compute_metrics` - a pure function from per-step records to the metrics
  (arrival / collision / out-of-area / time-out rates, km driven, collisions per
  1000 km, speed and tracking errors, mean cost per step);
- :func:`evaluate_policy_scenarios` - all of the above over N scenarios, serially or
  over a process pool (``n_envs``), with identical results either way;
- :func:`main` - ``python -m sb3_dsach evaluate MODEL ...``.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import sys
import time
import zipfile
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from sb3_dsach.algorithms import ALGORITHMS, algorithm_class, algorithm_name
from sb3_dsach.reference_selection import CANDIDATES, ReferenceSelector

HELD_OUT_SEED_BASE = 10_000_000
VALIDATION_SEED_BASE = 11_000_000
ENV_ID = "multilane-v0"
LONG_ROUTE_LENGTH = 12_000.0  # m per scenario: 50 scenarios x 12 km = the paper's 600 km

# Per-step record columns, in CSV order.
STEP_FIELDS = (
    "episode",
    "seed",
    "step",
    "t",
    "x",
    "speed",
    "v_ref",
    "e_y",
    "e_phi",
    "e_v",
    "a_x",
    "delta",
    "reward",
    "cost",
    "event",
    "reference",
    "lane",
    "pref_left",
    "pref_keep",
    "pref_right",
    "n_vehicles",
    "crashed",
    "out_of_area",
    "arrived",
    "terminated",
    "truncated",
)
OUTCOMES = ("arrival", "collision", "out_of_area", "timeout")

__all__ = [
    "HELD_OUT_SEED_BASE",
    "LONG_ROUTE_LENGTH",
    "OUTCOMES",
    "STEP_FIELDS",
    "VALIDATION_SEED_BASE",
    "EvaluationResult",
    "compute_metrics",
    "episode_outcome",
    "evaluate_policy_scenarios",
    "evaluation_config",
    "format_metrics",
    "held_out_seeds",
    "load_model",
    "main",
    "rollout_episode",
    "write_results",
]

Agent = Any  # an SB3 model (has .predict) or a callable obs -> action


def held_out_seeds(n: int, base: int = HELD_OUT_SEED_BASE) -> list[int]:
    """The seeds of the first ``n`` held-out scenarios: ``base, base + 1, ...``."""
    if int(n) != n or n < 1:
        raise ValueError(f"number of episodes must be an integer >= 1, got {n!r}")
    return [int(base) + i for i in range(int(n))]


def evaluation_config(long_route: bool = False, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Env config for evaluation.

    Random reference redraws are off (the reference changes only through reference
    selection). ``long_route`` sets ``route_length`` to 12 km with as many junctions
    per km as the default scene and a ``duration`` that leaves room to start from
    standstill and follow slow traffic: twice the time the route takes at the lowest
    desired speed. ``overrides`` are applied last.
    """
    from sb3_dsach.envs.multilane import MultiLaneEnv

    default = MultiLaneEnv.default_config()
    config: dict[str, Any] = {"reference_redraw_rate": 0.0}
    if long_route:
        config["route_length"] = LONG_ROUTE_LENGTH
        if default.get("junctions"):
            # as many junctions as surely fit: the first within first_junction_range, then at most
            # junction_spacing[1] apart
            first = float(default.get("first_junction_range", (0.0, 0.0))[1])
            spacing = float(default.get("junction_spacing", (500.0, 500.0))[1])
            config["junctions"] = int((LONG_ROUTE_LENGTH - first) // spacing) + 1
        v_low = float(default.get("desired_speed_range", (8.0, 15.0))[0])
        config["duration"] = math.ceil(2.0 * LONG_ROUTE_LENGTH / max(v_low, 1.0))
    config.update(overrides or {})
    return config


# --------------------------------------------------------------------------- rollouts


def _as_action_fn(agent: Agent) -> Callable[[np.ndarray], np.ndarray]:
    if hasattr(agent, "predict"):
        return lambda obs: agent.predict(obs, deterministic=True)[0]
    if callable(agent):
        return agent
    raise TypeError(
        f"agent must be an SB3 model (with .predict) or a callable obs -> action, got {type(agent)!r}"
    )


def _info_float(info: dict[str, Any], key: str) -> float:
    if key not in info:
        raise KeyError(
            f"env info has no {key!r}: evaluation needs a multilane-v0 style env (keys: {sorted(info)})"
        )
    return float(info[key])


def rollout_episode(
    env: Any,
    agent: Agent,
    seed: int,
    episode: int = 0,
    selector: ReferenceSelector | None = None,
    max_steps: int | None = None,
    on_step: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run one deterministic episode from ``env.reset(seed=seed)``; one record per step.

    :param selector: when given, chooses the reference every ``selector.period`` steps
        and its latest preference values are logged in ``pref_left/keep/right``.
    :param max_steps: stop after this many steps (the episode then counts as a time-out).
    :param on_step: called with each step's record right after the step (progress bars, frames).
    """
    act = _as_action_fn(agent)
    obs, info = env.reset(seed=int(seed))
    dt = 1.0 / float(env.unwrapped.config.get("policy_frequency", 10))
    if selector is not None:
        selector.reset()
    records: list[dict[str, Any]] = []
    step = 0
    while True:
        if selector is not None:
            obs = selector.maybe_select(env, obs, str(info.get("reference", "keep")))
        action = act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        step += 1
        hit_limit = max_steps is not None and step >= max_steps
        values = selector.values if selector is not None else {k: None for k in CANDIDATES}
        records.append(
            {
                "episode": int(episode),
                "seed": int(seed),
                "step": step,
                "t": step * dt,
                "x": _info_float(info, "distance"),
                "speed": _info_float(info, "speed"),
                "v_ref": _info_float(info, "v_ref"),
                "e_y": _info_float(info, "e_y"),
                "e_phi": _info_float(info, "e_phi"),
                "e_v": _info_float(info, "e_v"),
                "a_x": _info_float(info, "a_x"),
                "delta": _info_float(info, "delta"),
                "reward": float(reward),
                "cost": _info_float(info, "cost"),
                "event": str(info.get("event", "normal")),
                "reference": str(info.get("reference", "")),
                "lane": int(info.get("lane", -1)),
                "pref_left": values["left"],
                "pref_keep": values["keep"],
                "pref_right": values["right"],
                "n_vehicles": int(getattr(env.unwrapped, "n_vehicles", -1)),
                "crashed": bool(info.get("crashed", False)),
                "out_of_area": bool(info.get("out_of_area", False)),
                "arrived": bool(info.get("arrived", False)),
                "terminated": bool(terminated),
                "truncated": bool(truncated or (hit_limit and not terminated)),
            }
        )
        if on_step is not None:
            on_step(records[-1])
        if terminated or truncated or hit_limit:
            return records


# --------------------------------------------------------------------------- metrics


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


def format_metrics(metrics: dict[str, Any]) -> str:
    """The summary table printed by ``evaluate``."""
    lines = []
    for key, label, fmt in _SUMMARY_ROWS:
        value = metrics[key]
        lines.append(f"  {label:<24} {'n/a' if value is None else fmt.format(value)}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- evaluation driver


@dataclass
class EvaluationResult:
    """Metrics (see :func:`compute_metrics`) and the per-step records, episode by episode."""

    metrics: dict[str, Any]
    records: list[dict[str, Any]] = field(repr=False)


def _make_env(env_id: str, config: dict[str, Any], render_mode: str | None = None) -> Any:
    import gymnasium as gym

    import sb3_dsach  # noqa: F401  (registers multilane-v0)

    return gym.make(env_id, config=config, render_mode=render_mode)


def _wants_selection(agent: Agent, reference_selection: bool) -> bool:
    return bool(reference_selection) and hasattr(agent, "policy")


# Process-pool worker state: one env and one agent per worker process.
_WORKER: dict[str, Any] = {}


def _worker_init(agent_blob: tuple[str, Any], env_id: str, config: dict[str, Any], selection: dict) -> None:
    import torch

    torch.set_num_threads(1)
    kind, payload = agent_blob
    agent = load_model(io.BytesIO(payload), algo=kind) if kind != "callable" else payload
    _WORKER["agent"] = agent
    _WORKER["env"] = _make_env(env_id, config)
    options = {k: v for k, v in selection.items() if k != "enabled"}
    _WORKER["selector"] = ReferenceSelector(agent, **options) if selection["enabled"] else None


def _worker_run(job: tuple[int, int, int | None]) -> list[dict[str, Any]]:
    episode, seed, max_steps = job
    return rollout_episode(_WORKER["env"], _WORKER["agent"], seed, episode, _WORKER["selector"], max_steps)


def _agent_blob(agent: Agent) -> tuple[str, Any]:
    """Something a spawned worker can rebuild the agent from."""
    if hasattr(agent, "save") and hasattr(agent, "policy"):
        buffer = io.BytesIO()
        agent.save(buffer)  # SB3 zip, without the replay buffer
        return (algorithm_name(agent), buffer.getvalue())
    return ("callable", agent)


def evaluate_policy_scenarios(
    agent: Agent,
    n_episodes: int = 50,
    env_id: str = ENV_ID,
    env_config: dict[str, Any] | None = None,
    seeds: Sequence[int] | None = None,
    reference_selection: bool = True,
    selection_period: int = 10,
    hysteresis: float = 0.01,
    cost_weight: float | None = None,
    n_envs: int = 1,
    max_steps: int | None = None,
    progress: bool = True,
    env: Any = None,
) -> EvaluationResult:
    """Run ``agent`` deterministically on held-out scenarios and compute the metrics.

    :param agent: an SB3 model, or a callable obs -> action (a scripted policy; it
        must be picklable when ``n_envs > 1``).
    :param seeds: one seed per episode; default :func:`held_out_seeds` (``n_episodes`` of them).
    :param env_config: env config; default :func:`evaluation_config` ().
    :param reference_selection: choose among the candidate references by the critics
        (needs an SB3 model; ignored for a callable agent).
    :param selection_period: decision period of the reference selection in steps.
    :param n_envs: number of worker processes (episodes are spread over them; the
        result is identical to the serial run).
    :param env: an existing env to reuse (serial only), e.g. the callback's eval env.
    """
    seeds = list(seeds) if seeds is not None else held_out_seeds(n_episodes)
    if len(seeds) == 0:
        raise ValueError("seeds is empty: evaluate at least one episode")
    if int(n_envs) != n_envs or n_envs < 1:
        raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
    config = dict(env_config) if env_config is not None else evaluation_config()
    selection = _wants_selection(agent, reference_selection)
    from tqdm.auto import tqdm

    bar = tqdm(total=len(seeds), unit="episode", desc="evaluate", disable=not progress, file=sys.stderr)
    per_episode: list[list[dict[str, Any]]] = []
    try:
        if n_envs == 1:
            own_env = env is None
            env = _make_env(env_id, config) if own_env else env
            selector = (
                ReferenceSelector(agent, selection_period, hysteresis, cost_weight) if selection else None
            )
            try:
                done_km = 0.0

                def show_distance(record: dict[str, Any]) -> None:
                    if record["step"] % 500 == 0:  # long routes: show progress inside the episode
                        bar.set_postfix(km=f"{done_km + record['x'] / 1000:.2f}")

                for episode, seed in enumerate(seeds):
                    records = rollout_episode(env, agent, seed, episode, selector, max_steps, show_distance)
                    per_episode.append(records)
                    done_km += records[-1]["x"] / 1000.0
                    bar.update(1)
                    bar.set_postfix(km=f"{done_km:.2f}")
            finally:
                if own_env:
                    env.close()
        else:
            import multiprocessing as mp

            options = {
                "enabled": selection,
                "period": selection_period,
                "hysteresis": hysteresis,
                "cost_weight": cost_weight,
            }
            jobs = [(episode, seed, max_steps) for episode, seed in enumerate(seeds)]
            with ProcessPoolExecutor(
                max_workers=min(int(n_envs), len(jobs)),
                mp_context=mp.get_context("spawn"),
                initializer=_worker_init,
                initargs=(_agent_blob(agent), env_id, config, options),
            ) as pool:
                for records in pool.map(_worker_run, jobs):
                    per_episode.append(records)
                    bar.update(1)
    finally:
        bar.close()
    records = [r for ep in per_episode for r in ep]
    return EvaluationResult(metrics=compute_metrics(records), records=records)


# --------------------------------------------------------------------------- models and files

def detect_algo(path: str | os.PathLike) -> str:
    """Guess the algorithm of a saved SB3 zip from the parameters it stores."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data").decode())
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise ValueError(f"{os.fspath(path)!r} is not a readable SB3 model zip ({exc})") from exc
    policy_module = str(data.get("policy_class", {}).get("__module__", ""))
    if any(k.startswith("lagrang") or k == "cost_limit" for k in data):
        return "dsaclag"
    if "harmonic_rho" in data:
        return "dsach"
    if policy_module.startswith("stable_baselines3.sac"):
        return "sac"
    if policy_module.startswith("sb3_dsach"):
        return "dsac"
    raise ValueError(
        f"cannot tell the algorithm of {os.fspath(path)!r} (policy module {policy_module!r}); pass --algo {'|'.join(ALGORITHMS)}"
    )


def load_model(path: Any, algo: str | None = None, device: str = "auto") -> Any:
    """Load a saved model for inference, without allocating its full replay buffer.

    :param path: a .zip path (or a file-like object holding one).
    :param algo: one of dsach, dsac, dsaclag, sac; default: detected from the file.
    """
    if isinstance(path, (str, os.PathLike)):
        path = os.fspath(path)
        if not os.path.exists(path) and os.path.exists(path + ".zip"):
            path = path + ".zip"
        if not os.path.exists(path):
            raise FileNotFoundError(f"model file {path!r} does not exist")
    if algo is None:
        if not isinstance(path, str):
            raise ValueError("algo is required when loading from a file object")
        algo = detect_algo(path)
    from sb3_dsach.loading import load_for_inference

    return load_for_inference(path, algorithm_class(algo), device=device)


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


# --------------------------------------------------------------------------- command line


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_dsach evaluate",
        description=(
            "Run a saved policy deterministically on held-out multilane-v0 scenarios "
            f"(seeds {HELD_OUT_SEED_BASE} + i) and write DIR/metrics.json and DIR/steps.csv."
        ),
    )
    parser.add_argument("model", nargs="?", help="saved model (.zip); or --pretrained")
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
        "--cost-weight", type=float, default=None, help="lambda in Q_r - lambda Q_c (default: model's)"
    )
    add_model_run_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def add_model_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``evaluate`` and ``record``: the model's algorithm, the scenarios, the CPU."""
    parser.add_argument(
        "--pretrained", action="store_true", help="run the DSAC-H agent shipped in sb3_dsach/pretrained/"
    )
    parser.add_argument("--algo", choices=sorted(ALGORITHMS), default=None, help="default: detected")
    parser.add_argument("--seed-base", type=int, default=HELD_OUT_SEED_BASE, help="first scenario seed")
    parser.add_argument(
        "--max-steps", type=int, default=None, help="cap on steps per episode (counts as time-out)"
    )
    parser.add_argument(
        "--env-config", type=json.loads, default=None, help="JSON dict of env config overrides"
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch CPU threads (default 1: fastest for one observation at a time)",
    )
    parser.add_argument("--device", default="auto")


def model_from_args(args: argparse.Namespace, parser: argparse.ArgumentParser) -> tuple[Any, str]:
    """The model that ``evaluate`` / ``record`` run (a file or ``--pretrained``) and its name."""
    if args.pretrained == (args.model is not None):
        parser.error("give either a model file or --pretrained (exactly one)")
    if args.pretrained:
        from sb3_dsach.pretrained import load_pretrained, pretrained_path

        if args.algo not in (None, "dsach"):
            parser.error(f"--pretrained is a dsach model, got --algo {args.algo}")
        return load_pretrained(args.device), os.fspath(pretrained_path())
    return load_model(args.model, args.algo, args.device), os.fspath(args.model)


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
    model, model_name = model_from_args(args, parser)
    config = evaluation_config(args.long_route, args.env_config)
    start = time.time()
    result = evaluate_policy_scenarios(
        model,
        seeds=held_out_seeds(args.episodes, args.seed_base),
        env_config=config,
        reference_selection=not args.no_reference_selection,
        selection_period=args.selection_period,
        hysteresis=args.hysteresis,
        cost_weight=args.cost_weight,
        n_envs=args.n_envs,
        max_steps=args.max_steps,
        progress=not args.no_progress,
    )
    extra = {
        "model": model_name,
        "algo": algorithm_name(model),
        "seeds": [held_out_seeds(args.episodes, args.seed_base)[0], args.seed_base + args.episodes - 1],
        "reference_selection": not args.no_reference_selection,
        "env_config": config,
        "wall_time_s": round(time.time() - start, 2),
    }
    paths = write_results(result, args.out, extra)
    print(f"Evaluation of {model_name} on {args.episodes} held-out scenarios:")
    print(format_metrics(result.metrics))
    print(f"wrote {paths['metrics']} and {paths['steps']}")
    return 0
