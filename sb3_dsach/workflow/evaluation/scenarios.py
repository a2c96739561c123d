"""Held-out and validation scenarios of ``multilane-v0``: their seeds and the evaluation env config.

A *scenario* is one episode of ``multilane-v0`` reset with one seed. Held-out
scenarios use the seeds ``HELD_OUT_SEED_BASE + i`` (10_000_000, 10_000_001, ...);
the training-time evaluation callback uses ``VALIDATION_SEED_BASE + i``. Training
must use seeds below ``HELD_OUT_SEED_BASE``: SB3 and rl-zoo3 seed their training
envs with small integers (``seed + rank``), so this holds unless a user passes a
seed of ten million or more.
"""

from __future__ import annotations

import math
from typing import Any

HELD_OUT_SEED_BASE = 10_000_000
VALIDATION_SEED_BASE = 11_000_000
ENV_ID = "multilane-v0"
LONG_ROUTE_LENGTH = 12_000.0  # m per scenario: 50 scenarios x 12 km = the paper's 600 km


def held_out_seeds(n: int, base: int = HELD_OUT_SEED_BASE) -> list[int]:
    """The seeds of the first ``n`` held-out scenarios: ``base, base + 1, ...``."""
    if int(n) != n or n < 1:
        raise ValueError(f"number of episodes must be an integer >= 1, got {n!r}")
    return [int(base) + i for i in range(int(n))]


def evaluation_config(long_route: bool = False, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Env config for evaluation.

    Random reference redraws are off (the reference changes only through reference
    selection). ``long_route`` sets ``route_length`` to 12 km with as many junctions as surely
    fit (the first within ``first_junction_range``, the others at most ``junction_spacing[1]``
    apart: 20 on the default scene, so about 1.7 per km against the training scene's 2.5, and
    the route's last 3 km or so have none) and a ``duration`` that leaves room to start from
    standstill and follow slow traffic: twice the time the route takes at the lowest desired
    speed (3000 s on the default scene). Both are worked out from the config with
    ``overrides`` applied, and ``overrides`` are applied last, so an explicit ``junctions`` or
    ``duration`` wins.
    """
    from sb3_dsach.envs.multilane import MultiLaneEnv

    base = {**MultiLaneEnv.default_config(), **(overrides or {})}  # the scene the route is built on
    config: dict[str, Any] = {"reference_redraw_rate": 0.0}
    if long_route:
        config["route_length"] = LONG_ROUTE_LENGTH
        if base.get("junctions"):
            # as many junctions as surely fit: the first within first_junction_range, then at most
            # junction_spacing[1] apart
            first = float(base.get("first_junction_range", (0.0, 0.0))[1])
            spacing = float(base.get("junction_spacing", (500.0, 500.0))[1])
            config["junctions"] = int((LONG_ROUTE_LENGTH - first) // spacing) + 1
        v_low = float(base.get("desired_speed_range", (8.0, 15.0))[0])
        config["duration"] = math.ceil(2.0 * LONG_ROUTE_LENGTH / max(v_low, 1.0))
    config.update(overrides or {})
    return config



def make_env(env_id: str, config: dict[str, Any], render_mode: str | None = None, agent: Any = None) -> Any:
    """``gym.make(env_id, config=config)``; with ``agent``, the config first fits its observation
    (:func:`fit_observation`)."""
    import gymnasium as gym

    import sb3_dsach  # noqa: F401  (registers multilane-v0)

    if agent is not None:
        config = fit_observation(agent, config)
    return gym.make(env_id, config=config, render_mode=render_mode)


def observation_config(config: dict[str, Any], n_obs: int | None) -> dict[str, Any]:
    """``config`` (a copy) with ``conflict_observation`` on when a model reading ``n_obs`` floats
    (None: not known) needs it (98) and the config does not say; the rule :func:`fit_observation` and
    ``train --init-model`` share."""
    from sb3_dsach.envs.observation import observation_size

    out = dict(config)
    if "conflict_observation" not in out and n_obs == observation_size(True):
        out["conflict_observation"] = True
    return out


def fit_observation(agent: Any, config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with ``conflict_observation`` on when ``agent`` (an SB3 model) reads the 98-float
    observation and the config does not say; a one-line ``ValueError`` when the config's
    observation and the model's differ. Callables (scripted drivers) get ``config`` unchanged.
    """
    from sb3_dsach.envs.observation import observation_size

    space = getattr(agent, "observation_space", None)
    shape = getattr(space, "shape", None)
    if not shape or len(shape) != 1:
        return config
    wanted = int(shape[0])
    out = observation_config(config, wanted)
    conflict = bool(out.get("conflict_observation", False))
    have = observation_size(conflict)
    if have != wanted:
        raise ValueError(
            f"the model reads {wanted}-float observations; env config conflict_observation={conflict} gives {have}"
        )
    return out

