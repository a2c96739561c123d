"""Command-line pieces that several commands share: model options, option spellings, errors.

Every command spells an option the same way: ``--out`` for the output folder, ``--threads``
for torch CPU threads, ``--no-progress`` to hide progress bars, ``--hyperparams`` for
``KEY:VALUE`` overrides. :func:`run_command` turns the errors a user can cause (a missing
file, a bad value) into one line on stderr and exit status 2, as argparse does for bad options.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

from sb3_dsach.workflow.evaluation.scenarios import HELD_OUT_SEED_BASE
from sb3_dsach.workflow.registry import ALGORITHMS

__all__ = [
    "USAGE_ERRORS",
    "add_model_run_arguments",
    "add_progress_argument",
    "add_threads_argument",
    "is_usage_error",
    "model_from_args",
    "run_command",
]

#: errors that mean "the user asked for something that cannot be done", not a bug
USAGE_ERRORS: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError, NotADirectoryError)


def add_threads_argument(parser: argparse.ArgumentParser, default: int, help_: str) -> None:
    """``--threads N`` (old spelling ``--num-threads``): torch CPU threads."""
    parser.add_argument("--threads", "--num-threads", dest="threads", type=int, default=default, help=help_)


def add_progress_argument(parser: argparse.ArgumentParser, default: bool = True) -> None:
    """``--progress`` / ``--no-progress``: show a progress bar or not (``args.progress``)."""
    parser.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=default,
        help=f"progress bar (default: {'on' if default else 'off'})",
    )  # fmt: skip


def add_model_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``evaluate``, ``record`` and ``critic-accuracy``: the model, the scenarios, the CPU."""
    parser.add_argument(
        "--pretrained", action="store_true", help="run the DSAC-H agent shipped in sb3_dsach/pretrained/"
    )
    parser.add_argument("--algo", choices=sorted(ALGORITHMS), default=None, help="default: detected")
    parser.add_argument("--seed-base", type=int, default=HELD_OUT_SEED_BASE, help="first scenario seed")
    parser.add_argument(
        "--max-steps", type=int, default=None, help="cap on steps per episode (counts as time-out)"
    )
    parser.add_argument(
        "--env-config", type=json.loads, default=None, help="JSON dict of env config overrides"
    )
    add_threads_argument(parser, 1, "torch CPU threads (default 1: fastest for one observation at a time)")
    parser.add_argument("--device", default="auto")


def model_from_args(args: argparse.Namespace, parser: argparse.ArgumentParser) -> tuple[Any, str]:
    """The model that ``evaluate`` / ``record`` run (a file or ``--pretrained``) and its name."""
    from sb3_dsach.workflow.models import load_model

    if args.pretrained == (args.model is not None):
        parser.error("give either a model file or --pretrained (exactly one)")
    if args.pretrained:
        from sb3_dsach.pretrained import load_pretrained, pretrained_path

        if args.algo not in (None, "dsach"):
            parser.error(f"--pretrained is a dsach model, got --algo {args.algo}")
        return load_pretrained(args.device), os.fspath(pretrained_path())
    return load_model(args.model, args.algo, args.device), os.fspath(args.model)


def add_cost_shield_argument(parser: argparse.ArgumentParser) -> None:
    """``--cost-shield B`` (evaluate, record): the deployment cost shield of :mod:`sb3_dsach.workflow.cost_shield`."""
    parser.add_argument(
        "--cost-shield", type=float, default=None, metavar="B",
        help="veto the policy's action when the cost critic expects more than B (units of the largest "
        "cost trained on) and take the best safe longitudinal action instead (beyond the paper; DSAC-H, DSACLag)",
    )  # fmt: skip


def shield_from_args(model: Any, args: argparse.Namespace) -> Any:
    """The model, wrapped in a :class:`~sb3_dsach.workflow.cost_shield.CostShield` when ``--cost-shield`` is given."""
    if args.cost_shield is None:
        return model
    from sb3_dsach.workflow.cost_shield import CostShield

    try:
        return CostShield(model, args.cost_shield)
    except ValueError as err:
        raise SystemExit(f"--cost-shield {args.cost_shield!r}: {err}") from None


def run_command(prog: str, main: Callable[[Sequence[str]], int | None], argv: Sequence[str]) -> int:
    """``main(argv)``; a usage error becomes ``prog: error: <message>`` on stderr and status 2."""
    try:
        return int(main(argv) or 0)
    except Exception as error:
        if not is_usage_error(error):
            raise
        print(f"{prog}: error: {error}", file=sys.stderr)
        return 2


def is_usage_error(error: BaseException) -> bool:
    """A bad value, a missing file or a run folder in the wrong state (:class:`CheckpointError`)."""
    from sb3_dsach.workflow.checkpoint import CheckpointError

    return isinstance(error, (*USAGE_ERRORS, CheckpointError))
