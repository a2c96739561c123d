"""DSACH: DSAC-T with distributional cost critics and the harmonic actor step (DSAC-H)."""

from __future__ import annotations

import math
from typing import Any, TypeVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from sb3_dsach.dsac.cost_critics import CostCriticDSAC
from sb3_dsach.dsac.policies import DSACHPolicy
from sb3_dsach.dsach.harmonic import solve_harmonic

__all__ = ["DSACH"]

SelfDSACH = TypeVar("SelfDSACH", bound="DSACH")


class DSACH(CostCriticDSAC):
    """
    DSAC-H: distributional soft actor-critic with harmonic policy iteration
    ("Distributional Soft Actor-Critic with Harmonic Gradient for Safe and Efficient
    Autonomous Driving in Multi-lane Scenarios").

    On top of :class:`~sb3_dsach.DSAC` it learns twin distributional *cost* critics
    from ``info["cost"]`` (:class:`~sb3_dsach.dsac.CostCriticDSAC`) and updates the actor
    along the harmonic gradient ``h`` of the reward-side and cost-side actor-loss gradients
    (:func:`sb3_dsach.harmonic.harmonic_gradient`).

    Parameters are those of :class:`~sb3_dsach.dsac.CostCriticDSAC` (DSAC's, by keyword, and
    ``cost_critic_choice``; the paper's learning rates are the defaults: critics 1e-4, actor
    3e-4, alpha 3e-4) plus:

    :param harmonic_rho: harmonic constant rho in [0, 1): radius of the trust ball around
        ``g0 = g_r + cost_weight * g_c`` relative to ``||g0||``; 0 gives the plain weighted sum
    :param cost_weight: the harmonic lambda >= 0 of the actor step: the nominal weight of the
        cost gradient in ``g0``. Not the env's ``cost_weights`` (the terms of the per-step cost in
        ``info["cost"]``); evaluation ranks lanes by ``Q_r - lambda Q_c`` with its own
        ``selection_cost_weight``, which defaults to this value
    :param harmonic_max_iter: bound on the refinement iterations of the exact ``w`` solver
    """

    def __init__(
        self,
        policy: str | type[DSACHPolicy],
        env: GymEnv | str,
        harmonic_rho: float = 0.9,
        cost_weight: float = 1.0,
        harmonic_max_iter: int = 20,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        self.harmonic_rho = harmonic_rho
        self.cost_weight = cost_weight
        self.harmonic_max_iter = harmonic_max_iter
        if _init_setup_model:
            self._setup_model()

    def _check_arguments(self) -> None:
        super()._check_arguments()
        rho = self.harmonic_rho
        if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not (0.0 <= rho < 1.0):
            raise ValueError(f"harmonic_rho must be a number in [0, 1), got {rho!r}")
        lam = self.cost_weight
        if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not (0.0 <= lam < math.inf):
            raise ValueError(f"cost_weight must be a finite number >= 0, got {lam!r}")
        if (
            isinstance(self.harmonic_max_iter, bool)
            or not isinstance(self.harmonic_max_iter, int)
            or self.harmonic_max_iter < 0
        ):
            raise ValueError(f"harmonic_max_iter must be an integer >= 0, got {self.harmonic_max_iter!r}")

    # ------------------------------------------------------------------ actor step
    def _write_actor_grad(self, flat_grad: th.Tensor) -> None:
        """Write a flattened gradient into the actor parameters' ``.grad`` (vector_to_parameters style)."""
        offset = 0
        for param in self._actor_params:
            numel = param.numel()
            param.grad = flat_grad[offset : offset + numel].view_as(param)
            offset += numel

    def _actor_step(self, obs: th.Tensor, ent_coef: th.Tensor) -> dict[str, th.Tensor]:
        """Harmonic policy iteration: theta <- Adam step along h(g_r, g_c)."""
        g_r, g_c, logs, log_prob = self.actor_gradients(obs, ent_coef)
        solution = solve_harmonic(
            g_r,
            g_c,
            lam=float(self.cost_weight),
            rho=float(self.harmonic_rho),
            max_iter=self.harmonic_max_iter,
        )
        self._write_actor_grad(solution.h)
        self.actor.optimizer.step()
        logs.update(
            grad_cosine=th.tensor(solution.cosine, device=self.device),
            conflict_fraction=th.tensor(float(solution.conflict), device=self.device),
            harmonic_w=th.tensor(solution.w, device=self.device),
        )
        logs.update(self._temperature_step(log_prob))
        return logs

    def learn(
        self: SelfDSACH,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "DSACH",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfDSACH:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
