"""``sb3-dsach <command> ...`` (also ``python -m sb3_dsach <command> ...``): the command line.

Each command is a module with ``main(argv) -> int``; this file only dispatches, so that
``sb3-dsach evaluate --help`` shows the command's own options. A usage error (a missing file,
a bad value) ends as one ``sb3-dsach <command>: error: ...`` line and exit status 2.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from sb3_dsach.workflow.cli_options import run_command

PROG = "sb3-dsach"

#: command -> (module with main(argv), one-line help)
COMMANDS = {
    "train": ("sb3_dsach.workflow.training", "train DSACH / DSAC / DSACLag / SAC (checkpoints, --resume)"),
    "zoo": ("sb3_dsach.workflow.zoo", "rl-zoo3's train / enjoy / record_video with the sb3_dsach algorithms"),
    "evaluate": ("sb3_dsach.workflow.evaluation.command", "run a saved model on held-out scenarios: metrics.json + steps.csv"),
    "plot": ("sb3_dsach.workflow.plots", "figures: `plot curves RUN_DIR...` or `plot stats EVAL_DIR`"),
    "record": ("sb3_dsach.workflow.video", "mp4 videos of a saved model with the action-preference bars"),
    "demo": ("sb3_dsach.workflow.demo", "short end-to-end run: train, evaluate, plot, record"),
    "critic-accuracy": ("sb3_dsach.workflow.critic_accuracy", "a model's Q_r / Q_c against the discounted reward and cost that followed"),
    "experiment": ("sb3_dsach.workflow.experiment", "algorithm x seed grid (process pool or Ray), evaluation, comparison"),
    "export": ("sb3_dsach.pretrained.export", "make a trained model small enough to ship (sb3_dsach/pretrained/)"),
}  # fmt: skip


def usage() -> str:
    lines = [f"usage: {PROG} <command> [options]   (or: python -m sb3_dsach <command> ...)", "", "commands:"]
    lines += [f"  {name:<16} {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", f"`{PROG} <command> --help` lists a command's options."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch ``argv[0]`` to its module's ``main(argv[1:])``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"{PROG}: error: unknown command {command!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[command][0])
    return run_command(f"{PROG} {command}", module.main, rest)


if __name__ == "__main__":
    sys.exit(main())
