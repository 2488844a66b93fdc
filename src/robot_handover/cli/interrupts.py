"""Ctrl-C and SIGTERM during a command: raised as ``KeyboardInterrupt`` as usual, and
remembered.

Remembering matters because an interrupt that lands inside a library can come out as
another exception: numpy, for one, turns a ``KeyboardInterrupt`` raised while it resolves
the dtypes of a comparison into ``TypeError: Cannot compare structured arrays...``. The
command treats any exception after an interrupt as the interrupt (exit status 130, the
finished records kept), not as a bug.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator

_received = False


def received() -> bool:
    """Whether SIGINT or SIGTERM arrived since :func:`handled` was entered."""
    return _received


def _handler(signum, frame) -> None:
    global _received
    _received = True
    raise KeyboardInterrupt


@contextmanager
def handled(sigterm: bool = False) -> Iterator[None]:
    """Within the block SIGINT (and, with ``sigterm``, SIGTERM) raise KeyboardInterrupt
    and are remembered; the previous handlers come back after it. A signal the process
    was started ignoring (``nohup``, a background job) stays ignored."""
    global _received
    _received = False
    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM) if sigterm else (signal.SIGINT,):
        current = signal.getsignal(sig)
        if current is signal.SIG_IGN:
            continue
        old[sig] = signal.signal(sig, _handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
