"""Worker processes for ``armsim run``: scenarios side by side, one per process.

The pool is started before the parent imports anything heavy (this module imports only the
standard library): each worker imports NumPy, numba, SciPy, MuJoCo and matplotlib while the
parent does the same and loads the scenario files, instead of after it (measured on 2 cores:
the two demos' tasks started 2.3-2.7 s after the command, now 1.65-1.75 s). The tasks follow
once every scenario file has been checked; if one is bad, the idle workers are stopped at once
and nothing was written.

Processes are spawned (no GL or thread state inherited) under ``concurrent.futures``, which,
unlike ``multiprocessing.Pool``, notices a worker that dies instead of waiting forever.
"""

from __future__ import annotations

import os
from pathlib import Path

# The built-in demos' folder, as planners.scenario.DEMO_DIR (a test checks they agree): read
# here without importing planners, whose first import costs ~0.4 s.
DEMO_DIR = Path(__file__).resolve().parents[2] / "assets" / "scenarios"
# The kernel groups (planners.warmup.GROUPS) every run needs.
EVERY_RUN = ("ik", "world", "minima", "timing")
# The renderer's kernel (sim.app.antialias), warmed with them where the videos are made: its
# compile seconds for planners.warmup.deal (measured as planners.warmup.COMPILE_S, after them).
RENDER_GROUP, RENDER_COMPILE_S = "render", 0.8


def default_jobs(n_scenarios: int) -> int:
    """Worker processes for ``n_scenarios``: one per scenario, at most one per usable core."""
    return max(1, min(n_scenarios, len(os.sched_getaffinity(0))))


def scenario_count(paths: list[str]) -> int:
    """How many scenarios ``armsim run`` was given (none: the built-in demos)."""
    return len(paths) or len(list(DEMO_DIR.glob("*.toml")))


def kernel_groups(paths: list[str], render: bool = False) -> tuple[str, ...]:
    """The kernel groups (planners.warmup.GROUPS) the scenarios will need, and no others: every
    run needs EVERY_RUN (IK, the world query, the dense checks, quintics that stop and the
    reference torque); the line tracker only a run with Cartesian lines (the default
    interpolation), the continuous quintics only ``via = "continuous"``, the time-optimal law
    only ``[timing] method = "time_optimal"`` (a Cartesian line past the quintic's gate
    compiles it when it comes: none of the demos' lines is), the RRT-Connect only a run with
    obstacles (the searches start with it); RENDER_GROUP (the videos' anti-aliasing) where ``render``. Read with tomllib
    alone; an unreadable file counts as needing them all (it will be reported as the user
    error it is by the parent)."""
    import tomllib

    need = dict.fromkeys(("line", "continuous", "optimal", "rrt"), False)
    for path in [Path(p) for p in paths] or sorted(DEMO_DIR.glob("*.toml")):
        try:
            if path.stat().st_size > 2**20:  # not worth parsing twice: the parent will judge it
                raise ValueError(path)
            table = tomllib.loads(path.read_text())
            timing = table.get("timing", {})
            need["line"] |= table.get("interpolation") != "joint"
            need["continuous"] |= table.get("via") == "continuous"
            need["optimal"] |= isinstance(timing, dict) and timing.get("method") == "time_optimal"
            need["rrt"] |= bool(table.get("obstacles"))
        except (OSError, ValueError, AttributeError, RecursionError):
            need = dict.fromkeys(need, True)
    # (planners.warmup.warm orders them; planners is not imported here)
    return EVERY_RUN + tuple(g for g, yes in need.items() if yes) + ((RENDER_GROUP,) if render else ())


class Workers:
    """Spawned worker processes that run :func:`sim.app.job.run_scenario` for tasks (scenario,
    out, options) handed to :meth:`submit`."""

    def __init__(self, executor, size: int):
        self.executor, self.size = executor, size
        self.futures: list = []
        self.outs: list[Path] = []

    @staticmethod
    def start(
        n_scenarios: int, jobs: int | None, groups=EVERY_RUN
    ) -> Workers | None:
        """``jobs`` workers (default :func:`default_jobs`) for ``n_scenarios``, started now
        (each imports the project and warms the kernel ``groups`` while the caller goes on);
        None to run in this process: one job, one scenario, or a ``jobs`` below 1 (which
        :func:`sim.app.run.run_cli` reports).
        Side by side, scenarios finish sooner than one after the other: rendering and plotting
        leave a core half idle (measured on 2 cores: the two demos 22.4 s -> 17.0 s)."""
        jobs = default_jobs(n_scenarios) if jobs is None else jobs
        if jobs <= 1 or n_scenarios <= 1:
            return None
        import multiprocessing
        import signal
        from concurrent.futures import ProcessPoolExecutor

        size = min(jobs, n_scenarios)
        context = multiprocessing.get_context("spawn")
        # Spawned with Ctrl-C ignored (kept across exec; Python installs its own handler only
        # where SIGINT is at its default): a terminal's Ctrl-C reaches every process of the
        # group, and a worker still importing would print KeyboardInterrupt's traceback. The
        # parent owns Ctrl-C and stops the workers with SIGTERM.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            executor = ProcessPoolExecutor(
                size, mp_context=context, initializer=_worker_init,
                initargs=(context.Value("i", 0), size, tuple(groups)),
            )  # fmt: skip
            for _ in range(size):  # the pool spawns a process per task it cannot give an idle one
                executor.submit(_ready)
        finally:
            signal.signal(signal.SIGINT, previous)
        return Workers(executor, size)

    def submit(self, tasks) -> None:
        """Hand over the tasks [(scenario, out, options)], in order."""
        from concurrent.futures.process import BrokenProcessPool

        self.outs = [task[1] for task in tasks]
        try:
            self.futures = [self.executor.submit(_starred_run, task) for task in tasks]
        except BrokenProcessPool:
            raise RuntimeError(_died("before it started")) from None

    def results(self):
        """(metrics, seconds) per scenario, in order."""
        from concurrent.futures.process import BrokenProcessPool

        for future, out in zip(self.futures, self.outs, strict=True):
            try:
                yield future.result()
            except BrokenProcessPool:
                self.stop()
                self._remove_leftovers()
                raise RuntimeError(_died(f"while writing {out}")) from None

    def stop(self) -> None:
        """SIGTERM to every worker (a busy one removes its temporary folder; an idle one
        leaves at once), then wait; the tasks not started are cancelled by the executor's own
        thread (``cancel_futures``). Safe to call again.

        No future is cancelled here: when the workers have died already (a terminal's signal
        reaches the whole group), the executor's thread marks every pending task failed, and
        in Python 3.11 a task cancelled meanwhile by another thread makes it raise
        InvalidStateError, a traceback on the user's terminal (tests/test_pool.py)."""
        # (the executor keeps its processes in a private dict, None once it is broken or shut)
        for process in list((getattr(self.executor, "_processes", None) or {}).values()):
            if process.is_alive():
                process.terminate()
        self.executor.shutdown(wait=True, cancel_futures=True)

    def _remove_leftovers(self) -> None:
        """A worker killed outright could not remove its temporary folder: this process does,
        for every scenario whose folder is not in place (:func:`sim.app.output.staging`)."""
        from sim.app.output import remove_leftovers

        for out in self.outs:
            remove_leftovers(out)


def _died(when: str) -> str:
    return (
        f"a worker process died {when} (killed, or a crash in a native library); --jobs 1 "
        "runs the scenarios in this process"
    )


_number = 0  # this worker's number, 0 ... size - 1 (see _worker_init)


def _worker_init(counter, size: int, groups) -> None:
    global _number
    import signal

    with counter.get_lock():  # each worker its own number, for the order it warms kernels in
        _number = counter.value
        counter.value += 1
    # The parent owns Ctrl-C and stops workers with SIGTERM (_leave).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _leave)
    from sim.app import notes

    notes.install()
    from planners.kernels import set_threads

    # One thread per worker for the kernels' large batches: the workers already fill the cores.
    set_threads(1)
    import sim.app.job  # noqa: F401  (everything a task needs, imported before the task comes)
    import sim.app.plots  # noqa: F401
    from planners.warmup import warm
    from sim.app.antialias import warm as warm_render

    # The kernels the scenarios need, while the parent reads their files: on a first run each
    # worker compiles a different group first (planners.warmup; the kernels' lock keeps any
    # kernel from being compiled twice), afterwards this only loads them from the cache.
    warm(groups, worker=_number, workers=size,
         extra={RENDER_GROUP: (RENDER_COMPILE_S, warm_render)})  # fmt: skip


def _ready() -> None:
    """The task each worker is started with (the pool spawns on demand)."""


_busy: Path | None = None  # the output folder of the scenario this worker runs (see _leave)


def _leave(signum, frame) -> None:
    """A worker's SIGTERM: remove the temporary folder of the scenario it runs, if any, and
    leave at once. Not by an exception: raised here, it would land wherever the worker is, and
    inside a ctypes callback or a compiled kernel it is swallowed ("Exception ignored on
    calling ctypes callback ... SystemExit: 143") or turned into another error; nor through
    the exit handlers (EGL's among them), which an interrupted teardown can hang."""
    if _busy is not None:
        from sim.app.output import remove_own_staging

        remove_own_staging(_busy)
    os._exit(143)


def _starred_run(task):
    global _busy
    from sim.app.job import timed_run

    _busy = Path(task[1])
    try:
        return timed_run(*task)
    finally:
        _busy = None
