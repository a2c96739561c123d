"""The rl-zoo3 style hyper-parameter files shipped with the package (``<algo>.yml``).

One file per algorithm, one entry per env id (``multilane-v0`` holds the paper's values) plus
``default``. Both trainers use the bundled file when no ``--conf-file`` is given:
``sb3-dsach train`` and ``sb3-dsach zoo train`` (also with ``-optimize``); ``zoo enjoy`` and
``zoo record_video`` read the run's own saved config. Copy a file to change it.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["CONFIG_DIR", "bundled_algorithms", "conf_file"]

CONFIG_DIR = Path(__file__).resolve().parent


def bundled_algorithms() -> list[str]:
    """The algorithm names that have a bundled file."""
    return sorted(path.stem for path in CONFIG_DIR.glob("*.yml"))


def conf_file(algo: str) -> Path | None:
    """The bundled ``<algo>.yml``, or ``None`` when the package has none for ``algo``."""
    path = CONFIG_DIR / f"{algo}.yml"
    return path if path.is_file() else None
