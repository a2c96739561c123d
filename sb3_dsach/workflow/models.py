"""Loading a saved model to *run* it (evaluate, enjoy, record, export), or to start a new run from it.

``DSACH.load(path)`` rebuilds the model with its saved ``buffer_size`` (1e6 transitions of a
93-float observation is about 0.75 GB for observations alone), which a policy that only acts
never uses. Loading with ``buffer_size=1`` keeps the weights and every other setting.
:func:`load_model` adds the algorithm's detection from the file (:func:`detect_algo`).
:func:`warm_start` copies a saved model's networks, optimiser states, entropy coefficient and
cost unit into a freshly built model (``sb3-dsach train --init-model``, rl-zoo3's ``--trained-agent``).
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_dsach.workflow.registry import ALGORITHMS, algorithm_class, algorithm_name

#: keyword arguments that make an off-policy algorithm's ``load`` allocate a 1-transition buffer
INFERENCE_LOAD_KWARGS: dict[str, Any] = {"buffer_size": 1, "optimize_memory_usage": False}

__all__ = [
    "INFERENCE_LOAD_KWARGS",
    "appended_observation",
    "detect_algo",
    "load_for_inference",
    "load_model",
    "warm_start",
    "widen_input_columns",
]


def load_for_inference(
    path: Any,
    algo_class: type[BaseAlgorithm],
    env: Any = None,
    device: str = "auto",
    custom_objects: dict[str, Any] | None = None,
    **kwargs: Any,
) -> BaseAlgorithm:
    """``algo_class.load(path, ...)`` with a 1-transition replay buffer for off-policy algorithms.

    :param path: the model ``.zip`` (or a file object holding one)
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


def _saved_data(path: str | os.PathLike) -> dict[str, Any]:
    try:
        with zipfile.ZipFile(path) as archive:
            return json.loads(archive.read("data").decode())
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise ValueError(f"{os.fspath(path)!r} is not a readable SB3 model zip ({exc})") from exc


def saved_observation_size(path: str | os.PathLike) -> int | None:
    """Length of a saved model's flat observation, from the zip's JSON data only (no tensors
    loaded); None when it does not say. Unreadable files raise :func:`_saved_data`'s error."""
    shape = _saved_data(path).get("observation_space", {}).get("_shape")
    return int(shape[0]) if isinstance(shape, list) and len(shape) == 1 else None


def detect_algo(path: str | os.PathLike) -> str:
    """The algorithm of a saved SB3 zip, from the constructor parameters only it stores.

    DSACLag stores ``cost_limit``, DSACH ``harmonic_rho`` and no ``cost_limit``, DSAC neither; each
    rule excludes the others, so the answer does not depend on the order of the checks.
    """
    data = _saved_data(path)
    policy_module = str(data.get("policy_class", {}).get("__module__", ""))
    own = policy_module.startswith("sb3_dsach")
    lagrangian, harmonic = "cost_limit" in data, "harmonic_rho" in data  # (DSACLag files of 0.1 also hold harmonic_rho)
    candidates = {
        "dsaclag": own and lagrangian,
        "dsach": own and harmonic and not lagrangian,
        "dsac": own and not harmonic and not lagrangian,
        "sac": policy_module.startswith("stable_baselines3.sac"),
    }
    found = [name for name, match in candidates.items() if match]
    if len(found) != 1:
        raise ValueError(
            f"cannot tell the algorithm of {os.fspath(path)!r} (policy module {policy_module!r}); "
            f"pass --algo {'|'.join(ALGORITHMS)}"
        )
    return found[0]


def load_model(path: Any, algo: str | None = None, device: str = "auto") -> Any:
    """Load a saved model for inference, without allocating its full replay buffer.

    :param path: a .zip path (``.zip`` may be left off) or a file-like object holding one
    :param algo: one of dsach, dsac, dsaclag, sac; default: detected from the file
    :param device: torch device
    """
    if isinstance(path, (str, os.PathLike)):
        path = os.fspath(path)
        if not os.path.exists(path) and os.path.exists(path + ".zip"):
            path = path + ".zip"
        if not os.path.isfile(path):
            raise FileNotFoundError(f"model file {path!r} does not exist")
    if algo is None:
        if not isinstance(path, str):
            raise ValueError("algo is required when loading from a file object")
        algo = detect_algo(path)
    return load_for_inference(path, algorithm_class(algo), device=device)


def warm_start(model: BaseAlgorithm, path: str | os.PathLike) -> int:
    """Give ``model`` the weights of the saved model at ``path``: a new run that starts from it.

    The policy (actor, critics and their targets), the optimiser states, the saved torch
    variables (the entropy coefficient ``log_ent_coef``) and the attributes the algorithm lists
    in ``warm_start_state`` (DSACH's ``cost_scale``, the unit of its normalised cost critics) are
    copied; everything else stays ``model``'s own: its hyper-parameters, its empty replay buffer,
    its step counter (0). The saved model must be of the same algorithm, with the same spaces and
    networks. (An exported model, like the shipped one, has no target networks or Adam moments:
    the targets are rebuilt as copies of the online networks, and the moments start from zero.)

    One difference is taken: this run's observation may append entries to the saved one (the
    conflict observation, 93 -> 98 floats). The networks' first layers then get zero weights on
    the new entries (:func:`widen_input_columns`), so the start policy and values are the saved
    ones; the optimiser moments start from zero.

    :return: the number of observation entries appended (0: the same spaces)
    :raises ValueError: naming the file, when it is not a model of ``model``'s kind
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    name = os.fspath(path)
    if not os.path.isfile(name):
        raise FileNotFoundError(f"model file {name!r} does not exist")
    own = algorithm_name(model)
    if own in ALGORITHMS:
        saved = detect_algo(name)  # raises ValueError for a file that is not an SB3 model zip
        if saved != own:
            raise ValueError(f"{name!r} holds a {saved} model; this run trains {own}")
    data, params, variables = load_from_zip_file(name, device=model.device)
    if data is None or not params:
        raise ValueError(f"{name!r} holds no model parameters")
    if "action_space" in data and data["action_space"] != model.action_space:
        raise ValueError(f"{name!r} was trained with action_space {data['action_space']}; this run has {model.action_space}")
    added = 0
    if "observation_space" in data and data["observation_space"] != model.observation_space:
        added = appended_observation(data["observation_space"], model.observation_space)
        if added is None:
            raise ValueError(
                f"{name!r} was trained with observation_space {data['observation_space']}; "
                f"this run has {model.observation_space}"
            )
        old = int(data["observation_space"].shape[0])
        fresh = model.get_parameters()  # the optimiser states stay this run's: the moments start from zero
        fresh_policy = fresh["policy"]
        fresh["policy"] = {k: widen_input_columns(v, fresh_policy.get(k), old, added) for k, v in params["policy"].items()}
        params = fresh
    try:
        model.set_parameters(params, exact_match=True, device=model.device)
    except (RuntimeError, ValueError) as error:
        first_line = str(error).strip().splitlines()[0]
        raise ValueError(f"{name!r}: its networks do not fit this run's ({first_line})") from error
    for attr in getattr(model, "warm_start_state", ()):  # e.g. DSACH's cost_scale, the critics' cost unit
        if attr in data:
            setattr(model, attr, data[attr])
    for attr, value in (variables or {}).items():
        target = getattr(model, attr, None)
        if value is None or target is None:
            continue
        if tuple(target.shape) != tuple(value.shape):
            raise ValueError(f"{name!r}: {attr} has shape {tuple(value.shape)}, this run's {tuple(target.shape)}")
        target.data.copy_(value.data)
    return added


def appended_observation(saved: Any, new: Any) -> int | None:
    """How many entries ``new`` appends to ``saved`` (flat float Boxes, the first entries' bounds
    equal), or None when ``new`` is not ``saved`` with entries appended."""
    from gymnasium import spaces

    if not (isinstance(saved, spaces.Box) and isinstance(new, spaces.Box)):
        return None
    if len(saved.shape) != 1 or len(new.shape) != 1 or new.shape[0] <= saved.shape[0]:
        return None
    n = saved.shape[0]
    same = np.array_equal(saved.low, new.low[:n]) and np.array_equal(saved.high, new.high[:n])
    return int(new.shape[0] - n) if same and saved.dtype == new.dtype else None


def widen_input_columns(saved: Any, target: Any, n_obs: int, added: int) -> Any:
    """``saved`` with ``added`` zero entries inserted after its first ``n_obs`` inputs, along the
    one axis where ``target`` (this run's tensor of the same name) is ``added`` longer.

    A network's first layer reads the observation first (the critics then the action), so zero
    weights on the appended observation entries leave every output unchanged. (The input axis
    is the last of a ``Linear`` weight, and the second of the critics' stacked ``(members, in,
    out)`` weight.) Other tensors come back as they are.
    """
    import torch as th

    if target is None or tuple(saved.shape) == tuple(target.shape) or saved.dim() != target.dim():
        return saved
    axes = [i for i, (a, b) in enumerate(zip(saved.shape, target.shape)) if a != b]
    if len(axes) != 1 or target.shape[axes[0]] != saved.shape[axes[0]] + added or saved.shape[axes[0]] < n_obs:
        return saved  # set_parameters names the mismatch
    axis = axes[0]
    shape = list(saved.shape)
    shape[axis] = added
    zeros = th.zeros(shape, dtype=saved.dtype, device=saved.device)
    head, tail = saved.narrow(axis, 0, n_obs), saved.narrow(axis, n_obs, saved.shape[axis] - n_obs)
    return th.cat([head, zeros, tail], dim=axis)
