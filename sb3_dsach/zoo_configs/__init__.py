"""The rl-zoo3 style hyper-parameter files shipped with the package (``<algo>.yml``).

One file per algorithm, one entry per env id (``multilane-v0`` holds the paper's values,
``Pendulum-v1`` a quick check); a ``default`` entry, where a copied file adds one, serves any
other env. Named variants sit beside them as ``<algo>_<name>.yml`` (``dsach_tuned.yml``: DSAC-H
with the learning issue's fixes, docs/results.md), and ``--conf-file dsach_tuned`` finds them by
name. Both trainers use the bundled file when no ``--conf-file`` is given:
``sb3-dsach train`` and ``sb3-dsach zoo train`` (also with ``-optimize``); ``zoo enjoy`` and
``zoo record_video`` read the run's own saved config. Copy a file to change it.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CONFIG_DIR", "bundled_algorithms", "bundled_by_name", "bundled_names", "conf_file"]

CONFIG_DIR = Path(__file__).resolve().parent


def bundled_names() -> list[str]:
    """The names of all bundled files: the algorithms' and the named variants (``dsach_tuned``)."""
    return sorted(path.stem for path in CONFIG_DIR.glob("*.yml"))


def bundled_algorithms() -> list[str]:
    """The algorithm names that have a bundled file (the variants ``<algo>_<name>`` left out)."""
    return [name for name in bundled_names() if "_" not in name]


def conf_file(name: str) -> Path | None:
    """The bundled ``<name>.yml`` (an algorithm or a variant), or ``None`` when there is none."""
    path = CONFIG_DIR / f"{name}.yml"
    return path if path.is_file() else None


def bundled_by_name(value: str | os.PathLike) -> Path | None:
    """The bundled file a ``--conf-file`` value names: a bare name (``dsach_tuned``: no folder, no
    suffix) that is not a file of its own; ``None`` for a path or an unknown name."""
    text = os.fspath(value)
    if not text or os.path.isfile(text) or Path(text).name != text or Path(text).suffix:
        return None
    return conf_file(text)
