"""Signalling a running armsim command as users and schedulers do, for the signal tests
(``tests/test_signals.py``, ``tests/test_sweep_study.py``): the exit code and the one line
each signal must give, and :func:`signal_after`."""

from __future__ import annotations

import os
import signal
import subprocess
import time

LINES = {
    signal.SIGINT: (130, "armsim: interrupted; nothing half-written was left"),
    signal.SIGTERM: (143, "armsim: terminated (SIGTERM); nothing half-written was left"),
}


def signal_after(
    proc: subprocess.Popen, delay: float, signum: int, group: bool, timeout: float = 300
) -> str:
    """Send ``signum`` to ``proc`` after ``delay`` [s] (``group``: to every process of its
    group, as a terminal's Ctrl-C or a batch scheduler does; else to the command alone, as
    ``kill PID`` or ``timeout`` do; start it with ``start_new_session=True``), wait for it ->
    its stderr."""
    time.sleep(delay)
    if group:
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)
    _, err = proc.communicate(timeout=timeout)
    return err
