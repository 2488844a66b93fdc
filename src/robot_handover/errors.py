"""The project's exceptions: bad input, as opposed to a bug.

Everything the user can get wrong (a name, a value, a file) raises a
:class:`HandoverError` whose message names the value and what was expected; the
``handover`` command prints those as one line and exits 2, and lets every other
exception (a bug) show its traceback. Each subclass also derives from the builtin
exception that callers caught before it existed (``ValueError`` or ``KeyError``),
so ``except ValueError`` keeps working.

This module imports nothing from the project: every layer may raise these.
"""

from __future__ import annotations


class HandoverError(Exception):
    """Base of the project's bad-input errors."""


class ConfigError(HandoverError, ValueError):
    """A configuration or command-line value out of range, malformed or inconsistent."""


class UnknownNameError(HandoverError, KeyError):
    """A name that is not in its registry (scenario, task, controller, planner...);
    the message lists the known names."""

    def __str__(self) -> str:
        # KeyError's str() quotes its argument; the message reads better as it is.
        return str(self.args[0]) if self.args else ""


class ToolNotFoundError(UnknownNameError):
    """A tool name, Workshop tool or tool path that does not resolve to a tool."""


class MeshError(HandoverError, ValueError):
    """A mesh that cannot be a hand tool (unreadable, empty, implausible size or units)."""


class RecordError(HandoverError, ValueError):
    """An episode or batch record that cannot be written where asked, or read back
    (missing, truncated, unknown version, malformed field)."""


class SkillFileError(HandoverError, ValueError):
    """A skill file that is not one, is truncated, or names an unknown task."""
