"""Ctrl-C and SIGTERM at 50 moments of ``armsim run``: while it imports, reads, compiles,
plans (IK, the world query, the time laws: compiled kernels), simulates, plots, renders and
writes; one scenario in this process and two side by side in worker processes.

Each signal gives exit 130 (SIGINT) or 143 (SIGTERM) and exactly the one line that says so,
or, once the work is done, exit 0 and nothing on stderr; never a traceback, never an internal
error; the output folder is whole or absent, and nothing temporary is left beside it."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from signalling import LINES, signal_after

SCENARIO = Path(__file__).parent / "adversarial" / "repeated_waypoint_joint.toml"
TIMES = 50
def _start(root: Path, two: bool, render: bool) -> subprocess.Popen:
    scenarios = [str(SCENARIO)]
    if two:
        second = root / "second.toml"
        second.write_text(SCENARIO.read_text().replace('name = "rep"', 'name = "rep2"'))
        scenarios.append(str(second))
    args = [sys.executable, "-m", "sim", "run", *scenarios, "--out", str(root / "out"), "--quiet",
            "--width", "96", "--height", "72", "--fps", "10"]  # fmt: skip
    if not render:
        args.append("--no-render")
    # its own process group, so that a signal can reach every process of it, as a terminal's
    # Ctrl-C or a batch scheduler's SIGTERM does
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip


def _one(root: Path, delay: float, signum: int, two: bool, render: bool, group: bool) -> str | None:
    """Signal a fresh run after ``delay`` [s] (``group``: every process of it, else the
    command's own process only, as ``kill PID`` or ``timeout`` do); what was wrong, or None."""
    root.mkdir()
    proc = _start(root, two, render)
    err = signal_after(proc, delay, signum, group)
    where = (f"signal {signum} at {delay:.2f} s to the {'group' if group else 'command'} "
             f"({'two scenarios' if two else 'one scenario'}, render {render}): ")  # fmt: skip
    code, line = LINES[signum]
    if "Traceback" in err or "internal error" in err or "Exception ignored" in err:
        return where + err[-600:]
    if proc.returncode == code:
        if err.strip() != line:
            return where + f"stderr {err!r}"
    elif proc.returncode != 0 or err.strip():  # finished before the signal
        return where + f"exit {proc.returncode}, stderr {err[-300:]!r}"
    out = root / "out"
    runs = [out / "rep", out / "rep2"] if two else [out]
    for run in runs:
        if run.exists() and not (run / "metrics.json").is_file():
            return where + f"{run} is half-written"
    hidden = [str(p) for p in root.rglob(".*")]
    if hidden:
        return where + f"left {hidden}"
    if proc.returncode == 0 and not all((r / "metrics.json").is_file() for r in runs):
        return where + "exit 0 without its results"
    return None


def test_signals_at_fifty_moments_are_clean(tmp_path):
    # How long a whole run takes here, so that the moments cover it, start to end.
    (tmp_path / "timing").mkdir()
    t0 = time.perf_counter()
    first = _start(tmp_path / "timing", two=True, render=True)
    assert first.wait(timeout=300) == 0, first.stderr.read()
    span = time.perf_counter() - t0
    rng = np.random.default_rng(2026)
    # (from 0.1 s: before sim.app.entry's first line, in the interpreter's own start-up,
    # Python's defaults apply)
    delays = np.linspace(0.1, span * 1.05, TIMES) + rng.uniform(0.0, 0.03, TIMES)
    cases = [
        (tmp_path / f"r{k}", float(d), (signal.SIGINT, signal.SIGTERM)[k % 2],
         k % 4 in (1, 2), k % 3 == 0, k % 5 in (0, 3))
        for k, d in enumerate(delays)
    ]  # fmt: skip
    with ThreadPoolExecutor(2) as pool:  # two at a time: the machine's two cores, busy
        problems = [p for p in pool.map(lambda c: _one(*c), cases) if p]
    assert not problems, "\n".join(problems)


def _raise_in_a_callback(exc: BaseException) -> None:
    """Raise ``exc`` where Python cannot raise it: in a weakref callback, as the object dies
    (what reaches sys.unraisablehook, as a __del__'s exception does)."""
    import gc
    import weakref

    class Thing:
        pass

    thing = Thing()

    def callback(_ref):
        raise exc

    ref = weakref.ref(thing, callback)  # noqa: F841
    del thing
    gc.collect()


def test_a_signal_swallowed_by_a_callback_is_silent_and_still_ends_the_command(capsys):
    """A signal landing in a weakref callback (or a __del__, a ctypes callback) cannot be
    raised there: Python printed 'Exception ignored in ...' with a traceback. Ours is silent,
    and stop.check() raises it again; another exception there is one note line."""
    import pytest

    from sim.app import stop

    restore = stop.install()
    try:
        for exc in (stop.Stopped(signal.SIGTERM), ValueError("a library's own bug")):
            _raise_in_a_callback(exc)
        err = capsys.readouterr().err
        assert err.startswith("armsim: note: ignored in ") and err.count("\n") == 1, err
        assert "ValueError: a library's own bug" in err and "Traceback" not in err
        stop._received = signal.SIGTERM  # as the handler records it
        with pytest.raises(stop.Stopped):
            stop.check()
    finally:
        stop._received = None
        restore()


def test_after_a_signal_a_destructor_s_error_is_silent_and_any_note_is_one_line(capsys):
    """A destructor that fails while the command stops for a signal (MuJoCo's Renderer.__del__
    raising EGLError on a context torn down half-way, seen once in fifty signals) adds nothing
    to the command's one line; before any signal, an error whose message spans lines is still
    one note line."""
    from sim.app import stop

    restore = stop.install()
    try:
        egl = "EGLError(\n\terr = EGL_BAD_CONTEXT,\n\tbaseOperation = eglDestroyContext\n)"
        _raise_in_a_callback(RuntimeError(egl))
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "RuntimeError: EGLError( err =" in err and "\t" not in err, err
        stop._received = signal.SIGTERM  # as the handler records it
        _raise_in_a_callback(RuntimeError("EGLError(\n\terr = EGL_BAD_CONTEXT\n)"))
        assert capsys.readouterr().err == ""
    finally:
        stop._received = None
        restore()
