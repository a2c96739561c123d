"""sb3_dsach: DSAC-T and DSAC-H (harmonic policy iteration) for Stable-Baselines3.

Importing the package registers the ``multilane-v0`` environment with gymnasium
(also reachable as ``"sb3_dsach:multilane-v0"``). The algorithm classes are loaded
on first access, so that env worker processes do not pay for importing torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from sb3_dsach.envs import register_envs
from sb3_dsach.version import __version__

register_envs()

_LAZY = {
    "DSAC": "sb3_dsach.dsac",
    "DSACH": "sb3_dsach.dsac_h",
    "DSACLag": "sb3_dsach.dsac_lag",
}

__all__ = ["DSAC", "DSACH", "DSACLag", "__version__", "register_envs"]

if TYPE_CHECKING:  # pragma: no cover
    from sb3_dsach.dsac import DSAC
    from sb3_dsach.dsac_h import DSACH
    from sb3_dsach.dsac_lag import DSACLag


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'sb3_dsach' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
