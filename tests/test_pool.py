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
        ('interpolation = "cartesian"\n', ("line", "optimal")),
        ('interpolation = "joint"\n[[obstacles]]\nshape = "sphere"\n', ("rrt",)),
        ("not toml [", ("line", "optimal", "rrt")),
    ],
)
def test_workers_warm_only_the_kernel_groups_the_scenarios_need(tmp_path, text, extra):
    """A joint-mode quintic run without obstacles warms EVERY_RUN alone; Cartesian lines add the
    line tracker and the time-optimal law (the quintic's gate), ``time_optimal`` adds the law,
    obstacles the RRT-Connect; an unreadable file counts as needing everything."""
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert kernel_groups([str(path)]) == EVERY_RUN + extra


def test_the_demos_warm_every_group_and_the_renderers_where_they_render():
    from planners.warmup import GROUPS
    from sim.app.pool import RENDER_GROUP

    assert sorted(kernel_groups([])) == sorted(GROUPS)
    assert sorted(kernel_groups([], render=True)) == sorted((*GROUPS, RENDER_GROUP))
