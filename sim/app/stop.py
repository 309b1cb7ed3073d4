"""Ctrl-C and SIGTERM in the armsim process: exit 130 / 143, one line, nothing half-written.

Python runs a signal handler between bytecodes, so the exception it raises lands wherever the
main thread is: in our code it unwinds like any other, and every writer removes its temporary
folder on the way out. But a signal that arrives inside a compiled kernel or a C library comes
back as *their* error: numba's dispatcher as ``SystemError: CPUDispatcher(...) returned a
result with an exception set``, matplotlib's transforms as ``ValueError: Invalid bounding
box``; a ctypes callback, a weakref callback or a ``__del__`` swallows it ("Exception ignored
in ...", silenced by :func:`_unraisable`). So the handler first records the
signal: :func:`received` tells the command line that whatever ended the command was the
signal, and :func:`check` re-raises it at the points where work is handed on (before a result
is moved into place), should a library have swallowed it.

Ctrl-C raises :class:`Stopped`, not KeyboardInterrupt: CPython remembers a KeyboardInterrupt
that passed through code a library ran with ``PyRun_*`` and, even when it was caught, ends the
process by SIGINT (exit -2 instead of 130).
"""

from __future__ import annotations

import signal
import threading

EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
MESSAGES = {  # the one line each prints (sim.app.entry's early handler prints the same)
    signal.SIGINT: "armsim: interrupted; nothing half-written was left",
    signal.SIGTERM: "armsim: terminated (SIGTERM); nothing half-written was left",
}
_received: int | None = None


class Stopped(BaseException):
    """Ctrl-C or SIGTERM: unwinds like KeyboardInterrupt (``signum`` says which)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _handler(signum, frame) -> None:
    global _received
    if _received is None:
        _received = signum
    raise Stopped(signum)


def received() -> int | None:
    """The first signal this process was stopped by, or None."""
    return _received


def check() -> None:
    """Raise :class:`Stopped` if a signal came (one a library swallowed, say)."""
    if _received is not None:
        raise Stopped(_received)


def _unraisable(info) -> None:
    """``sys.unraisablehook``: Python cannot raise an exception out of a weakref callback, a
    ``__del__`` or a ctypes callback, and prints "Exception ignored in ..." with a traceback.
    Our own Stopped landing there is silent (the signal is recorded: :func:`check` raises it
    again), and so is whatever a destructor raises once a signal has come (a GL context torn
    down half-way, say: the command's one line says what happened); anything else is one note,
    on one line."""
    if isinstance(info.exc_value, (Stopped, KeyboardInterrupt)) or _received is not None:
        return
    import sys

    what = f"{type(info.exc_value).__name__}: {info.exc_value}"
    note = " ".join(f"armsim: note: ignored in {info.object!r}: {what}".split())
    print(note[:200], file=sys.stderr)


def install():
    """Our handlers for SIGINT and SIGTERM (main thread only; elsewhere a no-op), and the hook
    for exceptions Python cannot raise (:func:`_unraisable`) -> a function that restores the
    previous ones."""
    import sys

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = {s: signal.signal(s, _handler) for s in EXIT_CODES}
    hook, sys.unraisablehook = sys.unraisablehook, _unraisable

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h)
        sys.unraisablehook = hook

    return restore
