"""DSACH: DSAC-T with distributional cost critics and the harmonic actor step (DSAC-H)."""

from __future__ import annotations

import math
from typing import Any, ClassVar, TypeVar

import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, ReplayBufferSamples, Schedule

from sb3_dsach.buffers import CostDictReplayBuffer, CostReplayBuffer
from sb3_dsach.distributional import sample_return, select_target_twin
from sb3_dsach.dsac import DSAC
from sb3_dsach.harmonic import solve_harmonic
from sb3_dsach.policies import DSACHMultiInputPolicy, DSACHPolicy, pessimistic_cost

__all__ = ["DSACH"]

SelfDSACH = TypeVar("SelfDSACH", bound="DSACH")

COST_CRITIC_CHOICES = ("max", "min")


class DSACH(DSAC):
    """
    DSAC-H: distributional soft actor-critic with harmonic policy iteration
    ("Distributional Soft Actor-Critic with Harmonic Gradient for Safe and Efficient
    Autonomous Driving in Multi-lane Scenarios").

    On top of :class:`~sb3_dsach.DSAC` it learns twin distributional *cost* critics
    from ``info["cost"]`` (targets without entropy, the twin with the larger mean by
    default) and updates the actor along the harmonic gradient ``h`` of the reward-side
    and cost-side actor-loss gradients (:func:`sb3_dsach.harmonic.harmonic_gradient`).

    Parameters are those of :class:`~sb3_dsach.DSAC` (the paper's learning rates are the
    defaults: critics 1e-4, actor 3e-4, alpha 3e-4) plus:

    :param harmonic_rho: harmonic constant rho in [0, 1): radius of the trust ball around
        ``g0 = g_r + cost_weight * g_c`` relative to ``||g0||``; 0 gives the plain weighted sum
    :param cost_weight: lambda >= 0, the nominal weight of the cost gradient in ``g0``
    :param harmonic_max_iter: bound on the refinement iterations of the exact ``w`` solver
    :param cost_critic_choice: which cost twin the cost targets and ``Q_c`` use, per sample:
        ``"max"`` (pessimistic, default: the cost is not under-estimated) or ``"min"``

    The replay buffer defaults to :class:`~sb3_dsach.buffers.CostReplayBuffer`
    (``CostDictReplayBuffer`` for ``Dict`` observations); an env without ``info["cost"]``
    fails on its first step with a message naming the fix.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": DSACHPolicy,
        "MultiInputPolicy": DSACHMultiInputPolicy,
    }
    policy: DSACHPolicy

    def __init__(
        self,
        policy: str | type[DSACHPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        ent_coef: str | float = "auto",
        target_update_interval: int = 1,
        target_entropy: str | float = "auto",
        actor_learning_rate: float | Schedule = 3e-4,
        alpha_learning_rate: float | Schedule = 3e-4,
        policy_delay: int = 2,
        tau_b: float | None = None,
        clip_factor: float = 3.0,
        harmonic_rho: float = 0.9,
        cost_weight: float = 1.0,
        harmonic_max_iter: int = 20,
        cost_critic_choice: str = "max",
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        use_sde_at_warmup: bool = False,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            ent_coef=ent_coef,
            target_update_interval=target_update_interval,
            target_entropy=target_entropy,
            actor_learning_rate=actor_learning_rate,
            alpha_learning_rate=alpha_learning_rate,
            policy_delay=policy_delay,
            tau_b=tau_b,
            clip_factor=clip_factor,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            use_sde_at_warmup=use_sde_at_warmup,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        self.harmonic_rho = harmonic_rho
        self.cost_weight = cost_weight
        self.harmonic_max_iter = harmonic_max_iter
        self.cost_critic_choice = cost_critic_choice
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
        if self.cost_critic_choice not in COST_CRITIC_CHOICES:
            raise ValueError(
                f"cost_critic_choice must be one of {COST_CRITIC_CHOICES}, got {self.cost_critic_choice!r}"
            )
        if self.n_steps != 1:
            raise ValueError(
                f"DSACH does not support n-step returns (the cost buffer is one-step), got n_steps={self.n_steps}"
            )

    def _setup_model(self) -> None:
        if self.replay_buffer_class is None:
            dict_obs = isinstance(self.observation_space, spaces.Dict)
            self.replay_buffer_class = CostDictReplayBuffer if dict_obs else CostReplayBuffer
        super()._setup_model()
        self.policy.cost_critic_choice = self.cost_critic_choice  # Q_c outside training agrees with _cost_q

    # ------------------------------------------------------------------ critic step
    def _critic_targets(
        self,
        replay_data: ReplayBufferSamples,
        next_mean: th.Tensor,
        next_std: th.Tensor,
        next_log_prob: th.Tensor,
        ent_coef: th.Tensor,
    ) -> tuple[th.Tensor, th.Tensor]:
        """Targets of all members ``(n_members, batch)``: reward rows with entropy, cost rows without."""
        costs = getattr(replay_data, "costs", None)
        if costs is None:
            raise TypeError(
                f"DSACH needs a replay buffer whose samples carry `.costs` (e.g. sb3_dsach.buffers.CostReplayBuffer), "
                f"got samples of type {type(replay_data).__name__} from {type(self.replay_buffer).__name__}"
            )
        r_idx, c_idx = self.policy.reward_members, self.policy.cost_members
        n = self.policy.n_critics
        target_q_r, target_z_r = super()._critic_targets(
            replay_data, next_mean[r_idx], next_std[r_idx], next_log_prob, ent_coef
        )
        not_done = ((1.0 - replay_data.dones) * self.gamma).squeeze(-1)
        mu_c, sigma_c = select_target_twin(next_mean[c_idx], next_std[c_idx], self.cost_critic_choice)
        z_c = sample_return(mu_c, sigma_c, noise_clip=self.clip_factor)
        costs = costs.squeeze(-1)
        target_q_c, target_z_c = costs + not_done * mu_c, costs + not_done * z_c

        def rows(reward_row: th.Tensor, cost_row: th.Tensor) -> th.Tensor:
            return th.cat([reward_row.expand(n, -1), cost_row.expand(n, -1)])

        return rows(target_q_r, target_q_c), rows(target_z_r, target_z_c)

    def _critic_log_values(
        self, losses: th.Tensor, mean: th.Tensor, std_bar: th.Tensor
    ) -> dict[str, th.Tensor]:
        logs = super()._critic_log_values(losses, mean, std_bar)
        c_idx = self.policy.cost_members
        q_c = self._cost_q(mean[c_idx])
        logs.update(
            cost_critic_loss=losses[c_idx].sum(), q_cost=q_c.mean(), cost_critic_std=std_bar[c_idx].mean()
        )
        return logs

    def _cost_q(self, cost_means: th.Tensor) -> th.Tensor:
        """``Q_c`` from the cost twins' means ``(n_critics, batch)``, per ``cost_critic_choice``."""
        return pessimistic_cost(cost_means, self.cost_critic_choice)

    # ------------------------------------------------------------------ actor step
    def _actor_gradients(
        self, obs: th.Tensor, ent_coef: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor, dict[str, th.Tensor], th.Tensor]:
        """Flattened ``g_r = grad mean(alpha log pi - Q_r)`` and ``g_c = grad mean(Q_c)`` from one forward pass.

        The critics are differentiated once with respect to two copies of the action
        (one feeding the reward twins, one the cost twins); the two gradients then flow
        back through the actor with one ``autograd.grad`` call each.

        :return: ``(g_r, g_c, logs, log_prob)``
        """
        actions_pi, log_prob = self.actor.action_log_prob(obs)
        n, batch = self.policy.n_critics, actions_pi.shape[0]
        a_r = actions_pi.detach().requires_grad_(True)
        a_c = actions_pi.detach().requires_grad_(True)
        members_actions = th.cat([a_r.unsqueeze(0).expand(n, -1, -1), a_c.unsqueeze(0).expand(n, -1, -1)])
        mean_pi, _ = self.critic(obs, members_actions)
        q_r = mean_pi[self.policy.reward_members].min(dim=0).values
        q_c = self._cost_q(mean_pi[self.policy.cost_members])
        dq_r, dq_c = th.autograd.grad(q_c.mean() - q_r.mean(), [a_r, a_c])  # d(-mean Q_r)/da, d(mean Q_c)/da

        params = self._actor_params
        d_log_prob = (ent_coef / batch).expand(batch)  # d mean(alpha log pi) / d log pi
        g_r = th.autograd.grad(
            [actions_pi, log_prob],
            params,
            grad_outputs=[dq_r, d_log_prob],
            retain_graph=True,
            materialize_grads=True,
        )
        g_c = th.autograd.grad(actions_pi, params, grad_outputs=dq_c, materialize_grads=True)
        flat_r = th.cat([g.reshape(-1) for g in g_r])
        flat_c = th.cat([g.reshape(-1) for g in g_c])
        with th.no_grad():
            logs = {
                "actor_loss_reward": (ent_coef * log_prob - q_r).mean(),
                "actor_loss_cost": q_c.mean(),
            }
        return flat_r, flat_c, logs, log_prob.detach()

    def _write_actor_grad(self, flat_grad: th.Tensor) -> None:
        """Write a flattened gradient into the actor parameters' ``.grad`` (vector_to_parameters style)."""
        offset = 0
        for param in self._actor_params:
            numel = param.numel()
            param.grad = flat_grad[offset : offset + numel].view_as(param)
            offset += numel

    def _actor_step(self, obs: th.Tensor, ent_coef: th.Tensor) -> dict[str, th.Tensor]:
        """Harmonic policy iteration: theta <- Adam step along h(g_r, g_c)."""
        g_r, g_c, logs, log_prob = self._actor_gradients(obs, ent_coef)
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
