"""Load a saved model to *run* it (evaluate, enjoy, record), without a full-size replay buffer.

``DSACH.load(path)`` rebuilds the model with its saved ``buffer_size`` (1e6 transitions of a
93-float observation is about 0.75 GB for observations alone), which a policy that only acts
never uses. Loading with ``buffer_size=1`` keeps the weights and every other setting.
"""

from __future__ import annotations

import os
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

#: keyword arguments that make an off-policy algorithm's ``load`` allocate a 1-transition buffer
INFERENCE_LOAD_KWARGS: dict[str, Any] = {"buffer_size": 1, "optimize_memory_usage": False}


def load_for_inference(
    path: str | os.PathLike,
    algo_class: type[BaseAlgorithm],
    env: Any = None,
    device: str = "auto",
    custom_objects: dict[str, Any] | None = None,
    **kwargs: Any,
) -> BaseAlgorithm:
    """``algo_class.load(path, ...)`` with a 1-transition replay buffer for off-policy algorithms.

    :param path: the model ``.zip``
    :param algo_class: e.g. ``DSACH``, ``DSAC`` or SB3's ``SAC``
    :param env: optional env (needed only to keep acting through ``model.env``)
    :param device: torch device
    :param custom_objects: as in SB3's ``load``
    :param kwargs: further attributes to override, as in SB3's ``load``
    """
    if issubclass(algo_class, OffPolicyAlgorithm):
        for key, value in INFERENCE_LOAD_KWARGS.items():
            kwargs.setdefault(key, value)
    return algo_class.load(path, env=env, device=device, custom_objects=custom_objects, **kwargs)
