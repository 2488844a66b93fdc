"""The ``handover study`` group that every study module adds its sub-command to."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Callable


def study_subparsers(subparsers: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """The sub-commands of ``study``, creating ``study`` the first time it is asked for.

    argparse has no public lookup of an existing sub-parser; ``choices`` maps the names
    to the parsers, and the group's own sub-parser action is kept on the parser.
    """
    study = subparsers.choices.get("study")
    if study is None:
        study = subparsers.add_parser(
            "study",
            help="run a study that reproduces a paper's experiment",
            description="Studies that reproduce the papers' experiments; each writes tables, plots and its "
                        "resolved configuration.",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        study.set_defaults(func=lambda args: (study.print_help(), 2)[1])
        study._study_sub = study.add_subparsers(dest="study", metavar="STUDY")  # type: ignore[attr-defined]
    sub = getattr(study, "_study_sub", None)
    if sub is None:
        for action in study._actions:
            if isinstance(action, argparse._SubParsersAction):
                sub = action
                break
    return sub


def progress_printer(width: int = 40) -> Callable[[int, int, str], None]:
    """A ``progress(done, total, what)`` callback that rewrites one stderr line with the
    elapsed time and an estimate of the time left."""
    t0 = time.perf_counter()

    def progress(done: int, total: int, what: str) -> None:
        el = time.perf_counter() - t0
        eta = el / done * (total - done)
        print(f"\r[{done}/{total}] {what:{width}s} {el:6.0f} s elapsed, ~{eta:4.0f} s left", end="",
              file=sys.stderr, flush=True)

    return progress
