"""Evaluation on held-out ``multilane-v0`` scenarios, one module per job:

- :mod:`~.scenarios`: the scenario seeds and the evaluation env config;
- :mod:`~.rollout`: one deterministic episode, one record per step;
- :mod:`~.metrics`: the metrics, a pure function of the records;
- :mod:`~.runner`: N scenarios, serially or over a process pool, with identical results;
- :mod:`~.results`: ``metrics.json`` and ``steps.csv``;
- :mod:`~.command`: ``python -m sb3_dsach evaluate``.

Model loading is :mod:`sb3_dsach.workflow.models`.
"""

from sb3_dsach.workflow.evaluation.metrics import OUTCOMES, compute_metrics, episode_outcome, format_metrics
from sb3_dsach.workflow.evaluation.results import read_steps, write_results
from sb3_dsach.workflow.evaluation.rollout import STEP_FIELDS, rollout_episode
from sb3_dsach.workflow.evaluation.runner import EvaluationResult, evaluate_policy_scenarios
from sb3_dsach.workflow.evaluation.scenarios import (
    ENV_ID,
    HELD_OUT_SEED_BASE,
    LONG_ROUTE_LENGTH,
    VALIDATION_SEED_BASE,
    evaluation_config,
    fit_observation,
    held_out_seeds,
    make_env,
)
from sb3_dsach.workflow.models import detect_algo, load_model

__all__ = [
    "ENV_ID",
    "HELD_OUT_SEED_BASE",
    "LONG_ROUTE_LENGTH",
    "OUTCOMES",
    "STEP_FIELDS",
    "VALIDATION_SEED_BASE",
    "EvaluationResult",
    "compute_metrics",
    "detect_algo",
    "episode_outcome",
    "evaluate_policy_scenarios",
    "evaluation_config",
    "fit_observation",
    "format_metrics",
    "held_out_seeds",
    "load_model",
    "make_env",
    "read_steps",
    "rollout_episode",
    "write_results",
]
