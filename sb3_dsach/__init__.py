"""sb3_dsach: DSAC-T and DSAC-H (harmonic policy iteration) for Stable-Baselines3.

Importing the package registers the ``multilane-v0`` environment with gymnasium
(also reachable as ``"sb3_dsach:multilane-v0"``). The algorithm classes are loaded
on first access, so that env worker processes do not pay for importing torch.

Layout: ``dsac/`` (DSAC-T, its networks and maths, the cost-critic base), ``dsach/``
(DSACH and the harmonic solver), ``dsaclag/`` (DSACLag and its multiplier), ``replay/``,
``wrappers``, ``envs/`` (multilane-v0), ``workflow/`` (training, evaluation, figures,
videos, experiments, rl-zoo3 bridge, command line), ``pretrained/`` (the shipped agent).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from sb3_dsach import _moved
from sb3_dsach.envs import register_envs
from sb3_dsach.version import __version__

_moved.install()  # the 0.1 module paths (sb3_dsach.policies, ...) that saved models name
register_envs()

_LAZY = {
    "DSAC": "sb3_dsach.dsac.dsac",
    "DSACH": "sb3_dsach.dsach.dsach",
    "DSACLag": "sb3_dsach.dsaclag.dsaclag",
    "MultiLaneVecEnv": "sb3_dsach.envs.vec_env",
    "make_multilane_vec_env": "sb3_dsach.envs.vec_env",
}

__all__ = ["DSAC", "DSACH", "DSACLag", "MultiLaneVecEnv", "__version__", "make_multilane_vec_env", "register_envs"]

if TYPE_CHECKING:  # pragma: no cover
    from sb3_dsach.dsac.dsac import DSAC
    from sb3_dsach.dsach.dsach import DSACH
    from sb3_dsach.dsaclag.dsaclag import DSACLag
    from sb3_dsach.envs.vec_env import MultiLaneVecEnv, make_multilane_vec_env


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if f"{__name__}.{name}" in _moved.MOVED_MODULES:  # e.g. rl-zoo3's eval of "sb3_dsach.prioritized.X"
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'sb3_dsach' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
