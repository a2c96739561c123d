"""Networks of DSAC and DSACH: squashed-Gaussian actor (SB3's), distributional critics.

The twin critics (and, for DSACH, the twin cost critics) are the members of one
*ensemble* MLP whose layers are batched matrix products: every member has its own
weights and initialisation, exactly as separate networks would, but all members run
in one ``baddbmm`` per layer. Adam is element-wise, so one optimiser over the ensemble
equals one optimiser per network. Member order: reward twins ``0 .. n_critics-1``,
then (DSACH) cost twins ``n_critics .. 2 n_critics - 1``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel, BasePolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    CombinedExtractor,
    FlattenExtractor,
    get_actor_critic_arch,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.sac.policies import Actor
from torch import nn
from torch.nn import functional as F

__all__ = [
    "DSACHMultiInputPolicy",
    "DSACHPolicy",
    "DSACMultiInputPolicy",
    "DSACPolicy",
    "DistributionalCritic",
    "EnsembleMLP",
    "MlpPolicy",
    "MultiInputPolicy",
    "COST_CRITIC_CHOICES",
    "TARGET_NETWORKS",
    "pessimistic_cost",
    "restore_target_networks",
]

DEFAULT_NET_ARCH = [256, 256, 256]


class EnsembleLinear(nn.Module):
    """``n_members`` independent linear layers evaluated as one batched matrix product.

    Input ``(batch, in)`` (shared by all members) or ``(n_members, batch, in)``;
    output ``(n_members, batch, out)``. Initialised like ``nn.Linear`` for each member.
    """

    def __init__(self, n_members: int, in_features: int, out_features: int):
        super().__init__()
        self.n_members, self.in_features, self.out_features = n_members, in_features, out_features
        self.weight = nn.Parameter(th.empty(n_members, in_features, out_features))
        self.bias = nn.Parameter(th.empty(n_members, 1, out_features))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        bound = 1.0 / math.sqrt(self.in_features) if self.in_features > 0 else 0.0
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: th.Tensor) -> th.Tensor:
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(self.n_members, -1, -1)
        return th.baddbmm(self.bias, x, self.weight)

    def extra_repr(self) -> str:
        return f"n_members={self.n_members}, in_features={self.in_features}, out_features={self.out_features}"


class EnsembleMLP(nn.Sequential):
    """MLP of :class:`EnsembleLinear` layers: ``in -> net_arch... -> out`` with ``activation_fn``."""

    def __init__(
        self,
        n_members: int,
        in_features: int,
        out_features: int,
        net_arch: list[int],
        activation_fn: type[nn.Module],
    ):
        layers: list[nn.Module] = []
        last = in_features
        for width in net_arch:
            layers += [EnsembleLinear(n_members, last, width), activation_fn()]
            last = width
        layers.append(EnsembleLinear(n_members, last, out_features))
        super().__init__(*layers)


class DistributionalCritic(BaseModel):
    """Gaussian return distributions ``Z_i(s, a) = N(mu_i, sigma_i^2)`` of ``n_members`` critics.

    Each member is an MLP with two outputs: the mean and a raw value mapped to
    ``sigma = softplus(raw)``. The buffer ``std_bar`` holds the running mean std of
    each member (DSAC-T's ``sigma_bar``; negative until the first update); being a
    registered buffer, it is saved and loaded with the policy.

    :param observation_space: observation space
    :param action_space: action space
    :param net_arch: hidden layer sizes
    :param features_extractor: network to extract features (a ``nn.Flatten()`` for vectors)
    :param features_dim: number of features
    :param activation_fn: activation function
    :param normalize_images: whether to divide images by 255
    :param n_members: number of critics in the ensemble (2 twins, or 4 for reward and cost twins)
    :param share_features_extractor: whether the features extractor is shared with the actor
    """

    features_extractor: BaseFeaturesExtractor
    std_bar: th.Tensor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.GELU,
        normalize_images: bool = True,
        n_members: int = 2,
        share_features_extractor: bool = False,
    ):
        super().__init__(
            observation_space,
            action_space,
            features_extractor=features_extractor,
            normalize_images=normalize_images,
        )
        if n_members < 1:
            raise ValueError(f"n_members must be >= 1, got {n_members}")
        self.share_features_extractor = share_features_extractor
        self.n_members = n_members
        self.q_net = EnsembleMLP(
            n_members, features_dim + get_action_dim(action_space), 2, net_arch, activation_fn
        )
        self.register_buffer("std_bar", -th.ones(n_members))

    def forward(self, obs: PyTorchObs, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Means and standard deviations, each of shape ``(n_members, batch)``.

        :param obs: observations (batch first)
        :param actions: ``(batch, action_dim)`` for all members, or ``(n_members, batch, action_dim)``
        """
        # Learn a shared features extractor with the policy loss only (as SB3's ContinuousCritic).
        with th.set_grad_enabled(not self.share_features_extractor and th.is_grad_enabled()):
            features = self.extract_features(obs, self.features_extractor)
        if actions.dim() == 3:
            features = features.unsqueeze(0).expand(actions.shape[0], -1, -1)
        out = self.q_net(th.cat([features, actions], dim=-1))
        return out[..., 0], F.softplus(out[..., 1])


class DSACPolicy(BasePolicy):
    """Actor, target actor, distributional twin critics and their targets, for DSAC.

    :param observation_space: observation space
    :param action_space: action space
    :param lr_schedule: learning-rate schedule of the critics (the actor's optimiser
        learning rate is set by the algorithm)
    :param net_arch: hidden layers of actor and critics (list, or ``dict(pi=..., qf=...)``);
        default ``[256, 256, 256]``
    :param activation_fn: activation function (default GELU, as DSAC-T)
    :param use_sde: whether to use gSDE (SB3's option; off by default)
    :param log_std_init: initial log std (gSDE only)
    :param use_expln: gSDE option
    :param clip_mean: clip the mean output with gSDE
    :param features_extractor_class: features extractor to use
    :param features_extractor_kwargs: its keyword arguments
    :param normalize_images: whether to divide images by 255
    :param optimizer_class: optimiser class (Adam)
    :param optimizer_kwargs: extra optimiser keyword arguments
    :param n_critics: number of twin critics per objective (2)
    :param share_features_extractor: share the features extractor between actor and critic
    """

    n_objectives: ClassVar[int] = 1
    actor: Actor
    actor_target: Actor
    critic: DistributionalCritic
    critic_target: DistributionalCritic

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.GELU,
        use_sde: bool = False,
        log_std_init: float = -3,
        use_expln: bool = False,
        clip_mean: float = 2.0,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
    ):
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
            normalize_images=normalize_images,
        )
        if net_arch is None:
            net_arch = list(DEFAULT_NET_ARCH)
        if n_critics < 1:
            raise ValueError(f"n_critics must be >= 1, got {n_critics}")
        actor_arch, critic_arch = get_actor_critic_arch(net_arch)

        self.net_arch = net_arch
        self.activation_fn = activation_fn
        self.n_critics = n_critics
        self.net_args = {
            "observation_space": self.observation_space,
            "action_space": self.action_space,
            "activation_fn": self.activation_fn,
            "normalize_images": normalize_images,
        }
        self.actor_kwargs = {
            **self.net_args,
            "net_arch": actor_arch,
            "use_sde": use_sde,
            "log_std_init": log_std_init,
            "use_expln": use_expln,
            "clip_mean": clip_mean,
        }
        self.critic_kwargs = {
            **self.net_args,
            "net_arch": critic_arch,
            "n_members": n_critics * self.n_objectives,
            "share_features_extractor": share_features_extractor,
        }
        self.share_features_extractor = share_features_extractor
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        self.actor = self.make_actor()
        self.actor.optimizer = self.optimizer_class(
            self.actor.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )
        # The target actor (DSAC-T) has its own features extractor and is never optimised.
        self.actor_target = self.make_actor(features_extractor=None)
        self.actor_target.load_state_dict(self.actor.state_dict())

        if self.share_features_extractor:
            self.critic = self.make_critic(features_extractor=self.actor.features_extractor)
            critic_parameters = [
                p for name, p in self.critic.named_parameters() if "features_extractor" not in name
            ]
        else:
            self.critic = self.make_critic(features_extractor=None)
            critic_parameters = list(self.critic.parameters())
        self.critic_target = self.make_critic(features_extractor=None)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.critic.optimizer = self.optimizer_class(
            critic_parameters, lr=lr_schedule(1), **self.optimizer_kwargs
        )

        # Target networks are always in eval mode and never need gradients.
        self.actor_target.set_training_mode(False)
        self.critic_target.set_training_mode(False)
        self.actor_target.requires_grad_(False)
        self.critic_target.requires_grad_(False)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                net_arch=self.net_arch,
                activation_fn=self.net_args["activation_fn"],
                use_sde=self.actor_kwargs["use_sde"],
                log_std_init=self.actor_kwargs["log_std_init"],
                use_expln=self.actor_kwargs["use_expln"],
                clip_mean=self.actor_kwargs["clip_mean"],
                n_critics=self.n_critics,
                lr_schedule=self._dummy_schedule,
                optimizer_class=self.optimizer_class,
                optimizer_kwargs=self.optimizer_kwargs,
                features_extractor_class=self.features_extractor_class,
                features_extractor_kwargs=self.features_extractor_kwargs,
                share_features_extractor=self.share_features_extractor,
            )
        )
        return data

    def reset_noise(self, batch_size: int = 1) -> None:
        """Sample new weights for the exploration matrix (gSDE only)."""
        self.actor.reset_noise(batch_size=batch_size)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return Actor(**actor_kwargs).to(self.device)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> DistributionalCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return DistributionalCritic(**critic_kwargs).to(self.device)

    @property
    def reward_members(self) -> slice:
        """Ensemble members that are reward critics."""
        return slice(0, self.n_critics)

    def reward_q(self, member_means: th.Tensor) -> th.Tensor:
        """``Q_r`` from the critic's member means ``(n_members, batch)``: the minimum over the reward twins.

        The one place that turns critic outputs into ``Q_r`` (training, logging, evaluation).
        """
        return member_means[self.reward_members].min(dim=0).values

    def reward_value(self, obs: PyTorchObs, actions: th.Tensor) -> th.Tensor:
        """``Q_r(s, a)``: minimum over the reward twins of the mean, shape ``(batch,)``.

        :param obs: preprocessed-ready observation tensor on ``self.device``
        :param actions: actions in the policy's ``[-1, 1]`` scale
        """
        mean, _ = self.critic(obs, actions)
        return self.reward_q(mean)

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.actor(observation, deterministic)

    def set_training_mode(self, mode: bool) -> None:
        # SB3 switches modes three times per collect/train cycle; each switch walks every module
        if self.training == mode and self.actor.training == mode and self.critic.training == mode:
            return
        self.actor.set_training_mode(mode)
        self.critic.set_training_mode(mode)
        self.training = mode


#: target network -> the online network it tracks (state-dict prefixes of a DSAC policy)
TARGET_NETWORKS = {"critic_target.": "critic.", "actor_target.": "actor."}


def restore_target_networks(policy_state: dict[str, th.Tensor]) -> dict[str, th.Tensor]:
    """A policy state dict with missing target networks added as copies of the online ones.

    A model file made small for shipping (:mod:`sb3_dsach.pretrained.export`) has no targets; a
    copy is exact for acting and a sensible start for further training. Present targets stay.
    """
    state = dict(policy_state)
    for target, online in TARGET_NETWORKS.items():
        if any(key.startswith(target) for key in state):
            continue
        for key in [k for k in state if k.startswith(online)]:
            state[target + key[len(online) :]] = state[key].clone()
    return state


#: which cost twin ``Q_c`` takes, per sample
COST_CRITIC_CHOICES = ("max", "min")


def pessimistic_cost(cost_means: th.Tensor, choice: str = "max") -> th.Tensor:
    """``Q_c`` from the cost twins' means ``(n_critics, batch)``: their max (``"max"``) or min (``"min"``)."""
    if choice == "max":
        return cost_means.max(dim=0).values
    if choice == "min":
        return cost_means.min(dim=0).values
    raise ValueError(f"cost critic choice must be 'max' or 'min', got {choice!r}")


class DSACHPolicy(DSACPolicy):
    """DSAC policy plus twin distributional cost critics (ensemble members ``n_critics ..``)."""

    n_objectives: ClassVar[int] = 2
    #: which cost twin ``cost_value`` takes; the algorithm sets it from its ``cost_critic_choice``
    cost_critic_choice: str = "max"

    @property
    def cost_members(self) -> slice:
        """Ensemble members that are cost critics."""
        return slice(self.n_critics, 2 * self.n_critics)

    def cost_q(self, member_means: th.Tensor) -> th.Tensor:
        """``Q_c`` from the critic's member means ``(n_members, batch)``: the cost twins per ``cost_critic_choice``.

        The one place that turns critic outputs into ``Q_c`` (training, logging, evaluation).
        """
        return pessimistic_cost(member_means[self.cost_members], self.cost_critic_choice)

    def cost_value(self, obs: PyTorchObs, actions: th.Tensor) -> th.Tensor:
        """``Q_c(s, a)`` over the cost twins' means per ``cost_critic_choice`` (max: pessimistic), shape ``(batch,)``."""
        mean, _ = self.critic(obs, actions)
        return self.cost_q(mean)


class DSACMultiInputPolicy(DSACPolicy):
    """DSAC policy for ``Dict`` observation spaces (SB3's ``CombinedExtractor``)."""

    def __init__(
        self,
        *args: Any,
        features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor,
        **kwargs: Any,
    ):
        super().__init__(*args, features_extractor_class=features_extractor_class, **kwargs)


class DSACHMultiInputPolicy(DSACHPolicy):
    """DSACH policy for ``Dict`` observation spaces (SB3's ``CombinedExtractor``)."""

    def __init__(
        self,
        *args: Any,
        features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor,
        **kwargs: Any,
    ):
        super().__init__(*args, features_extractor_class=features_extractor_class, **kwargs)


MlpPolicy = DSACPolicy
MultiInputPolicy = DSACMultiInputPolicy
