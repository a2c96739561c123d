"""One deterministic evaluation episode, one record (:data:`STEP_FIELDS`) per step."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from sb3_dsach.workflow.reference_selection import CANDIDATES, ReferenceSelector

# Per-step record columns, in CSV order.
STEP_FIELDS = (
    "episode",
    "seed",
    "step",
    "t",
    "x",
    "speed",
    "v_ref",
    "e_y",
    "e_phi",
    "e_v",
    "a_x",
    "delta",
    "reward",
    "cost",
    "event",
    "reference",
    "lane",
    "pref_left",
    "pref_keep",
    "pref_right",
    "shielded",
    "n_vehicles",
    "crashed",
    "out_of_area",
    "arrived",
    "terminated",
    "truncated",
)

Agent = Any  # an SB3 model (has .predict) or a callable obs -> action


def _as_action_fn(agent: Agent) -> Callable[[np.ndarray], np.ndarray]:
    if hasattr(agent, "predict"):
        return lambda obs: agent.predict(obs, deterministic=True)[0]
    if callable(agent):
        return agent
    raise TypeError(
        f"agent must be an SB3 model (with .predict) or a callable obs -> action, got {type(agent)!r}"
    )


def _info_float(info: dict[str, Any], key: str) -> float:
    if key not in info:
        raise KeyError(
            f"env info has no {key!r}: evaluation needs a multilane-v0 style env (keys: {sorted(info)})"
        )
    return float(info[key])


def rollout_episode(
    env: Any,
    agent: Agent,
    seed: int,
    episode: int = 0,
    selector: ReferenceSelector | None = None,
    max_steps: int | None = None,
    on_step: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run one deterministic episode from ``env.reset(seed=seed)``; one record per step.

    :param selector: when given, chooses the reference every ``selector.period`` steps
        and its latest preference values are logged in ``pref_left/keep/right``.
    :param max_steps: stop after this many steps (the episode then counts as a time-out).
    :param on_step: called with each step's record right after the step (progress bars, frames).
    """
    act = _as_action_fn(agent)
    obs, info = env.reset(seed=int(seed))
    dt = 1.0 / float(env.unwrapped.config.get("policy_frequency", 10))
    if selector is not None:
        selector.reset()
    records: list[dict[str, Any]] = []
    step = 0
    while True:
        if selector is not None:
            obs = selector.maybe_select(env, obs, str(info.get("reference", "keep")))
        action = act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        step += 1
        hit_limit = max_steps is not None and step >= max_steps
        values = selector.values if selector is not None else {k: None for k in CANDIDATES}
        records.append(
            {
                "episode": int(episode),
                "seed": int(seed),
                "step": step,
                "t": step * dt,
                "x": _info_float(info, "distance"),
                "speed": _info_float(info, "speed"),
                "v_ref": _info_float(info, "v_ref"),
                "e_y": _info_float(info, "e_y"),
                "e_phi": _info_float(info, "e_phi"),
                "e_v": _info_float(info, "e_v"),
                "a_x": _info_float(info, "a_x"),
                "delta": _info_float(info, "delta"),
                "reward": float(reward),
                "cost": _info_float(info, "cost"),
                "event": str(info.get("event", "normal")),
                "reference": str(info.get("reference", "")),
                "lane": int(info.get("lane", -1)),
                "pref_left": values["left"],
                "pref_keep": values["keep"],
                "pref_right": values["right"],
                "shielded": bool(getattr(agent, "last_shielded", False)),  # a cost shield replaced the action
                "n_vehicles": int(getattr(env.unwrapped, "n_vehicles", -1)),
                "crashed": bool(_info_float(info, "crashed")),  # no key, no silent "it did not crash"
                "out_of_area": bool(_info_float(info, "out_of_area")),
                "arrived": bool(_info_float(info, "arrived")),
                "terminated": bool(terminated),
                "truncated": bool(truncated or (hit_limit and not terminated)),
            }
        )
        if on_step is not None:
            on_step(records[-1])
        if terminated or truncated or hit_limit:
            return records
