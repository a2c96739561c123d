"""``python -m sb3_dsach <command> ...``: the research workflow's command line.

Each command is a module with ``main(argv) -> int``; this file only dispatches, so
that ``python -m sb3_dsach evaluate --help`` shows the command's own options.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

COMMANDS = {
    "train": ("sb3_dsach.training", "train DSACH / DSAC / DSACLag / SAC (checkpoints, --resume)"),
    "evaluate": ("sb3_dsach.evaluation", "run a saved model on held-out scenarios: metrics.json + steps.csv"),
    "plot": ("sb3_dsach.plots", "figures: `plot curves RUN_DIR...` or `plot stats EVAL_DIR`"),
    "record": ("sb3_dsach.video", "mp4 videos of a saved model with the action-preference bars"),
    "demo": ("sb3_dsach.demo", "short end-to-end run: train, evaluate, plot, record"),
    "critic-accuracy": ("sb3_dsach.critic_accuracy", "a model's Q_r / Q_c against the discounted reward and cost that followed"),
    "experiment": ("sb3_dsach.experiment", "algorithm x seed grid (process pool or Ray), evaluation, comparison"),
}


def usage() -> str:
    lines = ["usage: python -m sb3_dsach <command> [options]", "", "commands:"]
    lines += [f"  {name:<16} {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "`python -m sb3_dsach <command> --help` lists a command's options."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch ``argv[0]`` to its module's ``main(argv[1:])``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"unknown command {command!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[command][0])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
