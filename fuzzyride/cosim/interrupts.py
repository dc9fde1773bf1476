"""Ctrl-C without an FMU cut off inside its own code.

A SIGINT that lands while a slave's Python code runs (inside fmi2DoStep) becomes
pythonfmu's fmi2Fatal, and the interpreter may then free objects twice. With
:func:`install` (the CLI does it) the first Ctrl-C only records the request; the master
loop and the executors raise KeyboardInterrupt at their next safe point, between FMI
calls (the loop looks every :data:`POLL_EVERY` steps, ~16 ms). A second Ctrl-C raises at
once. One that comes while the run is already unwinding from an interrupt (an executor
shutting its pool down, the interpreter's exit) is ignored: raised there, it hung the
exit inside concurrent.futures' shutdown; the unwinding itself is short (the workers are
stopped, not waited for).
"""

from __future__ import annotations

import signal

#: Communication points between two looks at the request in the master loop.
POLL_EVERY = 1024


class _Request:
    requested = False
    #: the interrupt has been raised: the run is unwinding
    leaving = False


REQUEST = _Request()


def _handler(signum, frame):
    if REQUEST.leaving:  # unwinding already: a KeyboardInterrupt here could land anywhere
        return
    if REQUEST.requested:
        leave()
    REQUEST.requested = True


def install() -> None:
    """Defer Ctrl-C to the next safe point (main thread only)."""
    REQUEST.requested = REQUEST.leaving = False
    signal.signal(signal.SIGINT, _handler)


def leave() -> None:
    """Raise the KeyboardInterrupt of a Ctrl-C; from here on a further Ctrl-C is ignored."""
    REQUEST.leaving = True
    raise KeyboardInterrupt


def check() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C is pending (call between FMI calls)."""
    if REQUEST.requested:
        leave()
