"""DSACH: DSAC-T with distributional cost critics and the harmonic actor step (DSAC-H)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, ReplayBufferSamples, Schedule

from sb3_dsach.dsac.cost_critics import CostCriticDSAC
from sb3_dsach.dsac.policies import DSACHPolicy
from sb3_dsach.dsach.cloning import cloning_loss
from sb3_dsach.dsach.harmonic import solve_harmonic

__all__ = ["COST_GRADIENT_SCOPES", "DSACH"]

#: the values of ``DSACH(cost_gradient_scope=...)``
COST_GRADIENT_SCOPES = ("batch", "state", "state_projected")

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
    ``cost_critic_choice``) plus the ones below. The defaults serve a user's own env with a
    cost in ``info["cost"]`` (docs/algorithm.md, "Choosing rho, lambda and the budget"):
    SB3 SAC's update budget (every learning rate 3e-4, ``policy_delay=1``), a cost budget and
    costs in units of the largest one seen. The paper's values (critic lr 1e-4, ``policy_delay=2``, ``cost_budget=None``,
    ``normalize_cost=False``, ``normalize_cost_gradient=False``, for 2e5 iterations of 20 env
    steps) are set in full by ``zoo_configs/dsach.yml`` (multilane-v0). A model saved before
    these options existed loads with them at these defaults; pass the paper's values to
    ``DSACH.load(..., cost_budget=None, normalize_cost=False, normalize_cost_gradient=False)``
    to continue training it as before.

    :param harmonic_rho: harmonic constant rho in [0, 1): radius of the trust ball around
        ``g0 = g_r + cost_weight * g_c`` relative to ``||g0||``; 0 gives the plain weighted sum
    :param cost_weight: the harmonic lambda >= 0 of the actor step: the nominal weight of the
        cost gradient in ``g0`` (with ``normalize_cost``: the reward worth one cost of the largest
        size seen). Not the env's ``cost_weights`` (the terms of the per-step cost in
        ``info["cost"]``); evaluation ranks lanes by ``Q_r - lambda Q_c`` with its own
        ``selection_cost_weight``, which defaults to this value
    :param harmonic_max_iter: bound on the refinement iterations of the exact ``w`` solver
    :param cost_budget: the cost budget ``b >= 0`` in units of the largest per-step cost
        collected so far, ``c_max`` (:attr:`cost_scale`): the actor's cost objective is
        ``mean(max(Q_c - b c_max, 0))``, so a state whose discounted cost-to-go is within
        ``b c_max`` gets no cost gradient. For a 0/1 event cost (a crash) ``b`` is a discounted
        event probability. Until a non-zero cost has been collected there is no cost gradient.
        ``None``: the paper's ``mean(Q_c)``
    :param normalize_cost: the cost critics learn ``c / c_max`` (costs in units of the largest
        one collected so far), so that the cost's units (1, 100 or 400 per crash) change
        nothing in training; ``Q_c`` (``policy.cost_value``, ``train/q_cost``) is then in those
        units (:meth:`cost_value_unit`). ``False``: the paper's raw costs
    :param normalize_cost_gradient: scale the cost side's action gradient ``dQ_c/da`` by
        ``||dQ_r/da|| / ||dQ_c/da||`` (batch norms) before the harmonic solve, so that
        ``cost_weight`` weighs the two sides independently of the reward's and the cost's
        scales. Off by default: it also erases how much reward a unit of cost is worth, and on
        Pendulum it stalls the swing-up (docs/algorithm.md); ``False``: the paper's raw ``g_c``
    :param cost_gradient_scope: where the budget acts. ``"batch"`` (default, and the paper's
        form when ``cost_budget=None``): ``g_r`` and ``g_c`` are gradients of batch means, the
        harmonic solve weighs them once for the whole batch. ``"state"`` (beyond the paper, needs
        a ``cost_budget``): each state in the batch speaks for one side only, a state over its
        budget for the cost, with its cost action gradient rescaled to the length of its reward
        action gradient, a state within it for the reward
        (:func:`sb3_dsach.dsac.cost_critics.statewise_action_gradients`); the harmonic solve then
        combines the two. A dangerous state is then pushed where the cost critic says, however
        small ``dQ_c/da`` is beside ``dQ_r/da``. ``"state_projected"``: as ``"state"``, but a state
        over its budget also keeps the part of its reward action gradient that does not conflict
        with its cost one (per-state gradient surgery), so that, for one, its steering still
        follows the reward where the cost critic has no opinion on it
    :param demonstration_weight: beyond the paper (default 0: off): with demonstrations set
        (:meth:`set_demonstrations`, ``train --demonstrations``), each actor step adds
        ``demonstration_weight * grad mean ||mu(s_d) - a_d||^2`` over a batch of demonstrated
        states and actions to the harmonic direction (a behaviour-cloning term as DDPGfD's),
        where ``mu`` is the policy's deterministic action. ``learn`` refuses a weight > 0 with no
        demonstrations set and no callback that labels them as it runs (the term would be off)
    :param demonstration_overshoot_weight: beyond the paper (default 1: the plain squared error):
        in the cloning term, an error where ``mu`` is above the demonstrated action counts this
        many times (one number for every action entry, or one per entry), so that the policy fits
        a lower expectile of the demonstrated actions instead of their mean
        (:func:`sb3_dsach.dsach.cloning.cloning_loss`). On multilane-v0, ``[k, 1]`` with ``k > 1``
        weighs the longitudinal entry: the policy brakes where the driver might brake
    :param learning_rate: the critics' learning rate (default 3e-4, SB3 SAC's; paper: 1e-4)
    :param actor_learning_rate: the actor's learning rate (3e-4)
    :param alpha_learning_rate: the temperature's learning rate (3e-4)
    :param policy_delay: critic steps per actor step (default 1, SB3 SAC's; paper: 2)
    """

    #: the unit of the normalised cost critics travels with their weights
    warm_start_state: ClassVar[tuple[str, ...]] = ("cost_scale",)

    def __init__(
        self,
        policy: str | type[DSACHPolicy],
        env: GymEnv | str,
        harmonic_rho: float = 0.9,
        cost_weight: float = 1.0,
        harmonic_max_iter: int = 20,
        cost_budget: float | None = 0.1,
        normalize_cost: bool = True,
        normalize_cost_gradient: bool = False,
        cost_gradient_scope: str = "batch",
        demonstration_weight: float = 0.0,
        demonstration_overshoot_weight: float | Sequence[float] = 1.0,
        learning_rate: float | Schedule = 3e-4,
        actor_learning_rate: float | Schedule = 3e-4,
        alpha_learning_rate: float | Schedule = 3e-4,
        policy_delay: int = 1,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            actor_learning_rate=actor_learning_rate,
            alpha_learning_rate=alpha_learning_rate,
            policy_delay=policy_delay,
            _init_setup_model=False,
            **kwargs,
        )
        self.harmonic_rho = harmonic_rho
        self.cost_weight = cost_weight
        self.harmonic_max_iter = harmonic_max_iter
        self.cost_budget = cost_budget
        self.normalize_cost = normalize_cost
        self.normalize_cost_gradient = normalize_cost_gradient
        self.cost_gradient_scope = cost_gradient_scope
        self.demonstration_weight = demonstration_weight
        self.demonstration_overshoot_weight = demonstration_overshoot_weight
        #: demonstrated ``(observations, actions)`` of the behaviour-cloning term (not in the model
        #: file; checkpoints keep it, sb3_dsach.workflow.checkpoint)
        self.demonstrations: tuple[th.Tensor, th.Tensor] | None = None
        self._demonstration_store: tuple[th.Tensor, th.Tensor] | None = None  # append_demonstrations' room
        #: largest ``|info["cost"]|`` collected so far (the unit of ``cost_budget``)
        self.cost_scale = 0.0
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
        budget = self.cost_budget
        if budget is not None and (
            isinstance(budget, bool) or not isinstance(budget, (int, float)) or not (0.0 <= budget < math.inf)
        ):
            raise ValueError(f"cost_budget must be None or a finite number >= 0, got {budget!r}")
        for name in ("normalize_cost", "normalize_cost_gradient"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        scope = self.cost_gradient_scope
        if scope not in COST_GRADIENT_SCOPES:
            raise ValueError(
                f"cost_gradient_scope must be one of {', '.join(map(repr, COST_GRADIENT_SCOPES))}, got {scope!r}"
            )
        if scope != "batch" and budget is None:
            raise ValueError(f"cost_gradient_scope={scope!r} needs a cost_budget (got cost_budget=None)")
        if scope != "batch" and self.normalize_cost_gradient:
            raise ValueError(
                f"cost_gradient_scope={scope!r} rescales the cost gradient per state; "
                "set normalize_cost_gradient=False (got True)"
            )
        beta = self.demonstration_weight
        if isinstance(beta, bool) or not isinstance(beta, (int, float)) or not (0.0 <= beta < math.inf):
            raise ValueError(f"demonstration_weight must be a finite number >= 0, got {beta!r}")
        self._overshoot_weights()  # refuses a bad demonstration_overshoot_weight

    def _overshoot_weights(self) -> tuple[float, ...] | None:
        """``demonstration_overshoot_weight`` as one weight per action entry (``None``: all 1)."""
        value = getattr(self, "demonstration_overshoot_weight", 1.0)
        dim = int(np.prod(self.action_space.shape))
        entries = [value] * dim if isinstance(value, (int, float)) and not isinstance(value, bool) else value
        try:
            weights = tuple(entries)
        except TypeError:
            weights = ()
        if len(weights) != dim or not all(
            isinstance(w, (int, float)) and not isinstance(w, bool) and 0.0 < w < math.inf for w in weights
        ):
            raise ValueError(
                f"demonstration_overshoot_weight must be a finite number > 0 or {dim} of them (one per action entry), "
                f"got {value!r}"
            )
        return None if all(w == 1.0 for w in weights) else tuple(float(w) for w in weights)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "demonstrations", "_demonstration_store"]

    def set_demonstrations(self, observations: np.ndarray, actions: np.ndarray) -> None:
        """The demonstrated states and (scaled) actions the behaviour-cloning term samples from
        (``demonstration_weight``); ``add_demonstrations`` sets them. ``save`` leaves them out; a
        checkpoint (:func:`sb3_dsach.workflow.checkpoint.save_checkpoint`) keeps them."""
        obs = np.asarray(observations, dtype=np.float32).reshape(-1, *self.observation_space.shape)
        act = np.asarray(actions, dtype=np.float32).reshape(-1, *self.action_space.shape)
        if len(obs) != len(act) or len(obs) == 0:
            raise ValueError(
                f"demonstrations need as many observations as actions (> 0): {len(obs)}, {len(act)}"
            )
        self.demonstrations = (th.as_tensor(obs, device=self.device), th.as_tensor(act, device=self.device))
        self._demonstration_store = None

    def append_demonstrations(self, observations: np.ndarray, actions: np.ndarray) -> None:
        """Add pairs to the behaviour-cloning set (after :meth:`set_demonstrations`' or alone), e.g.
        the scripted driver's actions in the learner's own states (``train --driver-labels``,
        DAgger's aggregation). Storage grows by doubling; ``save`` leaves the set out, a checkpoint
        keeps it."""
        obs = np.asarray(observations, dtype=np.float32).reshape(-1, *self.observation_space.shape)
        act = np.asarray(actions, dtype=np.float32).reshape(-1, *self.action_space.shape)
        if len(obs) != len(act):
            raise ValueError(f"demonstrations need as many observations as actions: {len(obs)}, {len(act)}")
        n_old = 0 if self.demonstrations is None else len(self.demonstrations[0])
        if n_old == 0 and len(obs) == 0:  # an empty set would fail later, deep inside the actor step
            raise ValueError("append_demonstrations got 0 pairs and holds none: give at least one pair")
        n_new = n_old + len(obs)
        store = self._demonstration_store
        if store is None or len(store[0]) < n_new:
            capacity = max(n_new, 2 * (0 if store is None else len(store[0])), 1024)
            grown = (
                th.empty((capacity, *obs.shape[1:]), dtype=th.float32, device=self.device),
                th.empty((capacity, *act.shape[1:]), dtype=th.float32, device=self.device),
            )
            if n_old:
                grown[0][:n_old] = self.demonstrations[0]  # type: ignore[index]
                grown[1][:n_old] = self.demonstrations[1]  # type: ignore[index]
            store = self._demonstration_store = grown
        store[0][n_old:n_new] = th.as_tensor(obs, device=self.device)
        store[1][n_old:n_new] = th.as_tensor(act, device=self.device)
        self.demonstrations = (store[0][:n_new], store[1][:n_new])

    def _no_demonstrations_message(self) -> str:
        return (
            f"demonstration_weight={self.demonstration_weight!r} needs demonstrations: call set_demonstrations() "
            "or learn with a DriverLabelCallback (sb3-dsach train --demonstrations N or --driver-labels K), "
            "or set demonstration_weight=0"
        )

    def _demonstration_gradient(self) -> tuple[th.Tensor, th.Tensor]:
        """``grad mean ||mu(s_d) - a_d||^2`` (flattened over the actor's parameters; with
        ``demonstration_overshoot_weight``, :func:`~sb3_dsach.dsach.cloning.cloning_loss`) and the
        loss, over ``batch_size`` demonstrated pairs drawn uniformly."""
        obs, act = self.demonstrations  # type: ignore[misc]
        idx = th.randint(len(obs), (self.batch_size,), device=obs.device)
        mu = self.actor(obs[idx], deterministic=True)
        weights = self._overshoot_weights()
        overshoot = None if weights is None else th.tensor(weights, dtype=mu.dtype, device=mu.device)
        loss = cloning_loss(mu, act[idx], overshoot)
        grads = th.autograd.grad(loss, self._actor_params, materialize_grads=True)
        return th.cat([g.reshape(-1) for g in grads]), loss.detach()

    def _update_info_buffer(self, infos: list[dict[str, Any]], dones: np.ndarray | None = None) -> None:
        """SB3's episode statistics, plus the running ``cost_scale = max |info["cost"]|`` (host side, no sync)."""
        super()._update_info_buffer(infos, dones)
        self.update_cost_scale(infos)

    def update_cost_scale(self, infos: list[dict[str, Any]]) -> None:
        """Raise ``cost_scale`` to the largest finite ``|info["cost"]|`` of ``infos`` (own rollouts
        and stored demonstrations alike)."""
        for info in infos:
            cost = info.get("cost")
            if cost is not None and math.isfinite(float(cost)):
                self.cost_scale = max(self.cost_scale, abs(float(cost)))

    def load_replay_buffer(self, path: Any, truncate_last_traj: bool = True) -> None:
        """SB3's, plus ``cost_scale`` raised to the largest cost stored in the loaded buffer."""
        super().load_replay_buffer(path, truncate_last_traj)
        buffer = self.replay_buffer
        size = buffer.buffer_size if getattr(buffer, "full", False) else getattr(buffer, "pos", 0)
        costs = getattr(buffer, "costs", None)
        if costs is not None and size > 0:
            self.cost_scale = max(getattr(self, "cost_scale", 0.0), float(np.abs(costs[:size]).max()))

    def cost_value_unit(self) -> float:
        """What one unit of ``Q_c`` is in the env's cost units: ``cost_scale`` with
        ``normalize_cost`` (once a cost was collected), else 1."""
        scale = getattr(self, "cost_scale", 0.0)
        return scale if getattr(self, "normalize_cost", False) and scale > 0.0 else 1.0

    def cost_threshold(self) -> float | None:
        """The budget on the critic's ``Q_c``, ``cost_budget * c_max`` in the critic's units
        (``None``: no budget; ``inf`` until a non-zero cost has been collected, so that no cost
        gradient acts before)."""
        if self.cost_budget is None:
            return None
        scale = getattr(self, "cost_scale", 0.0)
        if scale == 0.0:  # no cost collected yet: Q_c's true value is 0, its gradient only noise
            return math.inf
        return float(self.cost_budget) * scale / self.cost_value_unit()

    # ------------------------------------------------------------------ critic step
    def _critic_targets(
        self,
        replay_data: ReplayBufferSamples,
        next_mean: th.Tensor,
        next_std: th.Tensor,
        next_log_prob: th.Tensor,
        ent_coef: th.Tensor,
    ) -> tuple[th.Tensor, th.Tensor]:
        """The cost rows' targets from ``c / c_max`` when ``normalize_cost`` (see :meth:`cost_value_unit`)."""
        unit = self.cost_value_unit()
        costs = getattr(replay_data, "costs", None)
        if unit != 1.0 and costs is not None:
            replay_data = replay_data._replace(costs=costs / unit)  # type: ignore[attr-defined]
        return super()._critic_targets(replay_data, next_mean, next_std, next_log_prob, ent_coef)

    # ------------------------------------------------------------------ actor step
    def _write_actor_grad(self, flat_grad: th.Tensor) -> None:
        """Write a flattened gradient into the actor parameters' ``.grad`` (vector_to_parameters style)."""
        offset = 0
        for param in self._actor_params:
            numel = param.numel()
            param.grad = flat_grad[offset : offset + numel].view_as(param)
            offset += numel

    def _actor_step(
        self, obs: th.Tensor, ent_coef: th.Tensor, weights: th.Tensor | None = None
    ) -> dict[str, th.Tensor]:
        """Harmonic policy iteration: theta <- Adam step along h(g_r, g_c) (``weights``: per-state, mean 1)."""
        g_r, g_c, logs, log_prob = self.actor_gradients(
            obs,
            ent_coef,
            cost_threshold=self.cost_threshold(),
            normalize_cost=bool(getattr(self, "normalize_cost_gradient", False)),
            weights=weights,
            statewise=getattr(self, "cost_gradient_scope", "batch") != "batch",
            project_reward=getattr(self, "cost_gradient_scope", "batch") == "state_projected",
        )
        solution = solve_harmonic(
            g_r,
            g_c,
            lam=float(self.cost_weight),
            rho=float(self.harmonic_rho),
            max_iter=self.harmonic_max_iter,
        )
        h = solution.h
        beta = float(getattr(self, "demonstration_weight", 0.0))
        if beta > 0.0:
            if getattr(self, "demonstrations", None) is None:
                raise ValueError(self._no_demonstrations_message())
            g_bc, bc_loss = self._demonstration_gradient()
            h = h + beta * g_bc
            logs["demonstration_loss"] = bc_loss
        self._write_actor_grad(h)
        self.actor.optimizer.step()
        logs.update(
            grad_cosine=th.tensor(solution.cosine, device=self.device),
            conflict_fraction=th.tensor(float(solution.conflict), device=self.device),
            harmonic_w=th.tensor(solution.w, device=self.device),
            cost_scale=th.tensor(getattr(self, "cost_scale", 0.0), device=self.device),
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
        if (
            float(getattr(self, "demonstration_weight", 0.0)) > 0.0
            and getattr(self, "demonstrations", None) is None
            and not _feeds_demonstrations(callback)
        ):
            raise ValueError(self._no_demonstrations_message())  # the term would silently be off
        if float(getattr(self, "demonstration_weight", 0.0)) > 0.0 and self.get_vec_normalize_env() is not None:
            # the actor sees normalised observations, the stored demonstrations are raw ones
            raise ValueError(
                f"demonstration_weight={self.demonstration_weight!r} with a VecNormalize env is not supported: "
                "the demonstrated observations are not normalised; train without VecNormalize or set demonstration_weight=0"
            )
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )


def _feeds_demonstrations(callback: MaybeCallback) -> bool:
    """Whether ``callback`` (a callback, a list of them, a ``CallbackList``, or a child of an
    ``EventCallback``) holds one that fills the behaviour-cloning set as it runs
    (``feeds_demonstrations``, e.g. :class:`sb3_dsach.workflow.demonstrations.DriverLabelCallback`)."""
    if callback is None:
        return False
    if isinstance(callback, (list, tuple)):
        return any(_feeds_demonstrations(c) for c in callback)
    if getattr(callback, "feeds_demonstrations", False):
        return True
    children = getattr(callback, "callbacks", None)  # CallbackList
    if isinstance(children, (list, tuple)) and _feeds_demonstrations(children):
        return True
    child = getattr(callback, "callback", None)  # EventCallback
    return child is not None and child is not callback and _feeds_demonstrations(child)
