"""Evaluation of a policy on held-out ``multilane-v0`` scenarios, serially or over a process pool.

:func:`evaluate_policy_scenarios` runs :func:`~sb3_dsach.workflow.evaluation.rollout.rollout_episode`
over N scenarios (``n_envs`` worker processes give results identical to the serial run) and
computes :func:`~sb3_dsach.workflow.evaluation.metrics.compute_metrics`.
"""

from __future__ import annotations

import io
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from sb3_dsach.workflow.cost_shield import CostShield
from sb3_dsach.workflow.evaluation.metrics import compute_metrics
from sb3_dsach.workflow.evaluation.rollout import Agent, rollout_episode
from sb3_dsach.workflow.evaluation.scenarios import (
    ENV_ID,
    evaluation_config,
    fit_observation,
    held_out_seeds,
    make_env,
)
from sb3_dsach.workflow.models import load_model
from sb3_dsach.workflow.reference_selection import ReferenceSelector
from sb3_dsach.workflow.registry import algorithm_name


@dataclass
class EvaluationResult:
    """Metrics (see :func:`compute_metrics`) and the per-step records, episode by episode."""

    metrics: dict[str, Any]
    records: list[dict[str, Any]] = field(repr=False)


def uses_reference_selection(agent: Agent, reference_selection: bool) -> bool:
    """Whether an evaluation of ``agent`` chooses references: asked for, and an SB3 model (a
    scripted or callable agent has no critics to rank the lanes)."""
    return bool(reference_selection) and hasattr(agent, "policy")


def _bind(agent: Agent, env: Any) -> None:
    """A scripted driver (``sb3_dsach.envs.scripted``) reads the env it drives: bind it to this one."""
    if hasattr(agent, "bind"):
        agent.bind(env)


# Process-pool worker state: one env and one agent per worker process.
_WORKER: dict[str, Any] = {}


def _worker_init(agent_blob: tuple[str, Any], env_id: str, config: dict[str, Any], selection: dict) -> None:
    import torch

    torch.set_num_threads(1)
    kind, payload = agent_blob
    budget = None
    if kind == "shield":  # a cost-shielded model: rebuild the model, then its shield
        kind, payload, budget, grid = payload
    agent = load_model(io.BytesIO(payload), algo=kind) if kind != "callable" else payload
    if budget is not None:
        agent = CostShield(agent, budget, grid)
    _WORKER["agent"] = agent
    _WORKER["env"] = make_env(env_id, config)
    _bind(agent, _WORKER["env"])
    options = {k: v for k, v in selection.items() if k != "enabled"}
    _WORKER["selector"] = ReferenceSelector(agent, **options) if selection["enabled"] else None


def _worker_run(job: tuple[int, int, int | None]) -> list[dict[str, Any]]:
    episode, seed, max_steps = job
    return rollout_episode(_WORKER["env"], _WORKER["agent"], seed, episode, _WORKER["selector"], max_steps)


def _agent_blob(agent: Agent) -> tuple[str, Any]:
    """Something a spawned worker can rebuild the agent from."""
    if isinstance(agent, CostShield):
        kind, payload = _agent_blob(agent.model)
        return ("shield", (kind, payload, agent.budget, tuple(float(g) for g in agent.grid)))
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
    selection_cost_weight: float | None = None,
    n_envs: int = 1,
    max_steps: int | None = None,
    progress: bool = True,
    env: Any = None,
) -> EvaluationResult:
    """Run ``agent`` deterministically on held-out scenarios and compute the metrics.

    :param agent: an SB3 model, or a callable obs -> action (a scripted policy; it
        must be picklable when ``n_envs > 1``). A driver with a ``bind(env)`` method (the
        scripted drivers of :mod:`sb3_dsach.envs.scripted`) is bound to the env it drives.
    :param seeds: one seed per episode; default :func:`held_out_seeds` (``n_episodes`` of them).
    :param env_config: env config; default :func:`evaluation_config` ().
    :param reference_selection: choose among the candidate references by the critics
        (needs an SB3 model; ignored for a callable agent).
    :param selection_period: decision period of the reference selection in steps.
    :param selection_cost_weight: lambda of the lane ranking ``Q_r - lambda Q_c``; default:
        the agent's (:func:`~sb3_dsach.workflow.reference_selection.default_selection_cost_weight`).
    :param n_envs: number of worker processes (episodes are spread over them; the
        result is identical to the serial run).
    :param env: an existing env to reuse (serial only), e.g. the callback's eval env.
    """
    seeds = list(seeds) if seeds is not None else held_out_seeds(n_episodes)
    if len(seeds) == 0:
        raise ValueError("seeds is empty: evaluate at least one episode")
    if int(n_envs) != n_envs or n_envs < 1:
        raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
    if max_steps is not None and (int(max_steps) != max_steps or max_steps < 1):
        raise ValueError(f"max_steps must be an integer >= 1 or None, got {max_steps!r}")
    if env is not None and n_envs > 1:
        raise ValueError(f"env= reuses one env, so it needs n_envs=1, got n_envs={n_envs}")
    config = fit_observation(agent, dict(env_config) if env_config is not None else evaluation_config())
    selection = uses_reference_selection(agent, reference_selection)
    from tqdm.auto import tqdm

    bar = tqdm(total=len(seeds), unit="episode", desc="evaluate", disable=not progress, file=sys.stderr)
    per_episode: list[list[dict[str, Any]]] = []
    try:
        if n_envs == 1:
            own_env = env is None
            env = make_env(env_id, config) if own_env else env
            _bind(agent, env)
            selector = (
                ReferenceSelector(agent, selection_period, hysteresis, selection_cost_weight)
                if selection
                else None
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
                "selection_cost_weight": selection_cost_weight,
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
