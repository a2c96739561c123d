"""Scripted-driver demonstrations in an off-policy model's replay buffer (beyond the paper).

:func:`add_demonstrations` drives ``model.n_envs`` copies of ``multilane-v0`` with the
rule-based driver (:mod:`sb3_dsach.envs.scripted`) in lockstep and stores every transition
the way the model's own rollouts are stored (SB3's ``_store_transition``: terminal
observations, timeouts, ``info["cost"]`` for the cost buffers, the prioritized buffer's
event types). The critics then learn, off-policy, from states and actions the learner
rarely reaches by itself: the braking approach to a slow queue, a yield at a junction.
The transitions age out of the buffer like any other (DDPGfD's demonstration replay, Vecerik
et al. 2017, without its permanent demonstration store). By default the actor still follows
only its critics; DSACH's ``demonstration_weight`` adds DDPGfD's behaviour-cloning term on the
same demonstrations (:meth:`sb3_dsach.DSACH.set_demonstrations`, which this function calls).

:class:`DriverLabelCallback` is DAgger's aggregation (Ross et al. 2011) for the same term: while
the learner drives, the scripted driver labels the learner's *own* states with what it would do
there, and those pairs join the cloning set, so the term also pulls where the learner goes and
the driver never went (a gap already too short, a drift to the road's edge).

``sb3-dsach train --demonstrations N`` calls it once, before learning starts (on ``--resume``
only for the behaviour-cloning term: the checkpointed buffer holds the transitions already).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

#: demonstration scenarios use the seeds ``DEMONSTRATION_SEED_BASE + 1000 * seed + i``:
#: below the evaluation seeds (``HELD_OUT_SEED_BASE`` = 10_000_000), apart from SB3's training seeds
DEMONSTRATION_SEED_BASE = 5_000_000

__all__ = [
    "DEMONSTRATION_SEED_BASE",
    "DriverLabelCallback",
    "add_demonstrations",
    "demonstration_seed",
    "noise_scales",
]


def demonstration_seed(seed: int) -> int:
    """The first scenario seed of the demonstrations of a run with random seed ``seed``."""
    return DEMONSTRATION_SEED_BASE + 1000 * int(seed)


def add_demonstrations(
    model: Any,
    n_steps: int,
    env_id: str = "multilane-v0",
    env_kwargs: dict[str, Any] | None = None,
    seed: int = 0,
    driver: str = "idm",
    driver_kwargs: dict[str, Any] | None = None,
    into_buffer: bool = True,
    action_noise: float | Sequence[float] = 0.0,
) -> dict[str, float]:
    """Store at least ``n_steps`` env steps of the scripted ``driver`` in ``model.replay_buffer``.

    :param model: an SB3 off-policy model with its replay buffer (``model.n_envs`` scenes are
        driven side by side, as many as the buffer's env dimension)
    :param n_steps: env steps to store (rounded up to a multiple of ``model.n_envs``); 0: none
    :param env_id: a ``multilane-v0`` id (the scripted driver reads that env's state)
    :param env_kwargs: ``gym.make`` keyword arguments; pass the run's own (its cost weights)
    :param seed: scenario ``i`` is seeded ``seed + i`` at the first reset
    :param driver: a key of :data:`sb3_dsach.envs.scripted.SCRIPTED_DRIVERS`
    :param driver_kwargs: the driver's parameters (default: it follows the reference lane, as
        the reward asks, ``follow_reference=True``)
    :param into_buffer: store the transitions in the replay buffer (False: only hand them to
        DSACH's behaviour-cloning term, as a resumed run does, whose buffer already has them)
    :param action_noise: DART's noise injection (Laskey et al. 2017; beyond the paper): the env
        is driven with the driver's action plus Gaussian noise of this standard deviation (in
        the policy's [-1, 1] scale, clipped; one number for every action entry or one per entry),
        so that the driver also shows how it recovers from states a little off its own path.
        The buffer stores the action driven; the cloning set pairs each state with the driver's
        own, noise-free action. 0 (the default): the driver's action as it is
    :return: ``steps``, ``episodes`` (ended), ``collisions``, ``out_of_area``, ``mean_reward``,
        ``mean_cost`` of what was stored
    """
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_dsach.envs.scripted import make_scripted_driver
    from sb3_dsach.replay.cost_buffers import costs_from_infos

    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
        raise ValueError(f"demonstration steps must be an integer >= 0, got {n_steps!r}")
    if getattr(model, "replay_buffer", None) is None:
        raise ValueError(f"{type(model).__name__} has no replay buffer to store demonstrations in")
    sigma = noise_scales(action_noise, int(np.prod(model.action_space.shape)))
    stats: dict[str, float] = dict.fromkeys(("steps", "episodes", "collisions", "out_of_area"), 0)
    stats.update(mean_reward=0.0, mean_cost=0.0)
    if n_steps == 0:
        return stats
    kwargs = dict(env_kwargs or {})
    n = int(model.n_envs)
    vec = DummyVecEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)])
    params = {"follow_reference": True, **(driver_kwargs or {})}
    drivers = [make_scripted_driver(driver, e, **params) for e in vec.envs]
    vec.seed(int(seed))
    noise_rng = np.random.default_rng(int(seed))
    obs = vec.reset()
    model._last_obs, model._last_original_obs = obs, obs
    reward_sum = cost_sum = 0.0
    demo_obs, demo_actions = [], []
    try:
        while stats["steps"] < n_steps:
            actions = np.stack([d() for d in drivers]).astype(np.float32)
            label_actions = model.policy.scale_action(actions)
            buffer_actions = label_actions
            if sigma is not None:
                noise = noise_rng.standard_normal(label_actions.shape) * sigma
                buffer_actions = np.clip(label_actions + noise, -1.0, 1.0).astype(np.float32)
                actions = model.policy.unscale_action(buffer_actions).astype(np.float32)
            new_obs, rewards, dones, infos = vec.step(actions)
            costs = costs_from_infos(infos, n)
            if hasattr(model, "update_cost_scale"):  # DSACH's c_max, as its own rollouts raise it
                model.update_cost_scale(infos)
            demo_obs.append(model._last_original_obs)
            demo_actions.append(label_actions)
            if into_buffer:
                model._store_transition(model.replay_buffer, buffer_actions, new_obs, rewards, dones, infos)
            model._last_obs, model._last_original_obs = new_obs, new_obs
            stats["steps"] += n
            stats["episodes"] += int(dones.sum())
            stats["collisions"] += sum(bool(i.get("crashed")) for i, d in zip(infos, dones) if d)
            stats["out_of_area"] += sum(bool(i.get("out_of_area")) for i, d in zip(infos, dones) if d)
            reward_sum += float(rewards.sum())
            cost_sum += float(costs.sum())
    finally:
        vec.close()
        # the model's own rollouts start from a fresh reset of its env
        model._last_obs, model._last_original_obs = None, None
    if hasattr(model, "set_demonstrations"):  # DSACH's behaviour-cloning term (demonstration_weight)
        model.set_demonstrations(np.concatenate(demo_obs), np.concatenate(demo_actions))
    stats["mean_reward"] = reward_sum / stats["steps"]
    stats["mean_cost"] = cost_sum / stats["steps"]
    return stats


def noise_scales(action_noise: Any, dim: int) -> np.ndarray | None:
    """``action_noise`` as ``(dim,)`` standard deviations (``None``: no noise); a one-line error
    for a negative, non-finite or wrongly sized value."""

    def number(v: Any) -> bool:
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)

    entries = [action_noise] * dim if number(action_noise) else action_noise
    ok = isinstance(entries, (list, tuple, np.ndarray)) and len(entries) == dim and all(number(v) for v in entries)
    if not ok or not all(0.0 <= float(v) < math.inf for v in entries):
        raise ValueError(
            f"demonstration action noise must be a finite number >= 0 or {dim} of them (one per action entry), "
            f"got {action_noise!r}"
        )
    values = np.asarray(entries, dtype=np.float32)
    return None if not values.any() else values


def _dummy_vec_env(venv: Any) -> Any:
    """The ``DummyVecEnv`` under ``venv``'s VecEnv wrappers; a one-line error for any other kind."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper

    while isinstance(venv, VecEnvWrapper):
        venv = venv.venv
    if not isinstance(venv, DummyVecEnv):
        raise ValueError(
            f"driver labels read each scene's state in this process: they need a DummyVecEnv "
            f"(train --vec-env dummy), got {type(venv).__name__}"
        )
    return venv


class DriverLabelCallback(BaseCallback):
    """Every ``every`` env steps, the scripted driver's action in each of the learner's current
    states joins DSACH's behaviour-cloning set (:meth:`sb3_dsach.DSACH.append_demonstrations`).

    The driver reads each scene's state (it changes nothing), so the training env must be a
    ``DummyVecEnv`` of ``multilane-v0``. The pairs are the state the learner acts in next
    (SB3's ``new_obs``; after an episode's end the next episode's first state) and the driver's
    action there, scaled as the replay buffer stores actions. They are labels only: the replay
    buffer and the learner's own actions are unchanged.

    A label where the driver brakes (its desired acceleration, ``driver.last["acceleration"]``,
    at most ``-brake_threshold``) joins ``brake_repeat`` times: the uniform draw of the cloning
    term then weighs it ``brake_repeat`` times (beyond DAgger; the states where the learner
    fails to brake are rare among the labels).

    :param every: label every ``every``-th env step (of all ``n_envs`` scenes at once)
    :param driver: a key of :data:`sb3_dsach.envs.scripted.SCRIPTED_DRIVERS`
    :param driver_kwargs: the driver's parameters (default ``follow_reference=True``)
    :param brake_repeat: copies of a braking label (1: every label once)
    :param brake_threshold: the deceleration [m/s^2, > 0] from which a label counts as braking
    """

    #: :meth:`sb3_dsach.DSACH.learn` accepts demonstration_weight > 0 with no cloning set yet
    feeds_demonstrations: ClassVar[bool] = True

    def __init__(
        self,
        every: int = 1,
        driver: str = "idm",
        driver_kwargs: dict[str, Any] | None = None,
        brake_repeat: int = 1,
        brake_threshold: float = 0.5,
    ):
        super().__init__()
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"driver labels need every >= 1 env steps, got {every!r}")
        if isinstance(brake_repeat, bool) or not isinstance(brake_repeat, (int, np.integer)) or brake_repeat < 1:
            raise ValueError(f"braking labels need brake_repeat >= 1 copies, got {brake_repeat!r}")
        if isinstance(brake_threshold, bool) or not (isinstance(brake_threshold, (int, float)) and math.isfinite(brake_threshold) and brake_threshold > 0):
            raise ValueError(f"brake_threshold must be a finite deceleration > 0 m/s^2, got {brake_threshold!r}")
        self.every = int(every)
        self.driver = driver
        self.driver_kwargs = {"follow_reference": True, **(driver_kwargs or {})}
        self.brake_repeat = int(brake_repeat)
        self.brake_threshold = float(brake_threshold)
        self.labels = 0
        self.braking_labels = 0
        self._drivers: list[Any] = []

    def _on_training_start(self) -> None:
        from sb3_dsach.envs.scripted import make_scripted_driver

        if not hasattr(self.model, "append_demonstrations"):
            raise ValueError(f"driver labels feed DSACH's demonstration_weight term, got {type(self.model).__name__}")
        venv = _dummy_vec_env(self.training_env)
        self._drivers = [make_scripted_driver(self.driver, e, **self.driver_kwargs) for e in venv.envs]
        self._label(self.model._last_obs)

    def _on_step(self) -> bool:
        if self.n_calls % self.every == 0:
            self._label(self.locals["new_obs"])
        return True

    def _label(self, obs: np.ndarray) -> None:
        actions = np.stack([d() for d in self._drivers]).astype(np.float32)
        braking = np.array([d.last["acceleration"] <= -self.brake_threshold for d in self._drivers])
        actions = self.model.policy.scale_action(actions)
        if self.brake_repeat > 1 and braking.any():
            extra = np.repeat(np.flatnonzero(braking), self.brake_repeat - 1)
            obs, actions = np.concatenate([obs, obs[extra]]), np.concatenate([actions, actions[extra]])
        self.model.append_demonstrations(obs, actions)
        self.labels += len(braking)
        self.braking_labels += int(braking.sum())
        self.logger.record("demonstrations/driver_labels", self.labels)
        self.logger.record("demonstrations/braking_label_share", self.braking_labels / self.labels)
