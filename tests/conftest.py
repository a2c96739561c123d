"""Shared test settings and fixtures.

One torch thread (the test machine has 2 cores shared by many jobs); the package built as a
wheel once per session, for the tests of what an installation ships.
"""

import subprocess
import sys
from pathlib import Path

import pytest
import torch as th

th.set_num_threads(1)

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``pip wheel`` of this checkout (no dependencies, no build isolation: offline)."""
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(REPO)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    (path,) = out.glob("sb3_dsach-*.whl")
    return path
