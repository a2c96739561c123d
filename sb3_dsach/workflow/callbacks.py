"""Training-time evaluation on held-out scenarios (an SB3 callback).

:class:`ScenarioEvalCallback` runs :func:`sb3_dsach.workflow.evaluation.evaluate_policy_scenarios`
every ``eval_freq`` calls (like SB3's ``EvalCallback``: with a VecEnv of n envs one
call is n environment steps) on a few validation scenarios (seeds
``VALIDATION_SEED_BASE + i``, disjoint from the training seeds and from the test
seeds of ``python -m sb3_dsach evaluate``). Each evaluation appends a row to
``<log_dir>/eval_curve.csv`` and records TensorBoard / logger scalars under
``scenario_eval/``. ``python -m sb3_dsach plot curves`` draws these files.
"""

from __future__ import annotations

import csv
import os
import time
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from sb3_dsach.workflow.evaluation import (
    VALIDATION_SEED_BASE,
    evaluate_policy_scenarios,
    evaluation_config,
    held_out_seeds,
)

CURVE_FIELDS = (
    "timesteps",
    "arrival_rate",
    "collision_rate",
    "out_of_area_rate",
    "timeout_rate",
    "mean_cost_per_step",
    "mean_speed",
    "mean_abs_lateral_error",
    "mean_abs_speed_error",
    "km_driven",
    "collisions_per_1000km",
    "mean_episode_return",
    "episodes",
    "wall_time",
)

__all__ = ["CURVE_FIELDS", "ScenarioEvalCallback", "StopTrainingOnWallClock"]


class ScenarioEvalCallback(BaseCallback):
    """Evaluate the model on validation scenarios every ``eval_freq`` calls.

    :param eval_freq: evaluate every this many calls to ``on_step`` (> 0).
    :param n_episodes: scenarios per evaluation (the same seeds every time).
    :param log_dir: where ``eval_curve.csv`` goes; default the model's logger
        directory (``tensorboard_log`` run folder), else an error.
    :param env_config: evaluation env config; default :func:`evaluation_config` ()
        (the training scene without random reference redraws).
    :param seed_base: first scenario seed (default ``VALIDATION_SEED_BASE``).
    :param reference_selection: choose the reference by the critics, as at test time.
    :param eval_at_start: also evaluate before the first step (timesteps = 0).
    :param best_model_save_path: if set, save ``best_model.zip`` there whenever
        ``arrival_rate - collision_rate`` reaches a new maximum.
    :param max_steps: cap on steps per evaluation episode.
    """

    def __init__(
        self,
        eval_freq: int = 10_000,
        n_episodes: int = 5,
        log_dir: str | None = None,
        env_config: dict[str, Any] | None = None,
        seed_base: int = VALIDATION_SEED_BASE,
        reference_selection: bool = True,
        selection_period: int = 10,
        eval_at_start: bool = True,
        best_model_save_path: str | None = None,
        max_steps: int | None = None,
        env_id: str = "multilane-v0",
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if int(eval_freq) != eval_freq or eval_freq < 1:
            raise ValueError(f"eval_freq must be an integer >= 1, got {eval_freq!r}")
        self.eval_freq = int(eval_freq)
        self.seeds = held_out_seeds(n_episodes, seed_base)
        self.log_dir = log_dir
        self.env_config = env_config
        self.reference_selection = reference_selection
        self.selection_period = selection_period
        self.eval_at_start = eval_at_start
        self.best_model_save_path = best_model_save_path
        self.max_steps = max_steps
        self.env_id = env_id
        self.best_score = -float("inf")
        self.last_metrics: dict[str, Any] | None = None
        self._env: Any = None
        self._start_time = 0.0

    @property
    def curve_path(self) -> str:
        return os.path.join(self.log_dir or "", "eval_curve.csv")

    def _init_callback(self) -> None:
        if self.log_dir is None:
            self.log_dir = self.logger.get_dir() if self.logger is not None else None
        if not self.log_dir:
            raise ValueError("ScenarioEvalCallback needs log_dir (or a model with tensorboard_log set)")
        os.makedirs(self.log_dir, exist_ok=True)
        if self.env_config is None:
            self.env_config = evaluation_config()
        from sb3_dsach.workflow.evaluation import fit_observation, make_env

        self.env_config = fit_observation(self.model, self.env_config)

        self._env = make_env(self.env_id, self.env_config)
        self._start_time = time.time()

    def _on_training_start(self) -> None:
        if self.eval_at_start and self.num_timesteps == 0:
            self.evaluate()

    def _on_step(self) -> bool:
        if self.n_calls % self.eval_freq == 0:
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None

    def evaluate(self) -> dict[str, Any]:
        """Run one evaluation now; append it to ``eval_curve.csv`` and the logger."""
        result = evaluate_policy_scenarios(
            self.model,
            seeds=self.seeds,
            env_id=self.env_id,
            env_config=self.env_config,
            reference_selection=self.reference_selection,
            selection_period=self.selection_period,
            max_steps=self.max_steps,
            progress=False,
            env=self._env,
        )
        metrics = result.metrics
        row = {key: metrics.get(key) for key in CURVE_FIELDS}
        row["timesteps"] = self.num_timesteps
        row["wall_time"] = round(time.time() - self._start_time, 2)
        new_file = not os.path.exists(self.curve_path)
        with open(self.curve_path, "a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(CURVE_FIELDS))
            if new_file:
                writer.writeheader()
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
        for key in CURVE_FIELDS[1:-1]:
            if row[key] is not None:
                self.logger.record(f"scenario_eval/{key}", row[key])
        self.logger.dump(self.num_timesteps)
        if self.verbose >= 1:
            print(
                f"[scenario_eval] {self.num_timesteps} steps: arrival {metrics['arrival_rate']:.2f}, "
                f"collision {metrics['collision_rate']:.2f}, out-of-area {metrics['out_of_area_rate']:.2f}, "
                f"cost/step {metrics['mean_cost_per_step']:.3f}"
            )
        score = metrics["arrival_rate"] - metrics["collision_rate"]
        if self.best_model_save_path is not None and score > self.best_score:
            os.makedirs(self.best_model_save_path, exist_ok=True)
            self.model.save(os.path.join(self.best_model_save_path, "best_model"))
        self.best_score = max(self.best_score, score)
        self.last_metrics = metrics
        return metrics


class StopTrainingOnWallClock(BaseCallback):
    """Stop ``learn()`` once ``max_seconds`` of wall-clock time have passed since training started.

    Used by the demo so that its budget holds on a slow or shared machine: training then
    ends early with fewer steps (``model.num_timesteps`` says how many).
    """

    def __init__(self, max_seconds: float, verbose: int = 0) -> None:
        super().__init__(verbose)
        if not max_seconds > 0:
            raise ValueError(f"max_seconds must be > 0, got {max_seconds!r}")
        self.max_seconds = float(max_seconds)
        self.stopped_early = False
        self._start = 0.0

    def _on_training_start(self) -> None:
        self._start = time.time()

    def _on_step(self) -> bool:
        if time.time() - self._start < self.max_seconds:
            return True
        self.stopped_early = True
        if self.verbose >= 1:
            print(
                f"[wall clock] stopping training after {self.max_seconds:.0f} s at {self.num_timesteps} steps"
            )
        return False
