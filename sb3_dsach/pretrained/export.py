"""Make a trained model small enough to ship: ``python -m sb3_dsach.pretrained.export``.

The export keeps what acting and reference selection need (the actor, the reward and cost
critics, sigma_bar, alpha) and drops what only training needs: the replay buffer, the
optimizer moments, and the target networks (restored as copies on load, see
:func:`sb3_dsach.dsac.policies.restore_target_networks`, called by ``DSAC.load``). Weights are stored float32, unchanged: the
exported policy acts bit-identically to the original.

    python -m sb3_dsach.pretrained.export RUN_DIR/model.zip --card-json card.json
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sb3_dsach.pretrained import (
    CARD_FILE,
    MODEL_FILE,
    PRETRAINED_DIR,
    TARGET_PREFIXES,
    rewrite_policy_state,
    sha256_of,
)

__all__ = ["export_model", "main"]


def _clear_optimizers(model: Any) -> None:
    """Empty every optimizer's per-parameter state (Adam moments); hyper-parameters stay."""
    names, _ = model._get_torch_save_params()
    for name in names:
        if name.endswith("optimizer"):
            obj = model
            for part in name.split("."):
                obj = getattr(obj, part)
            obj.state.clear()


def export_model(
    model_path: str | os.PathLike,
    out_dir: str | os.PathLike = PRETRAINED_DIR,
    card: dict[str, Any] | None = None,
    algo: str | None = None,
) -> dict[str, Path]:
    """Write ``out_dir/dsach_multilane.zip`` (small) and its card ``out_dir/dsach_multilane.json``.

    :param model_path: a model saved by SB3 (``model.zip`` of a run)
    :param card: what to record about it (config, seed, budget, command, metrics); the export
        adds the algorithm, the file size and its sha256
    :param algo: the model's algorithm (default: detected)
    """
    from sb3_dsach.workflow.models import load_model
    from sb3_dsach.workflow.registry import algorithm_name

    model = load_model(model_path, algo, device="cpu")
    _clear_optimizers(model)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        plain = Path(tmp) / "model.zip"
        model.save(plain)
        target = out_dir / MODEL_FILE
        rewrite_policy_state(
            plain,
            target,
            lambda state: {k: v for k, v in state.items() if not k.startswith(tuple(TARGET_PREFIXES))},
            compression=zipfile.ZIP_DEFLATED,
        )
    full_card = {
        **(card or {}),
        "algo": algorithm_name(model),
        "file": MODEL_FILE,
        "bytes": target.stat().st_size,
        "sha256": sha256_of(target),
    }
    card_path = out_dir / CARD_FILE
    card_path.write_text(json.dumps(full_card, indent=2) + "\n")
    return {"model": target, "card": card_path}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sb3-dsach export", description=__doc__.split("\n")[0])
    parser.add_argument("model", help="the trained model .zip")
    parser.add_argument("--card-json", default=None, help="JSON file with the card's fields (config, seed, ...)")
    parser.add_argument("--out", default=os.fspath(PRETRAINED_DIR), help="output folder (default: the package's pretrained/)")
    parser.add_argument("--algo", default=None, help="default: detected")
    args = parser.parse_args(argv)
    card = json.loads(Path(args.card_json).read_text()) if args.card_json else {}
    if not isinstance(card, dict):
        raise SystemExit(f"--card-json must hold a JSON object, got {type(card).__name__}")
    paths = export_model(args.model, args.out, card, args.algo)
    size = paths["model"].stat().st_size
    print(f"wrote {paths['model']} ({size / 1e6:.2f} MB) and {paths['card']}")
    return 0


if __name__ == "__main__":  # python -m ...: errors as one line, like the sb3-dsach command
    import sys

    from sb3_dsach.workflow.cli_options import run_command

    sys.exit(run_command("sb3-dsach export", main, sys.argv[1:]))
