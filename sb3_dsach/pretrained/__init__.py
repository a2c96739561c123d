"""The trained DSAC-H agent shipped with the package (``sb3_dsach/pretrained/``).

``load_pretrained()`` returns it ready to act; ``python -m sb3_dsach evaluate --pretrained``
and ``python -m sb3_dsach record --pretrained`` run it on held-out scenarios. The model card
(:func:`pretrained_card`) says how it was trained: config, seed, budget, command, and its
evaluation on 50 held-out scenarios.

The file is an SB3 ``.zip`` made small by :func:`sb3_dsach.pretrained.export.export_model`:
no replay buffer, empty optimizer states, and no target networks. Loading it the SB3 way
(``DSACH.load(path)``, which :func:`load_pretrained` does) rebuilds the targets as copies of the
online networks (:func:`sb3_dsach.dsac.policies.restore_target_networks`), which is exact for
acting and a sensible start for further training.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Any, Callable

import torch

from sb3_dsach.dsac.policies import TARGET_NETWORKS

__all__ = ["CARD_FILE", "MODEL_FILE", "PRETRAINED_DIR", "TARGET_PREFIXES", "rewrite_policy_state", "load_pretrained", "pretrained_card", "pretrained_env_config", "pretrained_path"]

#: the shipped model and its card, next to this file
MODEL_FILE = "dsach_multilane.zip"
CARD_FILE = "dsach_multilane.json"
#: policy state-dict prefixes that the export drops and ``DSAC.load`` rebuilds from the online networks
TARGET_PREFIXES = TARGET_NETWORKS

PRETRAINED_DIR = Path(__file__).resolve().parent


def pretrained_path() -> Path:
    """Path of the shipped model ``.zip``; a clear error if the installation lacks it."""
    path = PRETRAINED_DIR / MODEL_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"the pretrained model {path} is missing: this installation of sb3_dsach was built without "
            "its package data (reinstall it with `pip install .` from a checkout)"
        )
    return path


def pretrained_card() -> dict[str, Any]:
    """The model card: algorithm, env, seed, config, budget, command and held-out metrics."""
    path = PRETRAINED_DIR / CARD_FILE
    if not path.is_file():
        raise FileNotFoundError(f"the pretrained model card {path} is missing")
    return json.loads(path.read_text())


def pretrained_env_config() -> dict[str, Any]:
    """The env config the shipped agent reads: ``gym.make("multilane-v0", config=pretrained_env_config())``.

    The card's ``env_kwargs["config"]`` (the agent shipped since 2026-12-21 reads the 98-float
    observation, ``conflict_observation=True``); ``{}`` (the defaults) for a card without it.
    """
    config = pretrained_card().get("env_kwargs", {}).get("config", {})
    if not isinstance(config, dict):
        raise ValueError(f"the card's env_kwargs['config'] must be a dict, got {config!r}")
    return dict(config)


def sha256_of(path: str | Path) -> str:
    """Hex sha256 of a file (the card records the model file's)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def rewrite_policy_state(
    src: str | Path | io.BytesIO,
    dst: str | Path | io.BytesIO,
    transform: Callable[[dict[str, torch.Tensor]], dict[str, torch.Tensor]],
    compression: int = zipfile.ZIP_STORED,
) -> None:
    """Copy an SB3 model zip, passing its ``policy.pth`` state dict through ``transform``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", compression=compression) as zout:
        for item in zin.infolist():
            blob = zin.read(item.filename)
            if item.filename == "policy.pth":
                state = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
                buffer = io.BytesIO()
                torch.save(transform(state), buffer)
                blob = buffer.getvalue()
            zout.writestr(item.filename, blob)


def load_pretrained(device: str = "auto", check_hash: bool = True) -> Any:
    """Load the shipped DSAC-H agent for acting (1-transition replay buffer).

    :param device: torch device
    :param check_hash: compare the file's sha256 with the card's (a corrupt file is an error)
    """
    from sb3_dsach.workflow.models import load_model

    path = pretrained_path()
    card = pretrained_card()
    if check_hash and card.get("sha256") != sha256_of(path):
        raise ValueError(f"{path} does not match the sha256 in {CARD_FILE}: the file is corrupt or was replaced")
    return load_model(path, card.get("algo", "dsach"), device)  # DSAC.load rebuilds the targets
