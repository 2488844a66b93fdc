"""One study trial that cannot be set up, or fails unexpectedly, is an outcome of the
study, not its end: :func:`guarded` runs a trial and returns its failure (kind, reason,
traceback) instead of raising, so the study records it and goes on.

``kind`` is ``"setup"`` for bad input raised on purpose (a
:class:`~robot_handover.errors.HandoverError` or a ``ValueError``: a placement the study
drew that admits no tool, an infeasible configuration) and ``"error"`` for anything else
(a bug: the traceback is kept for the report). Ctrl-C still stops the study.
"""

from __future__ import annotations

import traceback
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

from robot_handover.errors import HandoverError


@dataclass(frozen=True)
class TrialFailure:
    """Why one trial has no result.

    Attributes:
        kind: ``"setup"`` (bad input raised on purpose) or ``"error"`` (unexpected).
        reason: ``"<ExceptionType>: <message>"``.
        traceback: the formatted traceback.
    """

    kind: str
    reason: str
    traceback: str

    def as_row(self) -> dict[str, str]:
        """The columns a study adds to the trial's row."""
        return {"status": f"not_run_{self.kind}", "reason": self.reason}


def guarded(fn: Callable[..., Any], *args, **kwargs) -> tuple[Any, TrialFailure | None]:
    """``(fn(*args, **kwargs), None)``, or ``(None, failure)`` when it raised an
    ``Exception`` (``KeyboardInterrupt`` and ``SystemExit`` pass)."""
    try:
        return fn(*args, **kwargs), None
    except (HandoverError, ValueError) as exc:
        kind = "setup"
        err = exc
    except Exception as exc:  # a trial's bug is recorded with its traceback; the study goes on
        kind = "error"
        err = exc
    tb = "".join(traceback.format_exception(type(err), err, err.__traceback__))
    return None, TrialFailure(kind, f"{type(err).__name__}: {err}", tb)


def write_failures(path: Path, failures: list[tuple[dict, TrialFailure]]) -> Path | None:
    """``failures`` (the trial's identifying columns and its failure) as JSON at ``path``,
    tracebacks included; None when there are none (a file left there by an earlier run of
    the study into the same folder is removed, so it never describes this run)."""
    if not failures:
        Path(path).unlink(missing_ok=True)
        return None
    import json

    from robot_handover.eval.record import atomic_write_text

    doc = [{**ident, **asdict(f)} for ident, f in failures]
    return atomic_write_text(Path(path), json.dumps(doc, indent=2, default=str) + "\n")


def failure_note(failures: list[tuple[dict, TrialFailure]]) -> str:
    """One line for the console: how many trials did not run, by kind."""
    if not failures:
        return ""
    setup = sum(f.kind == "setup" for _, f in failures)
    return (f"{len(failures)} trial(s) not run ({setup} could not be set up, {len(failures) - setup} failed "
            "unexpectedly); reasons in trial_failures.json")
