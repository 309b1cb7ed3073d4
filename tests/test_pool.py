"""armsim run's worker pool (sim.app.pool): stopping it at any moment stays quiet."""

import multiprocessing
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import process as futures_process

import pytest

from sim.app.pool import EVERY_RUN, Workers, kernel_groups


def test_stop_while_the_executor_finds_its_workers_dead_raises_nothing(monkeypatch):
    """A terminal's SIGTERM reaches the workers and the parent together: the workers leave at
    once, and the parent stops the pool while the executor's management thread finds it
    broken. That thread then marks every pending task failed, and in Python 3.11 a task that
    someone else cancelled meanwhile makes it raise InvalidStateError, whose traceback reached
    the user's terminal (test_signals caught it once in 50 moments). Held here at that
    moment: the thread has seen the dead worker and waits, in terminate_broken, until stop()
    has run as far as it runs without it."""
    manager = getattr(futures_process, "_ExecutorManagerThread", None)
    if manager is None or not hasattr(manager, "terminate_broken"):
        pytest.skip("this Python's ProcessPoolExecutor has no terminate_broken to hold")
    gate = threading.Event()
    original = manager.terminate_broken

    def held(self, cause):
        gate.wait(30)
        return original(self, cause)

    monkeypatch.setattr(manager, "terminate_broken", held)
    executor = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
    workers = Workers(executor, 1)
    workers.futures = [executor.submit(time.sleep, 60) for _ in range(4)]
    time.sleep(1.0)  # the worker started (the first tasks are handed over, the rest pending)
    seen = []
    monkeypatch.setattr(threading, "excepthook", lambda args: seen.append(args.exc_type.__name__))
    try:
        for process in list(executor._processes.values()):
            process.kill()  # the group's signal: the worker is gone
            process.join()
        time.sleep(0.3)  # the management thread has found it and waits in terminate_broken
        stopping = threading.Thread(target=workers.stop)
        stopping.start()
        time.sleep(0.3)  # stop() has done what it does before it waits for that thread
        gate.set()
        stopping.join(30)
        assert not stopping.is_alive()
    finally:
        gate.set()  # never leave the executor's thread waiting
    assert seen == []
    assert all(f.done() for f in workers.futures)


@pytest.mark.parametrize(
    "text, extra",
    [
        ('interpolation = "joint"\n', ()),
        ('interpolation = "joint"\n[timing]\nmethod = "time_optimal"\n', ("optimal",)),
        ('interpolation = "cartesian"\n', ("line",)),
        ('interpolation = "joint"\nvia = "continuous"\n', ("continuous",)),
        ('interpolation = "joint"\n[[obstacles]]\nshape = "sphere"\n', ("rrt",)),
        ("not toml [", ("line", "continuous", "optimal", "rrt")),
    ],
)
def test_workers_warm_only_the_kernel_groups_the_scenarios_need(tmp_path, text, extra):
    """A joint-mode quintic run without obstacles warms EVERY_RUN alone; Cartesian lines add the
    line tracker, continuous vias their quintics, ``time_optimal`` its law, obstacles the
    RRT-Connect; an unreadable file counts as needing everything."""
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert kernel_groups([str(path)]) == EVERY_RUN + extra


def test_the_renderers_kernel_is_warmed_where_the_videos_are_made():
    from sim.app.pool import RENDER_GROUP

    assert RENDER_GROUP not in kernel_groups([])
    assert kernel_groups([], render=True) == (*kernel_groups([]), RENDER_GROUP)


_KERNELS_USED = """
import sys
from pathlib import Path
import test_kernels
out, paths = Path(sys.argv[2]), sys.argv[3:]
if sys.argv[1] == "warm":
    from planners.warmup import warm
    from sim.app.pool import kernel_groups
    warm(kernel_groups(paths))
else:
    from planners.scenario import load_scenario
    from sim.app.job import JobOptions, run_scenario
    for k, path in enumerate(paths):
        run_scenario(load_scenario(path), out / str(k), JobOptions(render=False, quiet=True))
for name, d in sorted(test_kernels._dispatchers()):
    for sig in d.signatures:
        print(name, sig)
"""


@pytest.mark.parametrize("variant", ["demos", "joint, continuous"])
def test_the_groups_warmed_for_scenarios_are_the_kernels_their_jobs_use(tmp_path, variant):
    """What a worker warms for the scenarios (kernel_groups, then planners.warmup.warm) is what
    their jobs then use, kernel by kernel and signature by signature, each in a fresh process:
    nothing a run needs is left to compile in the middle of it, and nothing it does not need
    is compiled on a first run (a first run is mostly compilation). The demos; and one of them
    with joint interpolation and continuous vias. (Their videos' kernel: the test above.)"""
    import subprocess
    import sys
    from pathlib import Path

    from planners.scenario import demo_scenarios

    paths = [str(p) for p in demo_scenarios()]
    if variant != "demos":
        text = Path(paths[0]).read_text()
        text = text.replace('interpolation = "cartesian"', 'interpolation = "joint"')
        text = text.replace('via = "stop"', 'via = "continuous"')
        assert 'via = "continuous"' in text and 'interpolation = "joint"' in text
        paths = [str(tmp_path / "variant.toml")]
        Path(paths[0]).write_text(text)
    used = {}
    for mode in ("warm", "run"):  # (the warm one first: the run then loads from the cache)
        out = subprocess.run(
            [sys.executable, "-c", _KERNELS_USED, mode, str(tmp_path / "out"), *paths],
            capture_output=True, text=True, timeout=600, cwd=Path(__file__).parent,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr[-2000:]
        used[mode] = out.stdout.splitlines()
    assert used["warm"] == used["run"]
    assert any("world.query" in line for line in used["run"])
