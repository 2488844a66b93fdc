"""The ``handover`` command.

Each module in :mod:`robot_handover.cli.commands` adds one sub-command by
defining ``register(subparsers) -> None``; modules are discovered in name order,
so a new command is a new file and nothing else changes.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from robot_handover import __version__
from robot_handover.cli import commands as _commands

EPILOG = """examples:
  handover demo                       one simulated handover, record under runs/<timestamp>/
  handover demo --seed 3 --json       another seed, print the record
  handover tools list                 the tools the library knows
  handover benchmark splits           the benchmark's named splits (then: handover benchmark run --help)
  handover <command> --help           help and examples for one command
"""


def build_parser() -> argparse.ArgumentParser:
    """The full parser with every discovered sub-command."""
    parser = argparse.ArgumentParser(
        prog="handover",
        description="Robot-to-human tool handover in a simulated robot cell (or on a real robot).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"robot-handover {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{_commands.__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, KeyError) as exc:
        # Bad input: one clear line, no traceback (HANDOVER_DEBUG=1 shows it).
        if os.environ.get("HANDOVER_DEBUG"):
            raise
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"handover {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
