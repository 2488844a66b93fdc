"""The ``handover study`` group that every study module adds its sub-command to; the
group's help lists every study of :data:`robot_handover.eval.study.STUDIES` (the studies
on the shared scaffold), and :func:`add_study_parser` / :func:`run_registered` give their
sub-commands one help line and one way to run."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Callable

from robot_handover.eval.study import STUDIES


def _registered_listing() -> str:
    """The studies on the scaffold, one line each (the group's epilog)."""
    width = max((len(n) for n in STUDIES), default=0)
    lines = [f"  {name:{width}s}  {STUDIES.help(name)}" for name in STUDIES]
    return ("studies on the shared scaffold (rows.jsonl appended per trial, a rerun into the same --out "
            "resumes; table.md, results.json, config.json):\n" + "\n".join(lines))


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
            epilog=_registered_listing(),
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


def add_study_parser(subparsers: argparse._SubParsersAction, name: str, description: str, epilog: str | None = None,
                     **kwargs) -> argparse.ArgumentParser:
    """The sub-command of ``study`` for the registered study ``name`` (its help line from
    :data:`~robot_handover.eval.study.STUDIES`; ``kwargs`` go to ``add_parser``, e.g. ``aliases``)."""
    sub = study_subparsers(subparsers)
    return sub.add_parser(name, help=STUDIES.help(name), description=description, epilog=epilog,
                          formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs)


def run_registered(name: str, config, out: Path, progress: Callable[[int, int, str], None] | None = None) -> dict:
    """Run the registered study ``name`` with ``config`` into ``out`` (progress on stderr,
    :func:`progress_printer` by default) and print its ``table.md``; returns its results."""
    from robot_handover.eval.study import run_study

    summary = run_study(STUDIES[name], config, out, progress or progress_printer())
    print(file=sys.stderr)
    print((Path(out) / "table.md").read_text())
    return summary
