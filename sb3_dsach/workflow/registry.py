"""The algorithms by command-line name: one table for train, evaluate, record, the zoo and experiments."""

from __future__ import annotations

import importlib
from typing import Any

#: command-line name -> (module, class name); the zoo registers the sb3_dsach ones
ALGORITHMS: dict[str, tuple[str, str]] = {
    "dsach": ("sb3_dsach.dsach.dsach", "DSACH"),
    "dsac": ("sb3_dsach.dsac.dsac", "DSAC"),
    "dsaclag": ("sb3_dsach.dsaclag.dsaclag", "DSACLag"),
    "sac": ("stable_baselines3", "SAC"),
}
#: the names whose classes this package provides (rl-zoo3 already knows "sac")
OWN_ALGORITHMS = ("dsac", "dsach", "dsaclag")

__all__ = ["ALGORITHMS", "OWN_ALGORITHMS", "algorithm_class", "algorithm_name"]


def algorithm_class(name: str) -> type:
    """The algorithm class for a command-line name (``dsach``, ``dsac``, ``dsaclag``, ``sac``)."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; expected one of {sorted(ALGORITHMS)}")
    module, attr = ALGORITHMS[name]
    return getattr(importlib.import_module(module), attr)


def algorithm_name(model: Any) -> str:
    """The command-line name of a model (or algorithm class); the class name lower-cased if unknown."""
    cls = model if isinstance(model, type) else type(model)
    for klass in cls.__mro__:  # the most derived registered class (DSACLag before DSACH)
        for name, (module, attr) in ALGORITHMS.items():
            if klass.__name__ == attr and klass.__module__.startswith(module):
                return name
    return cls.__name__.lower()
