"""The module paths of the flat layout of sb3_dsach 0.1, kept importable.

Saved files name modules: a model zip pickles its policy and replay-buffer classes by path (the
shipped agent names ``sb3_dsach.policies.DSACHPolicy`` and ``sb3_dsach.buffers.CostReplayBuffer``),
a DSACLag zip its multiplier, a checkpoint its buffer, and run configs name
``sb3_dsach.prioritized.HierarchicalPrioritizedReplayBuffer``. Each old path here is an alias of
the module that now holds the code: importing it returns *that* module object, so classes are the
same objects and such files load unchanged. New files record the new paths.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
from types import ModuleType

#: old module path -> the module that holds its code now
MOVED_MODULES: dict[str, str] = {
    "sb3_dsach.policies": "sb3_dsach.dsac.policies",
    "sb3_dsach.distributional": "sb3_dsach.dsac.distributional",
    "sb3_dsach.dsac_h": "sb3_dsach.dsach.dsach",
    "sb3_dsach.harmonic": "sb3_dsach.dsach.harmonic",
    "sb3_dsach.dsac_lag": "sb3_dsach.dsaclag.dsaclag",
    "sb3_dsach.lagrangian": "sb3_dsach.dsaclag.lagrangian",
    "sb3_dsach.buffers": "sb3_dsach.replay.cost_buffers",
    "sb3_dsach.prioritized": "sb3_dsach.replay.prioritized",
    "sb3_dsach.sum_tree": "sb3_dsach.replay.sum_tree",
    "sb3_dsach.config_wrappers": "sb3_dsach.wrappers",
    "sb3_dsach.algorithms": "sb3_dsach.workflow.registry",
    "sb3_dsach.loading": "sb3_dsach.workflow.models",
    "sb3_dsach.evaluation": "sb3_dsach.workflow.evaluation",
    **{
        f"sb3_dsach.{name}": f"sb3_dsach.workflow.{name}"
        for name in (
            "callbacks", "checkpoint", "critic_accuracy", "demo", "experiment", "gradient_balance", "plots",
            "reference_selection", "training", "video", "zoo", "zoo_hyperparams",
        )  # fmt: skip
    },
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        module = importlib.import_module(self.target)
        self._spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        module.__spec__ = self._spec  # the import system set the alias's spec: give back the real one

    def get_code(self, fullname: str):  # ``python -m sb3_dsach.zoo`` runs the new module's code
        spec = importlib.util.find_spec(self.target)
        return spec.loader.get_code(self.target)  # type: ignore[union-attr]


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds the old paths of :data:`MOVED_MODULES` (and only those)."""

    def find_spec(self, fullname: str, path: object = None, target: object = None):
        new = MOVED_MODULES.get(fullname)
        if new is None:
            return None
        real = importlib.util.find_spec(new)  # its origin is the file that runs (sys.argv[0] under -m)
        return importlib.util.spec_from_loader(fullname, _AliasLoader(new), origin=real.origin if real else None)


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, MovedModuleFinder())
