"""The paper's multi-lane highway scene (``multilane-v0``) and its registration.

Importing this package is light: it imports neither torch nor highway-env. The env
class itself lives in :mod:`sb3_dsach.envs.multilane` and is loaded by gymnasium
through its entry-point string on the first ``gym.make("multilane-v0")``.
"""

from __future__ import annotations

ENV_ID = "multilane-v0"
ENTRY_POINT = "sb3_dsach.envs.multilane:MultiLaneEnv"

__all__ = ["ENTRY_POINT", "ENV_ID", "SCRIPTED_DRIVERS", "MultiLaneEnv", "make_scripted_driver", "register_envs"]


def __getattr__(name: str):
    if name == "MultiLaneEnv":  # imported on first use: it pulls in highway-env and pygame
        from sb3_dsach.envs.multilane import MultiLaneEnv

        return MultiLaneEnv
    if name in ("SCRIPTED_DRIVERS", "make_scripted_driver"):  # the rule-based drivers (numpy only)
        from sb3_dsach.envs import scripted

        return getattr(scripted, name)
    raise AttributeError(f"module 'sb3_dsach.envs' has no attribute {name!r}")


def register_envs() -> None:
    """Register ``multilane-v0`` with gymnasium (idempotent).

    ``gym.make("multilane-v0")`` works after ``import sb3_dsach``; the id
    ``"sb3_dsach:multilane-v0"`` also works in a fresh process (gymnasium imports
    ``sb3_dsach`` first, which calls this function).
    """
    from gymnasium.envs.registration import register, registry

    if ENV_ID in registry:
        return
    register(id=ENV_ID, entry_point=ENTRY_POINT)
