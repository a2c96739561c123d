"""DSAC: distributional soft actor-critic with the three DSAC-T refinements, for SB3."""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.type_aliases import (
    GymEnv,
    MaybeCallback,
    ReplayBufferSamples,
    Schedule,
    TensorDict,
)
from stable_baselines3.common.utils import FloatSchedule, polyak_update, update_learning_rate

from sb3_dsach.dsac.distributional import (
    dsac_t_critic_loss,
    sample_return,
    select_target_twin,
    update_running_std,
)
from sb3_dsach.dsac.policies import (
    Actor,
    DistributionalCritic,
    DSACMultiInputPolicy,
    DSACPolicy,
    restore_target_networks,
)

SelfDSAC = TypeVar("SelfDSAC", bound="DSAC")
TARGET_UPDATE_SCHEDULES = ("actor", "critic")


class DSAC(OffPolicyAlgorithm):
    """
    Distributional Soft Actor-Critic with three refinements (DSAC-T, Duan et al., TPAMI 2025):
    expected-value substituting, twin value distribution learning and variance-based
    critic gradient adjusting; plus a target actor and delayed policy updates.
    Paper: https://arxiv.org/abs/2310.05858 . Built like SB3's SAC and sb3-contrib's TQC.

    :param policy: The policy model to use (MlpPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: learning rate of the critics' Adam optimiser
        (it can be a function of the current progress remaining, from 1 to 0)
    :param buffer_size: size of the replay buffer
    :param learning_starts: how many steps of the model to collect transitions for before learning starts
    :param batch_size: Minibatch size for each gradient update
    :param tau: the soft update coefficient ("Polyak update", between 0 and 1) of the
        target critics and the target actor
    :param gamma: the discount factor
    :param train_freq: Update the model every ``train_freq`` steps. Alternatively pass a tuple of frequency and unit
        like ``(5, "step")`` or ``(2, "episode")``.
    :param gradient_steps: How many gradient steps (critic updates) after each rollout
    :param action_noise: the action noise type (None by default)
    :param replay_buffer_class: Replay buffer class to use. If ``None``, it will be automatically selected.
    :param replay_buffer_kwargs: Keyword arguments to pass to the replay buffer on creation.
    :param optimize_memory_usage: Enable a memory efficient variant of the replay buffer
    :param n_steps: When n_step > 1, uses n-step return (with the NStepReplayBuffer) when updating the critics.
    :param ent_coef: Entropy regularization coefficient alpha. Set it to 'auto' to learn it
        automatically (and 'auto_0.1' for using 0.1 as initial value)
    :param target_update_interval: update the target networks every ``target_update_interval``
        actor updates (DSAC-T updates them together with the actor)
    :param target_update_schedule: ``"actor"`` (default, DSAC-T and the paper): critic and actor
        targets are Polyak-averaged on the actor steps (every ``policy_delay`` critic steps, then every
        ``target_update_interval``-th); ``"critic"``: the critic targets after every
        ``target_update_interval``-th critic step (the actor target still with the actor), so the
        critics' targets move ``policy_delay`` times more often
    :param actor_importance_weights: with a prioritized buffer (batches with ``weights``), weight
        the actor's per-state terms by the importance weights, normalised to mean 1 over the batch
        (the critic losses take them normalised by the batch's largest weight; default True); False:
        the actor averages the prioritized batch uniformly (sb3_dsach <= 0.3). The temperature loss
        is not weighted in either case
    :param target_entropy: target entropy when learning ``ent_coef`` (``ent_coef = 'auto'``: ``-dim(A)``)
    :param actor_learning_rate: learning rate of the actor (float or schedule)
    :param alpha_learning_rate: learning rate of the entropy coefficient (float or schedule)
    :param policy_delay: the actor, the temperature and the targets are updated once every
        ``policy_delay`` critic updates
    :param tau_b: rate of the running mean of the critics' std ``sigma_bar`` (``None``: ``tau``)
    :param clip_factor: the sampled target is clipped to ``mu +- clip_factor * sigma_bar``;
        the target return sample uses noise clipped to the same factor
    :param use_sde: Whether to use generalized State Dependent Exploration (gSDE)
        instead of action noise exploration (default: False)
    :param sde_sample_freq: Sample a new noise matrix every n steps when using gSDE
    :param use_sde_at_warmup: Whether to use gSDE instead of uniform sampling during the warm up phase
    :param stats_window_size: Window size for the rollout logging
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param policy_kwargs: additional arguments to be passed to the policy on creation
    :param verbose: Verbosity level: 0 for no output, 1 for info messages, 2 for debug messages
    :param seed: Seed for the pseudo random generators
    :param device: Device (cpu, cuda, ...) on which the code should be run.
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    """

    #: learned state outside the torch tensors that a warm start (``train --init-model``) copies
    warm_start_state: ClassVar[tuple[str, ...]] = ()
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": DSACPolicy,
        "MultiInputPolicy": DSACMultiInputPolicy,
    }
    policy: DSACPolicy
    actor: Actor
    actor_target: Actor
    critic: DistributionalCritic
    critic_target: DistributionalCritic

    def __init__(
        self,
        policy: str | type[DSACPolicy],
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
        target_update_schedule: str = "actor",
        actor_importance_weights: bool = True,
        target_entropy: str | float = "auto",
        actor_learning_rate: float | Schedule = 3e-4,
        alpha_learning_rate: float | Schedule = 3e-4,
        policy_delay: int = 2,
        tau_b: float | None = None,
        clip_factor: float = 3.0,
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
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            use_sde_at_warmup=use_sde_at_warmup,
            supported_action_spaces=(spaces.Box,),
            support_multi_env=True,
        )
        self.target_entropy = target_entropy
        self.log_ent_coef: th.Tensor | None = None
        self.ent_coef = ent_coef
        self.target_update_interval = target_update_interval
        self.target_update_schedule = target_update_schedule
        self.actor_importance_weights = actor_importance_weights
        self.ent_coef_optimizer: th.optim.Adam | None = None
        self.actor_learning_rate = actor_learning_rate
        self.alpha_learning_rate = alpha_learning_rate
        self.policy_delay = policy_delay
        self.tau_b = tau_b
        self.clip_factor = clip_factor
        self._n_actor_updates = 0

        if _init_setup_model:
            self._setup_model()

    def _check_arguments(self) -> None:
        """Reject hyper-parameters that SB3 would only trip over later (deep in numpy or torch)."""
        for name in ("batch_size", "buffer_size"):
            _check_int(name, getattr(self, name), minimum=1)
        _check_int("learning_starts", self.learning_starts, minimum=0)
        _check_int("gradient_steps", self.gradient_steps, minimum=-1)
        _check_train_freq(self.train_freq)
        for name in ("learning_rate", "actor_learning_rate", "alpha_learning_rate"):
            _check_learning_rate(name, getattr(self, name))
        if (
            isinstance(self.policy_delay, bool)
            or not isinstance(self.policy_delay, (int, np.integer))
            or self.policy_delay < 1
        ):
            raise ValueError(f"policy_delay must be an integer >= 1, got {self.policy_delay!r}")
        if not isinstance(self.target_update_interval, (int, np.integer)) or self.target_update_interval < 1:
            raise ValueError(
                f"target_update_interval must be an integer >= 1, got {self.target_update_interval!r}"
            )
        if self.target_update_schedule not in TARGET_UPDATE_SCHEDULES:
            raise ValueError(
                f"target_update_schedule must be one of {TARGET_UPDATE_SCHEDULES}, got {self.target_update_schedule!r}"
            )
        if not isinstance(self.actor_importance_weights, (bool, np.bool_)):
            raise ValueError(f"actor_importance_weights must be True or False, got {self.actor_importance_weights!r}")
        if not (0.0 < float(self.tau) <= 1.0):
            raise ValueError(f"tau must be in (0, 1], got {self.tau!r}")
        tau_b = self.tau if self.tau_b is None else self.tau_b
        if not (0.0 < float(tau_b) <= 1.0):
            raise ValueError(f"tau_b must be in (0, 1], got {self.tau_b!r}")
        if not (float(self.clip_factor) > 0.0):
            raise ValueError(f"clip_factor must be > 0, got {self.clip_factor!r}")
        if not (0.0 <= float(self.gamma) <= 1.0):
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma!r}")

    def _setup_model(self) -> None:
        self._check_arguments()
        super()._setup_model()
        self._create_aliases()
        self.actor_lr_schedule = FloatSchedule(self.actor_learning_rate)
        self.alpha_lr_schedule = FloatSchedule(self.alpha_learning_rate)
        update_learning_rate(self.actor.optimizer, self.actor_lr_schedule(1))
        self._tau_b = float(self.tau if self.tau_b is None else self.tau_b)

        if self.target_entropy == "auto":
            self.target_entropy = float(-np.prod(self.env.action_space.shape).astype(np.float32))  # type: ignore[union-attr]
        else:
            self.target_entropy = float(self.target_entropy)

        if isinstance(self.ent_coef, str) and self.ent_coef.startswith("auto"):
            init_value = 1.0
            if "_" in self.ent_coef:
                init_value = float(self.ent_coef.split("_")[1])
                if not init_value > 0.0:
                    raise ValueError(f"The initial value of ent_coef must be > 0, got {self.ent_coef!r}")
            self.log_ent_coef = th.log(th.ones(1, device=self.device) * init_value).requires_grad_(True)
            self.ent_coef_optimizer = th.optim.Adam([self.log_ent_coef], lr=self.alpha_lr_schedule(1))
        else:
            self.ent_coef_tensor = th.tensor(float(self.ent_coef), device=self.device)
            if not float(self.ent_coef_tensor) >= 0.0:
                raise ValueError(
                    f"ent_coef must be 'auto', 'auto_<init>' or a number >= 0, got {self.ent_coef!r}"
                )

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target
        self._actor_params = list(self.actor.parameters())
        self._target_pairs = (
            list(self.critic.parameters()) + list(self.actor.parameters()),
            list(self.critic_target.parameters()) + list(self.actor_target.parameters()),
        )
        self._critic_target_pairs = (list(self.critic.parameters()), list(self.critic_target.parameters()))
        self._actor_target_pairs = (list(self.actor.parameters()), list(self.actor_target.parameters()))

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        """Critic, actor and temperature have their own schedules (``optimizers`` is ignored)."""
        progress = self._current_progress_remaining
        self.logger.record("train/learning_rate", self.lr_schedule(progress))
        update_learning_rate(self.critic.optimizer, self.lr_schedule(progress))
        update_learning_rate(self.actor.optimizer, self.actor_lr_schedule(progress))
        if self.ent_coef_optimizer is not None:
            update_learning_rate(self.ent_coef_optimizer, self.alpha_lr_schedule(progress))

    def _ent_coef(self) -> th.Tensor:
        if self.log_ent_coef is not None:
            return th.exp(self.log_ent_coef.detach())
        return self.ent_coef_tensor

    # ------------------------------------------------------------------ critic step
    def _critic_targets(
        self,
        replay_data: ReplayBufferSamples,
        next_mean: th.Tensor,
        next_std: th.Tensor,
        next_log_prob: th.Tensor,
        ent_coef: th.Tensor,
    ) -> tuple[th.Tensor, th.Tensor]:
        """Expected and sampled targets ``(y_q, y_z)``, each broadcastable to ``(n_members, batch)``."""
        discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
        not_done = (1.0 - replay_data.dones) * discounts  # (batch, 1)
        mu, sigma = select_target_twin(next_mean, next_std, "min")
        z = sample_return(mu, sigma, noise_clip=self.clip_factor)
        soft = ent_coef * next_log_prob
        rewards, not_done = replay_data.rewards.squeeze(-1), not_done.squeeze(-1)
        return rewards + not_done * (mu - soft), rewards + not_done * (z - soft)

    def _critic_step(self, replay_data: ReplayBufferSamples, ent_coef: th.Tensor) -> dict[str, th.Tensor]:
        """One DSAC-T update of all critic ensemble members; returns detached logging values."""
        with th.no_grad():
            next_actions, next_log_prob = self.actor_target.action_log_prob(replay_data.next_observations)
            next_mean, next_std = self.critic_target(replay_data.next_observations, next_actions)
            target_q, target_z = self._critic_targets(
                replay_data, next_mean, next_std, next_log_prob, ent_coef
            )

        mean, std = self.critic(replay_data.observations, replay_data.actions)
        with th.no_grad():
            std_bar = update_running_std(self.critic.std_bar, std, self._tau_b)
            self.critic.std_bar.copy_(std_bar)
        losses = dsac_t_critic_loss(
            mean,
            std,
            target_q,
            target_z,
            std_bar,
            clip_factor=self.clip_factor,
            weights=self._sample_weights(replay_data),
        )
        self.critic.optimizer.zero_grad(set_to_none=True)
        losses.sum().backward()
        self.critic.optimizer.step()
        self._update_priorities(replay_data, mean.detach(), target_q)
        return self._critic_log_values(losses.detach(), mean.detach(), std_bar)

    def _update_priorities(self, replay_data: ReplayBufferSamples, mean: th.Tensor, target_q: th.Tensor) -> None:
        """Prioritized replay: refresh the sampled transitions' importance indicator
        ``pri = (Q_r,mean - Q_r,target)^2`` (averaged over the reward twins)."""
        update = getattr(self.replay_buffer, "update_priorities", None)
        if update is None:
            return
        r = self.policy.reward_members
        td_squared = (mean[r] - th.broadcast_to(target_q, mean.shape)[r]).pow(2).mean(dim=0)
        update(replay_data.indices, td_squared)  # type: ignore[attr-defined]

    def _sample_weights(self, replay_data: ReplayBufferSamples) -> th.Tensor | None:
        """Per-sample importance weights for the critic loss (``None``: uniform replay)."""
        weights = getattr(replay_data, "weights", None)
        return None if weights is None else weights.reshape(-1)

    def _actor_weights(self, replay_data: ReplayBufferSamples) -> th.Tensor | None:
        """The actor's per-state weights: the importance weights normalised to mean 1 (``None``: uniform)."""
        weights = self._sample_weights(replay_data)
        if weights is None or not self.actor_importance_weights:
            return None
        return weights / weights.mean().clamp_min(1e-12)

    def _critic_log_values(
        self, losses: th.Tensor, mean: th.Tensor, std_bar: th.Tensor
    ) -> dict[str, th.Tensor]:
        r = self.policy.reward_members
        return {
            "critic_loss": losses[r].sum(),
            "q_reward": self.policy.reward_q(mean).mean(),
            "critic_std": std_bar[r].mean(),
        }

    # ------------------------------------------------------------------ actor step
    def _actor_step(
        self, obs: th.Tensor, ent_coef: th.Tensor, weights: th.Tensor | None = None
    ) -> dict[str, th.Tensor]:
        """Policy improvement ``min E_w[alpha log pi - min_i mu_i]`` with critic weights frozen
        (``weights``: per-state weights of mean 1, see :meth:`_actor_weights`)."""
        actions_pi, log_prob = self.actor.action_log_prob(obs)
        q_pi = self.policy.reward_value(obs, actions_pi)
        actor_loss = weighted_mean(ent_coef * log_prob - q_pi, weights)
        self.actor.optimizer.zero_grad(set_to_none=True)
        actor_loss.backward(inputs=self._actor_params)  # no gradient into the critics
        self.actor.optimizer.step()
        return {"actor_loss_reward": actor_loss.detach(), **self._temperature_step(log_prob.detach())}

    def _temperature_step(self, log_prob: th.Tensor) -> dict[str, th.Tensor]:
        """``L_alpha = -log_alpha * mean(log pi + target_entropy)``."""
        if self.ent_coef_optimizer is None or self.log_ent_coef is None:
            return {}
        ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy)).mean()
        self.ent_coef_optimizer.zero_grad(set_to_none=True)
        ent_coef_loss.backward()
        self.ent_coef_optimizer.step()
        return {"ent_coef_loss": ent_coef_loss.detach()}

    # ------------------------------------------------------------------ training loop
    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([])
        logs: dict[str, list[th.Tensor]] = {}

        set_progress = getattr(self.replay_buffer, "set_training_progress", None)
        if set_progress is not None:  # e.g. the prioritized replay's annealed beta
            set_progress(1.0 - self._current_progress_remaining)
        for _ in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            if self.use_sde:
                self.actor.reset_noise(batch_size)
                self.actor_target.reset_noise(batch_size)
            ent_coef = self._ent_coef()
            step_logs = self._critic_step(replay_data, ent_coef)
            self._n_updates += 1
            every_critic_step = self.target_update_schedule == "critic"
            if every_critic_step and self._n_updates % self.target_update_interval == 0:
                polyak_update(*self._critic_target_pairs, self.tau)
            if self._n_updates % self.policy_delay == 0:
                step_logs.update(
                    self._actor_step(replay_data.observations, ent_coef, self._actor_weights(replay_data))
                )
                self._n_actor_updates += 1
                if self._n_actor_updates % self.target_update_interval == 0:
                    polyak_update(*(self._actor_target_pairs if every_critic_step else self._target_pairs), self.tau)
            step_logs["ent_coef"] = ent_coef.reshape(())
            for key, value in step_logs.items():
                logs.setdefault(key, []).append(value)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        # The logger keeps only the last value of a key until it dumps, so the means of this call
        # are computed when they are read (dump_logs, the end of learn, flush_train_logs), not at
        # every train() call: with one gradient step per call that saved a host sync per step.
        self._pending_train_logs = logs if logs else None

    def flush_train_logs(self) -> None:
        """Record the means of the last ``train()`` call's values (``train/<key>``) in the logger."""
        logs = getattr(self, "_pending_train_logs", None)
        if not logs:
            return
        self._pending_train_logs = None
        keys = list(logs)
        means = th.stack([th.stack(logs[k]).float().mean() for k in keys]).tolist()  # one host sync
        for key, value in zip(keys, means):
            self.logger.record(f"train/{key}", value)

    def dump_logs(self) -> None:
        self.flush_train_logs()
        super().dump_logs()

    def learn(
        self: SelfDSAC,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "DSAC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfDSAC:
        model = super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
        self.flush_train_logs()
        return model

    def set_parameters(
        self,
        load_path_or_dict: str | TensorDict,
        exact_match: bool = True,
        device: th.device | str = "auto",
    ) -> None:
        """SB3's ``set_parameters`` (which ``load`` calls); target networks missing from the file
        (a model exported small, like the shipped ``sb3_dsach/pretrained/dsach_multilane.zip``)
        are rebuilt as copies of the online networks."""
        if isinstance(load_path_or_dict, dict):
            params = dict(load_path_or_dict)
        else:
            _, params, _ = load_from_zip_file(load_path_or_dict, device=device, load_data=False)
        if "policy" in params:
            params["policy"] = restore_target_networks(params["policy"])
        super().set_parameters(params, exact_match=exact_match, device=device)

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "actor_target",
            "critic",
            "critic_target",
            "_actor_params",
            "_target_pairs",
            "_critic_target_pairs",
            "_actor_target_pairs",
            "_pending_train_logs",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts = ["policy", "actor.optimizer", "critic.optimizer"]
        if self.ent_coef_optimizer is not None:
            saved_pytorch_variables = ["log_ent_coef"]
            state_dicts.append("ent_coef_optimizer")
        else:
            saved_pytorch_variables = ["ent_coef_tensor"]
        return state_dicts, saved_pytorch_variables


def weighted_mean(values: th.Tensor, weights: th.Tensor | None) -> th.Tensor:
    """``mean(values)``, or ``mean(weights * values)`` (``weights`` of shape ``(batch,)``, broadcast over the rest)."""
    if weights is None:
        return values.mean()
    return (values * weights.reshape(-1, *([1] * (values.dim() - 1)))).mean()


def _check_int(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


def _check_train_freq(train_freq: Any) -> None:
    """``train_freq``: an integer >= 1 or a pair ``(n >= 1, "step" | "episode")`` (SB3's forms)."""
    if isinstance(train_freq, tuple) and len(train_freq) == 2:  # also SB3's TrainFreq after loading
        frequency, unit = train_freq
        unit = getattr(unit, "value", unit)
        if unit not in ("step", "episode"):
            raise ValueError(f"train_freq unit must be 'step' or 'episode', got {train_freq!r}")
    else:
        frequency = train_freq
    if isinstance(frequency, bool) or not isinstance(frequency, (int, np.integer)) or frequency < 1:
        raise ValueError(f"train_freq must be an integer >= 1 or (n >= 1, 'step'|'episode'), got {train_freq!r}")


def _check_learning_rate(name: str, value: Any) -> None:
    """A learning rate: a number >= 0 (0 freezes, as rl-zoo3's enjoy loads), or a schedule starting at one."""
    initial = value(1.0) if callable(value) else value
    if isinstance(initial, bool) or not isinstance(initial, (int, float, np.floating)) or not (
        0.0 <= float(initial) < float("inf")
    ):
        shown = f"a schedule starting at {initial!r}" if callable(value) else repr(value)
        raise ValueError(f"{name} must be a finite number >= 0 (or a schedule of them), got {shown}")


__all__ = ["DSAC"]
