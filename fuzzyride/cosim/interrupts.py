"""Ctrl-C without an FMU cut off inside its own code.

A SIGINT that lands while a slave's Python code runs (inside fmi2DoStep) becomes
pythonfmu's fmi2Fatal, and the interpreter may then free objects twice. With
:func:`install` (the CLI does it) the first Ctrl-C only records the request; the master
loop and the executors raise KeyboardInterrupt at their next safe point, between FMI
calls (the loop looks every :data:`POLL_EVERY` steps, ~16 ms). A second Ctrl-C raises at
once.
"""

from __future__ import annotations

import signal

#: Communication points between two looks at the request in the master loop.
POLL_EVERY = 1024


class _Request:
    requested = False


REQUEST = _Request()


def _handler(signum, frame):
    if REQUEST.requested:
        raise KeyboardInterrupt
    REQUEST.requested = True


def install() -> None:
    """Defer Ctrl-C to the next safe point (main thread only)."""
    REQUEST.requested = False
    signal.signal(signal.SIGINT, _handler)


def check() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C is pending (call between FMI calls)."""
    if REQUEST.requested:
        raise KeyboardInterrupt
