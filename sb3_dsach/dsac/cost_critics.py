"""DSAC plus distributional cost critics: the base that DSACH and DSACLag share.

It learns twin distributional *cost* critics from ``info["cost"]`` beside DSAC-T's reward
critics (cost targets without entropy, the twin chosen by ``cost_critic_choice``), stores
transitions in a cost-aware replay buffer, and gives the actor step its two gradients,
``g_r`` and ``g_c`` (:meth:`CostCriticDSAC.actor_gradients`). How the actor combines them is
the subclass's business: the harmonic gradient (DSACH) or a Lagrange multiplier (DSACLag).
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, ReplayBufferSamples

from sb3_dsach.dsac.distributional import sample_return, select_target_twin
from sb3_dsach.dsac.dsac import DSAC, weighted_mean
from sb3_dsach.dsac.policies import COST_CRITIC_CHOICES, DSACHMultiInputPolicy, DSACHPolicy
from sb3_dsach.replay.cost_buffers import CostDictReplayBuffer, CostReplayBuffer

__all__ = ["ActorGradients", "CostCriticDSAC", "statewise_action_gradients"]


def statewise_action_gradients(
    dq_r: th.Tensor, dq_c: th.Tensor, over: th.Tensor, project_reward: bool = False
) -> tuple[th.Tensor, th.Tensor]:
    """Split the actor's action gradients by state: the cost acts alone where it is over budget.

    A state over its budget (``over`` true) keeps only its cost row, rescaled to the length of
    its own reward row (``dq_c[s] * ||dq_r[s]|| / ||dq_c[s]||``, 0 where ``dq_c[s] = 0``); a
    state within its budget keeps only its reward row. So every state's action gradient has the
    reward side's size, and in a dangerous state it points where the cost critic says, however
    small the cost's action gradients are beside the reward's.

    With ``project_reward``, a state over its budget keeps the part of its reward row that does
    not work against its cost row (gradient surgery as in PCGrad, Yu et al. 2020, per state):
    where ``<dq_r[s], dq_c[s]> < 0`` (descending one ascends the other) the reward row loses its
    component along ``dq_c[s]``, else it stays whole, and it stays whole where ``dq_c[s] = 0``.
    So what the cost critic has no opinion on (in the multi-lane scene: steering, where its cost
    surface is flat) is still driven by the reward.

    :param dq_r: reward-side action gradients ``(batch, act_dim)``
    :param dq_c: cost-side action gradients ``(batch, act_dim)``
    :param over: ``(batch,)`` booleans, the states whose ``Q_c`` is above the budget
    :param project_reward: keep the over-budget states' non-conflicting reward part (else 0)
    :return: the new ``(dq_r, dq_c)``; disjoint by state unless ``project_reward``
    """
    if dq_r.shape != dq_c.shape or over.numel() != dq_r.shape[0]:
        raise ValueError(
            f"dq_r {tuple(dq_r.shape)}, dq_c {tuple(dq_c.shape)} and over {tuple(over.shape)} do not match"
        )
    mask = over.reshape(-1, *([1] * (dq_r.dim() - 1))).to(dq_r.dtype)
    with th.no_grad():
        dims = tuple(range(1, dq_r.dim()))
        norm_r = th.linalg.vector_norm(dq_r, dim=dims, keepdim=True)
        norm_c = th.linalg.vector_norm(dq_c, dim=dims, keepdim=True)
        scale = th.where(norm_c > 0, norm_r / norm_c.clamp_min(1e-30), th.zeros_like(norm_c))
    if not project_reward:
        return dq_r * (1.0 - mask), dq_c * (scale * mask)
    with th.no_grad():
        dot = (dq_r * dq_c).sum(dim=dims, keepdim=True)
        # the coefficient of dq_c to remove from dq_r: only where they conflict and dq_c != 0
        coef = th.where(
            norm_c > 0, dot.clamp_max(0.0) / (norm_c * norm_c).clamp_min(1e-30), th.zeros_like(dot)
        )
    return dq_r - dq_c * (coef * mask), dq_c * (scale * mask)


class ActorGradients(NamedTuple):
    """The actor's two gradients, flattened over its parameters, from one forward pass."""

    #: ``g_r = grad mean(alpha log pi - Q_r)``
    reward: th.Tensor
    #: ``g_c = grad mean(Q_c)``
    cost: th.Tensor
    #: ``actor_loss_reward`` and ``actor_loss_cost`` for the logger
    logs: dict[str, th.Tensor]
    #: ``log pi(a|s)`` of the sampled actions, detached (the temperature step uses it)
    log_prob: th.Tensor


class CostCriticDSAC(DSAC):
    """
    :class:`~sb3_dsach.DSAC` plus twin distributional cost critics (ensemble members
    ``n_critics .. 2 n_critics - 1`` of the critic); the base of DSACH and DSACLag.

    Parameters are those of :class:`~sb3_dsach.DSAC`, passed by keyword, plus:

    :param cost_critic_choice: which cost twin the cost targets and ``Q_c`` use, per sample:
        ``"max"`` (pessimistic, default: the cost is not under-estimated) or ``"min"``

    The replay buffer defaults to :class:`~sb3_dsach.replay.CostReplayBuffer`
    (``CostDictReplayBuffer`` for ``Dict`` observations); an env without ``info["cost"]``
    fails on its first step with a message naming the fix. n-step returns are not supported
    (the cost buffer is one-step).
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
        cost_critic_choice: str = "max",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        self.cost_critic_choice = cost_critic_choice
        if _init_setup_model:
            self._setup_model()

    def _check_arguments(self) -> None:
        super()._check_arguments()
        if self.cost_critic_choice not in COST_CRITIC_CHOICES:
            raise ValueError(
                f"cost_critic_choice must be one of {COST_CRITIC_CHOICES}, got {self.cost_critic_choice!r}"
            )
        if self.n_steps != 1:
            raise ValueError(
                f"{type(self).__name__} does not support n-step returns (the cost buffer is one-step), "
                f"got n_steps={self.n_steps}"
            )

    def _setup_model(self) -> None:
        if self.replay_buffer_class is None:
            dict_obs = isinstance(self.observation_space, spaces.Dict)
            self.replay_buffer_class = CostDictReplayBuffer if dict_obs else CostReplayBuffer
        super()._setup_model()
        self.policy.cost_critic_choice = self.cost_critic_choice  # Q_c is the same in training and outside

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
                f"{type(self).__name__} needs a replay buffer whose samples carry `.costs` (e.g. "
                f"sb3_dsach.replay.CostReplayBuffer), got samples of type {type(replay_data).__name__} "
                f"from {type(self.replay_buffer).__name__}"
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
        logs.update(
            cost_critic_loss=losses[c_idx].sum(),
            q_cost=self.policy.cost_q(mean).mean(),
            cost_critic_std=std_bar[c_idx].mean(),
        )
        return logs

    # ------------------------------------------------------------------ actor gradients
    def actor_gradients(
        self,
        obs: th.Tensor,
        ent_coef: th.Tensor | None = None,
        cost_threshold: float | None = None,
        normalize_cost: bool = False,
        weights: th.Tensor | None = None,
        statewise: bool = False,
        project_reward: bool = False,
    ) -> ActorGradients:
        """Flattened ``g_r = grad mean(alpha log pi - Q_r)`` and ``g_c = grad mean(Q_c)`` at states ``obs``.

        The critics are differentiated once with respect to two copies of the action
        (one feeding the reward twins, one the cost twins); the two gradients then flow
        back through the actor with one ``autograd.grad`` call each. Nothing is updated.

        :param obs: a batch of observations (tensor on ``self.device``)
        :param ent_coef: the temperature alpha (default: the current one)
        :param cost_threshold: a cost budget ``d`` on ``Q_c``: ``g_c = grad mean(max(Q_c - d, 0))``,
            so states whose ``Q_c`` is within the budget give no cost gradient (``None``: ``mean(Q_c)``)
        :param normalize_cost: multiply the cost side's action gradients by
            ``k = ||dQ_r/da|| / ||dQ_c/da||`` (Frobenius norms over the batch, ``Q_c`` before the
            budget), which makes ``g_c`` independent of the cost's units (``k = 0`` if ``dQ_c/da = 0``)
        :param weights: per-state weights ``(batch,)`` of mean 1 (the prioritized replay's importance
            weights, see ``DSAC._actor_weights``): every mean over the batch becomes a weighted one,
            for ``g_r`` and ``g_c`` alike (``None``: uniform)
        :param statewise: with a ``cost_threshold``, split the batch by state
            (:func:`statewise_action_gradients`): ``g_r`` from the states within the budget (and
            the entropy term of all), ``g_c`` from those over it, each cost row rescaled to its
            state's reward row (``normalize_cost`` is then not applied)
        :param project_reward: with ``statewise``, the over-budget states keep the part of their
            reward row that does not conflict with their cost row (``statewise_action_gradients``)
        """
        if statewise and cost_threshold is None:
            raise ValueError("statewise=True needs a cost_threshold (the budget that marks a state as over)")
        ent_coef = self._ent_coef() if ent_coef is None else ent_coef
        actions_pi, log_prob = self.actor.action_log_prob(obs)
        n, batch = self.policy.n_critics, actions_pi.shape[0]
        a_r = actions_pi.detach().requires_grad_(True)
        a_c = actions_pi.detach().requires_grad_(True)
        members_actions = th.cat([a_r.unsqueeze(0).expand(n, -1, -1), a_c.unsqueeze(0).expand(n, -1, -1)])
        mean_pi, _ = self.critic(obs, members_actions)
        q_r, q_c = self.policy.reward_q(mean_pi), self.policy.cost_q(mean_pi)
        w = th.ones(batch, device=q_r.device) if weights is None else weights.reshape(batch)
        # d(-mean_w Q_r)/da, d(mean_w Q_c)/da (per-state rows scaled by w / batch)
        dq_r, dq_c = th.autograd.grad(weighted_mean(q_c, w) - weighted_mean(q_r, w), [a_r, a_c])
        extra_logs: dict[str, th.Tensor] = {}
        if normalize_cost and not statewise:
            with th.no_grad():
                norm_c = th.linalg.vector_norm(dq_c)
                scale = th.where(norm_c > 0, th.linalg.vector_norm(dq_r) / norm_c.clamp_min(1e-30), 0.0)
            dq_c = dq_c * scale
            extra_logs["cost_grad_scale"] = scale
        if cost_threshold is not None:
            over = q_c.detach().reshape(-1) > cost_threshold  # per state: Q_c over the budget
            if statewise:
                dq_r, dq_c = statewise_action_gradients(dq_r, dq_c, over, project_reward=project_reward)
            else:  # d mean(relu(Q_c - d))/da = 1[Q_c > d] dQ_c/da
                dq_c = dq_c * over.to(dq_c.dtype).reshape(-1, *([1] * (dq_c.dim() - 1)))
            extra_logs["cost_over_budget"] = over.to(dq_c.dtype).mean()

        params = self._actor_params
        d_log_prob = (ent_coef / batch) * w  # d mean_w(alpha log pi) / d log pi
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
                **extra_logs,
            }
        return ActorGradients(flat_r, flat_c, logs, log_prob.detach())
