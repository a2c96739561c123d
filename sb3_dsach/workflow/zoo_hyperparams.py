"""Optuna search spaces for DSAC and DSACH, in rl-zoo3's sampler/converter convention.

rl-zoo3 calls ``HYPERPARAMS_SAMPLER[algo](trial, n_actions, n_envs, additional_args)`` for every
trial and ``HYPERPARAMS_CONVERTER[algo](trial.params)`` when re-loading a trial from a study
(``--storage ... --study-name ... --trial-id N``). Both must give the same constructor arguments,
so each sampler only *suggests* raw values and returns ``convert_*_params(raw)``.

The spaces are centred on the paper's values (critic lr 1e-4, actor lr 3e-4, alpha lr 3e-4,
batch 256, 20 env steps per gradient step, rho 0.9, lambda 1.0, three 256-unit GELU layers).
``train_freq`` is the number of environment steps per gradient step (``gradient_steps`` stays 1,
the paper's update-to-data ratio); rl-zoo3's own off-policy converter would instead tie
``gradient_steps`` to ``train_freq``.
"""

from __future__ import annotations

from typing import Any

import optuna
from torch import nn

NET_ARCHS: dict[str, list[int]] = {
    "small": [64, 64],
    "medium": [256, 256],
    "large": [256, 256, 256],
}
ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "gelu": nn.GELU,
    "elu": nn.ELU,
}


def convert_dsac_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """Map raw trial values (``trial.params``) of :func:`sample_dsac_params` to DSAC arguments."""
    raw = dict(sampled_params)
    hyperparams: dict[str, Any] = {}
    hyperparams["gamma"] = 1.0 - raw.pop("one_minus_gamma")
    hyperparams["batch_size"] = 2 ** raw.pop("batch_size_pow")
    net_arch = raw.pop("net_arch")
    activation = raw.pop("activation_fn")
    if net_arch not in NET_ARCHS:
        raise ValueError(f"unknown net_arch {net_arch!r}, expected one of {sorted(NET_ARCHS)}")
    if activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation_fn {activation!r}, expected one of {sorted(ACTIVATIONS)}")
    hyperparams["policy_kwargs"] = {"net_arch": NET_ARCHS[net_arch], "activation_fn": ACTIVATIONS[activation]}
    hyperparams["gradient_steps"] = 1
    # learning_rate (critics), actor_learning_rate, alpha_learning_rate, train_freq, tau,
    # and DSACH's harmonic_rho and cost_weight pass through unchanged.
    hyperparams.update(raw)
    return hyperparams


def _suggest_dsac(trial: optuna.Trial) -> dict[str, Any]:
    return {
        "one_minus_gamma": trial.suggest_float("one_minus_gamma", 1e-3, 0.05, log=True),
        "batch_size_pow": trial.suggest_int("batch_size_pow", 6, 9),  # 64 .. 512 (paper: 256)
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),  # critics (paper 1e-4)
        "actor_learning_rate": trial.suggest_float("actor_learning_rate", 3e-5, 3e-3, log=True),  # paper 3e-4
        "alpha_learning_rate": trial.suggest_float("alpha_learning_rate", 3e-5, 3e-3, log=True),  # paper 3e-4
        # environment steps per gradient step (paper: 20)
        "train_freq": trial.suggest_categorical("train_freq", [1, 4, 10, 20]),
        "tau": trial.suggest_float("tau", 1e-3, 0.02, log=True),  # paper 0.005
        "net_arch": trial.suggest_categorical("net_arch", list(NET_ARCHS)),
        "activation_fn": trial.suggest_categorical("activation_fn", list(ACTIVATIONS)),
    }


def sample_dsac_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict
) -> dict[str, Any]:
    """Sampler for DSAC (DSAC-T) hyper-parameters."""
    return convert_dsac_params(_suggest_dsac(trial))


def convert_dsach_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """Map raw trial values of :func:`sample_dsach_params` to DSACH arguments."""
    return convert_dsac_params(sampled_params)


def sample_dsach_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict
) -> dict[str, Any]:
    """Sampler for DSACH: the DSAC space plus the harmonic constant rho and the cost weight lambda."""
    raw = _suggest_dsac(trial)
    raw["harmonic_rho"] = trial.suggest_float("harmonic_rho", 0.0, 0.95)  # paper 0.9; rho in [0, 1)
    raw["cost_weight"] = trial.suggest_float("cost_weight", 0.1, 10.0, log=True)  # lambda, paper 1.0
    return convert_dsach_params(raw)


def convert_dsaclag_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """Map raw trial values of :func:`sample_dsaclag_params` to DSACLag arguments."""
    return convert_dsac_params(sampled_params)


def sample_dsaclag_params(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict
) -> dict[str, Any]:
    """Sampler for DSACLag: the DSAC space plus the multiplier's ascent rate.

    ``cost_limit`` is the problem's constraint, not a tuning knob: it comes from the config.
    """
    raw = _suggest_dsac(trial)
    raw["lagrangian_lr"] = trial.suggest_float("lagrangian_lr", 1e-3, 0.1, log=True)
    return convert_dsaclag_params(raw)


HYPERPARAMS_SAMPLER = {
    "dsac": sample_dsac_params,
    "dsach": sample_dsach_params,
    "dsaclag": sample_dsaclag_params,
}
HYPERPARAMS_CONVERTER = {
    "dsac": convert_dsac_params,
    "dsach": convert_dsach_params,
    "dsaclag": convert_dsaclag_params,
}
