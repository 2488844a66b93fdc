"""The ``handover`` command.

Each module in :mod:`robot_handover.cli.commands` adds one sub-command by
defining ``register(subparsers) -> None``; modules are discovered in name order,
so a new command is a new file and nothing else changes.

Errors: a :class:`~robot_handover.errors.HandoverError` (bad input: a name, a value,
a record) or a missing/unreadable file is printed as one line and the exit status is
2; any other exception is a bug and shows its traceback. Ctrl-C ends with status 130
after the command has kept what it finished; a closed output pipe (``--json | head``)
ends quietly.
"""

from __future__ import annotations

import ctypes.util
import os
import signal
import sys


def default_gl_backend(environ: dict | None = None, platform: str | None = None) -> str | None:
    """The ``MUJOCO_GL`` backend to use when none is set: None (MuJoCo's own choice, GLFW)
    where a display exists or the platform is not Linux; else ``egl`` when libEGL is
    installed, else ``osmesa`` when libOSMesa is, else None."""
    env = os.environ if environ is None else environ
    if env.get("MUJOCO_GL") or (platform or sys.platform) != "linux":
        return None
    if env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return None
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            return backend
    return None


def _set_gl_backend() -> None:
    """Choose a headless OpenGL backend before anything imports mujoco (the choice is
    read once, at import)."""
    backend = default_gl_backend()
    if backend is not None:
        os.environ["MUJOCO_GL"] = backend
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)


_set_gl_backend()

import argparse  # noqa: E402
import importlib  # noqa: E402
import pkgutil  # noqa: E402

from robot_handover import __version__  # noqa: E402
from robot_handover.cli import commands as _commands  # noqa: E402
from robot_handover.cli import interrupts  # noqa: E402
from robot_handover.errors import HandoverError  # noqa: E402

EPILOG = """examples:
  handover demo                       one simulated handover, record under runs/<timestamp>/
  handover demo --seed 3 --json       another seed, print the record
  handover tools list                 the tools the library knows
  handover benchmark splits           the benchmark's named splits (then: handover benchmark run --help)
  handover <command> --help           help and examples for one command
"""

#: Exceptions that are the user's input, not a bug: printed as one line, exit status 2.
INPUT_ERRORS = (HandoverError, FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError,
                FileExistsError)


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


def _gl_hint(exc: BaseException) -> str | None:
    """A hint for MuJoCo's OpenGL start-up failures (no display, no EGL), else None."""
    text = f"{type(exc).__name__}: {exc}"
    if type(exc).__module__.startswith("mujoco") and ("gl" in text.lower() or "display" in text.lower()):
        return (f"{text}\nrendering needs an OpenGL backend: set MUJOCO_GL=egl (GPU or Mesa EGL) or "
                f"MUJOCO_GL=osmesa (software), currently MUJOCO_GL={os.environ.get('MUJOCO_GL', '(unset)')}")
    return None


def _quiet_broken_pipe() -> int:
    """The reader of our standard output went away: point stdout at /dev/null so the
    interpreter's final flush does not fail again, and end with SIGPIPE's status."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 141


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        with interrupts.handled():
            return int(args.func(args) or 0)
    except INPUT_ERRORS as exc:
        # Bad input: one clear line, no traceback (HANDOVER_DEBUG=1 shows it).
        if os.environ.get("HANDOVER_DEBUG"):
            raise
        print(f"handover {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nhandover {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except Exception as exc:
        if interrupts.received():  # the interrupt, surfacing through a library as another exception
            print(f"\nhandover {args.command}: interrupted ({type(exc).__name__} raised by the interrupt)",
                  file=sys.stderr)
            return 130
        hint = _gl_hint(exc)
        if hint is None or os.environ.get("HANDOVER_DEBUG"):
            raise
        print(f"handover {args.command}: error: {hint}", file=sys.stderr)
        return 2


def entry() -> None:
    """The ``handover`` command: :func:`main`, then exit with its status. A Ctrl-C that comes
    once the command has finished, while the interpreter shuts down (a second or more with
    MuJoCo and Open3D loaded), would end the process by the signal and hide the finished
    command's status (a batch whose seeds were all done exited -SIGINT, measured): it is
    ignored from then on. One that lands between the command's return and that (the
    batch's SIGINT test saw a finished, summarised batch exit -SIGINT once under load)
    keeps the command's status too."""
    rc = 130
    try:
        rc = main()
    except KeyboardInterrupt:
        pass  # past the command's own handling: its status, or 130
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(rc)


if __name__ == "__main__":
    entry()
