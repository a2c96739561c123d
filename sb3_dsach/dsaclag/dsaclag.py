"""DSACLag: the Lagrangian safe-RL baseline on DSAC-T (ALGORITHM.md section 5)."""

from __future__ import annotations

import math
from collections import deque
from typing import Any, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from sb3_dsach.dsac.cost_critics import CostCriticDSAC
from sb3_dsach.dsac.dsac import _check_int, weighted_mean
from sb3_dsach.dsac.policies import DSACHPolicy
from sb3_dsach.dsaclag.lagrangian import LAGRANGIAN_OPTIMIZERS, LagrangeMultiplier, PIDLagrangian
from sb3_dsach.replay.cost_buffers import costs_from_infos

__all__ = ["DSACLag"]

SelfDSACLag = TypeVar("SelfDSACLag", bound="DSACLag")

LAGRANGIAN_METHODS = ("dual", "pid")


class DSACLag(CostCriticDSAC):
    """
    Lagrangian safe DSAC: the reward and cost critics of :class:`~sb3_dsach.DSACH`, and the
    actor loss ``alpha log pi + (-Q_r + lambda_L Q_c) / (1 + lambda_L)`` with a multiplier
    ``lambda_L >= 0`` learned by dual ascent on ``J_c - cost_limit``, ``J_c`` the mean cost
    of the episodes finished since the last update (FSRL's ``SACLag``), or by the
    PID-Lagrangian controller of Stooke et al. (2020) with ``lagrangian_method="pid"``.
    OmniSafe's ``SACLag`` rule is ``lagrangian_optimizer="adam", lagrangian_window=50``:
    an Adam step at every gradient update on the mean cost of the last 50 episodes.
    Dividing the Q terms by ``1 + lambda_L`` keeps the actor's step size bounded as ``lambda_L``
    grows; the entropy term is not divided, so the automatic temperature does not have to
    climb with ``lambda_L`` to keep the policy's entropy at its target (with the whole loss
    divided, sb3_dsach <= 0.3 and ``scale_entropy=True``, alpha reached 340 at lambda_L = 5000
    and the soft reward value collapsed: docs/results.md).

    A sibling of :class:`~sb3_dsach.DSACH` over the same cost critics
    (:class:`~sb3_dsach.dsac.CostCriticDSAC`). Parameters are those of ``CostCriticDSAC``
    (DSAC's, by keyword, and ``cost_critic_choice``) plus:

    :param cost_limit: threshold ``d`` on the mean (undiscounted) episode cost
    :param lagrangian_method: ``"dual"`` (projected gradient ascent) or ``"pid"``
    :param lagrangian_lr: ascent step size of the ``"dual"`` rule
    :param lagrangian_init: initial multiplier ``lambda_L >= 0``
    :param pid_gains: ``(kp, ki, kd)`` of the ``"pid"`` rule
    :param lagrangian_max: optional upper bound on ``lambda_L``
    :param lagrangian_optimizer: the ``"dual"`` rule's step: ``"sgd"`` (``lr`` times the
        violation) or ``"adam"`` (OmniSafe's: Adam on ``-lambda_L (J_c - cost_limit)``)
    :param lagrangian_window: ``J_c`` is the mean cost of the last this many finished episodes,
        and the multiplier is updated at every gradient update (OmniSafe: 50); ``None``: the
        episodes finished since the last update, updated only when some have finished
    :param scale_entropy: also divide the entropy term by ``1 + lambda_L`` (the whole loss, as
        sb3_dsach <= 0.3 did); default False
    """

    policy: DSACHPolicy

    def __init__(
        self,
        policy: str | type[DSACHPolicy],
        env: GymEnv | str,
        cost_limit: float = 25.0,
        lagrangian_method: str = "dual",
        lagrangian_lr: float = 0.01,
        lagrangian_init: float = 0.0,
        pid_gains: tuple[float, float, float] = (0.05, 0.01, 0.01),
        lagrangian_max: float | None = None,
        lagrangian_optimizer: str = "sgd",
        lagrangian_window: int | None = None,
        scale_entropy: bool = False,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        self.scale_entropy = scale_entropy
        self.cost_limit = cost_limit
        self.lagrangian_method = lagrangian_method
        self.lagrangian_lr = lagrangian_lr
        self.lagrangian_init = lagrangian_init
        self.pid_gains = tuple(pid_gains)
        self.lagrangian_max = lagrangian_max
        self.lagrangian_optimizer = lagrangian_optimizer
        self.lagrangian_window = lagrangian_window
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        if not isinstance(self.scale_entropy, (bool, np.bool_)):
            raise ValueError(f"scale_entropy must be True or False, got {self.scale_entropy!r}")
        window = self.lagrangian_window
        if window is not None:
            _check_int("lagrangian_window", window, minimum=1)
        if self.lagrangian_optimizer not in LAGRANGIAN_OPTIMIZERS:
            raise ValueError(
                f"lagrangian_optimizer must be one of {LAGRANGIAN_OPTIMIZERS}, got {self.lagrangian_optimizer!r}"
            )
        if self.lagrangian_method == "pid" and self.lagrangian_optimizer != "sgd":
            raise ValueError(f"lagrangian_optimizer={self.lagrangian_optimizer!r} is for the 'dual' rule, not 'pid'")
        super()._setup_model()
        if getattr(self, "lagrangian", None) is not None:  # restored by load(): keep its state
            # (files saved before lagrangian_window existed hold a list)
            self._finished_episode_costs = deque(getattr(self, "_finished_episode_costs", ()), maxlen=window)
            return
        if self.lagrangian_method == "dual":
            self.lagrangian: LagrangeMultiplier | PIDLagrangian = LagrangeMultiplier(
                self.cost_limit,
                lr=self.lagrangian_lr,
                init=self.lagrangian_init,
                max_value=self.lagrangian_max,
                optimizer=self.lagrangian_optimizer,
            )
        elif self.lagrangian_method == "pid":
            if len(self.pid_gains) != 3:
                raise ValueError(f"pid_gains must be (kp, ki, kd), got {self.pid_gains!r}")
            kp, ki, kd = self.pid_gains
            self.lagrangian = PIDLagrangian(
                self.cost_limit, kp, ki, kd, init=self.lagrangian_init, max_value=self.lagrangian_max
            )
        else:
            raise ValueError(f"lagrangian_method must be one of {LAGRANGIAN_METHODS}, got {self.lagrangian_method!r}")
        self._running_episode_cost = np.zeros(self.n_envs)
        self._finished_episode_costs: deque[float] = deque(maxlen=window)

    # ------------------------------------------------------------ episode costs
    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        """Accumulate ``info["cost"]`` per env; an episode's total joins the next multiplier update."""
        super()._update_info_buffer(infos, dones)
        if dones is None:  # called without dones at the start of learn(): nothing to add
            return
        self._running_episode_cost += costs_from_infos(infos, self.n_envs)
        for i in np.flatnonzero(dones):
            self._finished_episode_costs.append(float(self._running_episode_cost[i]))
            self._running_episode_cost[i] = 0.0

    def _update_multiplier(self) -> None:
        if self._finished_episode_costs:
            episode_cost = float(np.mean(self._finished_episode_costs))
            if self._finished_episode_costs.maxlen is None:  # no window: each episode counts once
                self._finished_episode_costs.clear()
            self.lagrangian.update(episode_cost)
            self.logger.record("train/episode_cost", episode_cost)
        self.logger.record("train/lagrange_multiplier", self.lagrangian.value)

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self._update_multiplier()
        super().train(gradient_steps, batch_size)

    # ------------------------------------------------------------------ actor step
    def _actor_step(
        self, obs: th.Tensor, ent_coef: th.Tensor, weights: th.Tensor | None = None
    ) -> dict[str, th.Tensor]:
        """The Lagrangian actor loss (see the class docstring, ``scale_entropy``) with the critics
        frozen (``weights``: per-state, mean 1)."""
        actions_pi, log_prob = self.actor.action_log_prob(obs)
        mean_pi, _ = self.critic(obs, actions_pi)
        q_r, q_c = self.policy.reward_q(mean_pi), self.policy.cost_q(mean_pi)
        lam = float(self.lagrangian.value)
        if not math.isfinite(lam):
            raise FloatingPointError(f"Lagrange multiplier became {lam!r}")
        entropy_loss = weighted_mean(ent_coef * log_prob, weights)
        q_loss = weighted_mean(-q_r, weights)
        cost_loss = weighted_mean(q_c, weights)
        reward_loss = entropy_loss + q_loss
        if self.scale_entropy:  # (alpha log pi - Q_r + lam Q_c) / (1 + lam): sb3_dsach <= 0.3
            actor_loss = (reward_loss + lam * cost_loss) / (1.0 + lam)
        else:  # alpha log pi + (-Q_r + lam Q_c) / (1 + lam): the entropy term keeps its weight
            actor_loss = entropy_loss + (q_loss + lam * cost_loss) / (1.0 + lam)
        self.actor.optimizer.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=self._actor_params)  # no gradient into the critics
        self.actor.optimizer.step()
        logs = {
            "actor_loss": actor_loss.detach(),
            "actor_loss_entropy": entropy_loss.detach(),
            "actor_loss_reward": reward_loss.detach(),
            "actor_loss_cost": cost_loss.detach(),
        }
        logs.update(self._temperature_step(log_prob.detach()))
        return logs

    def learn(
        self: SelfDSACLag,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "DSACLag",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfDSACLag:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
