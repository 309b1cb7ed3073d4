"""Sweeps: the cross product of scenarios x seeds x settings, run on dask.distributed (a
``LocalCluster`` of worker processes by default, an existing scheduler when given), one row per
run in ``DIR/results.sqlite``.

* **A run is what it holds.** Its id hashes the parsed scenario with the run's settings and
  seed applied, every default explicit (:func:`planners.scenario.scenario_table`), the robot
  file's bytes and armsim's version (with its git commit in a checkout): the same content in
  two folders is one run, an edited file a new one. The folder name keeps the scenario's name
  and seed beside 12 hex digits of the hash.
* **One study per folder.** ``DIR/sweep.json`` (the manifest) holds the definition: the inputs
  with their SHA-256, the seeds, the settings, and whether runs render and plot. Rerunning the
  same definition resumes it; another is refused in one line that names the difference, unless
  ``--extend`` widens the study. ``--render`` (or figures) on recorded runs makes what is
  missing.
* Each run writes its folder as ``armsim run`` does (``DIR/runs/<run_id>/``; renders off unless
  asked) and returns one row; the driver is the only writer of the database, and commits each
  row as it arrives, so an interrupted sweep leaves a consistent database.
* A worker process that dies mid-run costs that run only: dask retries it once
  (``distributed.scheduler.allowed-failures = 1``), then it is recorded as ``crash`` with the
  cause. An exception inside a run is caught there and recorded (``crash`` for a bug). The
  next run of the same study retries every ``crash`` (``--retry user-error`` etc. re-runs those
  too).

Row status: ``ok`` (clean in simulation), ``not clean`` (written, with faults found in
simulation), ``planning error`` (no path, or a waypoint out of reach / in collision),
``user error`` (a bad scenario), ``crash``. The columns are :data:`COLUMNS` (documented in the
README). Exit codes: 0 every run of the study ok, 3 results written but some runs not clean or
failed, 2 a user error (nothing run), 1 a bug.
"""

from __future__ import annotations

import json
import os
import signal
import time
import traceback
from pathlib import Path

from planners.errors import ArmsimError, PlanningError, SweepError
from sim.app.results import (  # noqa: F401  (the sweep's names, in one place for callers)
    COLUMNS,
    STATUSES,
    ResultsDB,
    attempts_of,
    note_attempt,
)
from sim.app.study import (  # noqa: F401
    Definition,
    RunSpec,
    load_with,
    parse_seeds,
    parse_settings,
    plan_sweep,
    settle_definition,
)


def execute(spec: RunSpec, kernel_threads: int | None = None) -> dict:
    """One run in a worker process -> its row (never raises: every outcome is a status).

    ``kernel_threads``: numba threads for this run's compiled kernels (None: numba's default,
    one per core). Local workers that share the cores take their share: TBB's idle threads
    spin, so several processes with a thread per core each slow one another down."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    import numba
    import numpy as np

    if kernel_threads is not None:
        numba.set_num_threads(max(1, min(kernel_threads, numba.config.NUMBA_NUM_THREADS)))
    adaptive_malloc()

    from sim.app.job import JobOptions, run_scenario

    row = {c: None for c in COLUMNS}
    row.update(
        run_id=spec.run_id,
        source=spec.path,
        seed=spec.seed,
        settings=json.dumps(dict(spec.settings)),
    )
    row["scenario"] = Path(spec.path).stem
    attempts = note_attempt(Path(spec.out), spec.run_id)
    t0 = time.perf_counter()
    try:
        scenario = load_with(spec.path, spec.seed, spec.settings)
        row.update(
            scenario=scenario.name, robot=scenario.robot.name, method=scenario.planner.method
        )
        out = Path(spec.out) / "runs" / spec.run_id
        m = run_scenario(
            scenario,
            out,
            JobOptions(render=spec.render, plots=spec.plots, arrays=spec.arrays, force=True,
                       quiet=True),  # fmt: skip
        )
        sh, av = m["paths"]["shortest"], m["paths"]["avoiding"]
        track = np.asarray(av["tracking_error_rad"]["max"])
        bound = np.asarray(av["tracking_error_rad"]["bound"])
        row.update(
            status="ok" if m["clean"] else "not clean",
            message="; ".join(f["message"] for f in av["verdict"]["faults"]) or None,
            planning_s=m["timing_s"]["planning"],
            simulation_s=m["timing_s"]["simulation"],
            shortest_length_m=sh["ee_path_length_m"]["planned"],
            avoiding_length_m=av["ee_path_length_m"]["planned"],
            shortest_time_s=sh["total_time_s"],
            avoiding_time_s=av["total_time_s"],
            length_overhead=m["overheads"]["path_length_ratio"],
            time_overhead=m["overheads"]["time_ratio"],
            min_clearance_m=av["min_planned_clearance_m"],
            contacts_obstacle=av["contacts"]["robot_obstacle"]["count"],
            contacts_floor=av["contacts"]["robot_floor"]["count"],
            contacts_self=av["contacts"]["robot_self"]["count"],
            max_tracking_rad=float(track.max()),
            tracking_over_bound=float((track / bound).max()),
            peak_velocity_over_limit=float(
                np.max(
                    np.asarray(av["peak_velocity_rad_s"]["tracked"])
                    / av["peak_velocity_rad_s"]["limit"]
                )
            ),
            shortest_clean=int(not [f for f in sh["verdict"]["faults"]
                                    if f["kind"] != "robot-obstacle"]),  # fmt: skip
            shortest_fallbacks=sum("joint interpolation used" in n for n in sh["notes"]),
            shortest_contacts_floor=sh["contacts"]["robot_floor"]["count"],
            shortest_contacts_obstacle=sh["contacts"]["robot_obstacle"]["count"],
            peak_acceleration_over_limit=float(
                np.max(
                    np.asarray(av["peak_acceleration_rad_s2"]["tracked"])
                    / av["peak_acceleration_rad_s2"]["limit"]
                )
            ),
        )
    except PlanningError as exc:
        row.update(status="planning error", message=str(exc))
    except ArmsimError as exc:
        row.update(status="user error", message=str(exc))
    except Exception as exc:  # a bug: recorded, the sweep goes on
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        row.update(
            status="crash", message=f"{type(exc).__name__}: {exc} ({tb.filename}:{tb.lineno})"
        )
    row["total_s"] = time.perf_counter() - t0
    row["finished_at"] = time.time()
    row["attempts"] = attempts
    return row


def _probe(paths: list[str], out: str) -> str | None:
    """Run on a worker: what it cannot do of a sweep's file work, or None (reading every
    input; making run folders in ``out``, as :func:`sim.app.output.check_writable` tries)."""
    from planners.errors import OutputError
    from sim.app.output import check_writable

    for p in paths:
        if not os.access(p, os.R_OK):
            return f"cannot read {p}"
    if not Path(out).is_dir():  # the driver made it: this worker does not share its files
        return f"cannot write into {out}: no such folder on this worker"
    try:
        check_writable(Path(out) / "runs" / "probe")
    except OutputError as exc:
        return str(exc)
    return None


def _connect(scheduler: str, timeout: float = 7.0):
    """A client of the scheduler at ``scheduler``, or SweepError within ``timeout`` [s]."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        why = " ".join(str(exc).split())[:160]
        raise SweepError(
            f"--scheduler {scheduler}: no Dask scheduler answered within {timeout:g} s ({why})"
        ) from None


RETRY_CHOICES = ("user-error", "planning-error", "not-clean")


_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)


def adaptive_malloc() -> bool:
    """In a process started with ``MALLOC_TRIM_THRESHOLD_`` (a ``dask worker``'s nanny sets
    it; :func:`local_cluster` does not), raise glibc's mmap and trim thresholds to 32 and
    64 MiB, once: that variable pins the mmap threshold at 128 kB, and every larger array then
    comes from a fresh mmap faulted in page by page. True where it acted."""
    global _MALLOC_DONE
    if _MALLOC_DONE or "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return False
    _MALLOC_DONE = True
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20)
                    and libc.mallopt(_M_TRIM_THRESHOLD, 64 << 20))  # fmt: skip
    except (OSError, AttributeError):  # not glibc: its own allocator, left as it is
        return False


_MALLOC_DONE = False


def local_cluster(n: int):
    """A LocalCluster of ``n`` worker processes, one thread each, as sweeps run them.

    * Spawned with Ctrl-C ignored (kept across exec): a terminal's Ctrl-C reaches the whole
      process group, and each worker printed its asyncio traceback; the driver owns Ctrl-C
      and closes the cluster.
    * No dashboard, and the scheduler's HTTP server (which it starts anyway) on a free port,
      not 8787: another cluster holding it gave "Port 8787 is already in use".
    * Without the ``MALLOC_TRIM_THRESHOLD_`` dask's nanny sets for its workers: that variable
      also fixes glibc's mmap threshold at 128 kB, so every array above it (a run's samples)
      came from a fresh mmap, page by page: the reference torque's recursion took 6.5x as long
      (578k page faults for 20 calls, 2k without), a run 0.69 -> 0.61 s (bench/sweep.py).
    * Without work stealing: the runs wait in the scheduler's queue until a worker is free
      (dask's queuing), so there is nothing to steal, and its balancing pass over the workers'
      occupancy took the driver's share of the cores (with 10^4 runs queued, WorkStealing
      was the driver's busiest frame, the driver at 13-20 % of a core).
    """
    import logging

    import dask
    from distributed import LocalCluster

    spawn_env = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ",
                                                  {}).items() if not k.startswith("MALLOC_")}  # fmt: skip
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": spawn_env,
                              "distributed.scheduler.work-stealing": False}):  # fmt: skip
            return LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                scheduler_kwargs={"dashboard_address": ":0"},
                silence_logs=logging.CRITICAL + 1,
            )
    finally:
        signal.signal(signal.SIGINT, previous)


def run_sweep(
    specs: list[RunSpec],
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    extend: bool = False,
    retry: tuple[str, ...] = (),
) -> dict:
    """Run what ``out``'s study lacks of ``specs`` -> counts by status (and ``skipped``).

    Lacking: a run not recorded, a ``crash`` (always retried), a status named in ``retry``
    (``RETRY_CHOICES``), a recorded run without the MP4s or figures its spec asks for. The
    folder's manifest is settled first (:func:`settle_definition`); with ``scheduler`` the
    cluster is reached (10 s at most) and a worker checks it can read the inputs and write
    the folder before anything is recorded."""
    import logging

    import dask
    from distributed import Client, as_completed
    from distributed.scheduler import KilledWorker

    out = Path(out).resolve()
    # distributed's log is off: what goes wrong reaches us as exceptions (a dead worker as
    # KilledWorker, recorded), and its shutdown logs tracebacks of cancelled tasks
    logging.getLogger("distributed").setLevel(logging.CRITICAL + 1)
    client = _connect(scheduler) if scheduler else None  # before anything is written
    cluster = bar = None
    made = not out.exists()
    try:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SweepError(f"--out {out}: cannot be made ({exc.strerror or exc})") from None
        if client is not None:
            why = client.submit(_probe, sorted({s.path for s in specs}), str(out), pure=False)
            why = why.result()
            if why is not None:
                raise SweepError(f"--scheduler {scheduler}: a worker {why}")
        from sim.app.output import remove_dead_staging

        remove_dead_staging(out / "runs")  # a killed earlier sweep's half-written runs
        db_path = out / "results.sqlite"
        recorded = {}
        if db_path.exists():  # a file that is not a database is refused before anything else
            db = ResultsDB(db_path)
            recorded = db.statuses()
            db.close()
        files = sorted({s.path for s in specs})
        seeds = sorted({s.seed for s in specs})
        combos = list({json.dumps(s.settings): s.settings for s in specs}.values())
        render = any(s.render for s in specs)
        plots = any(s.plots for s in specs)
        arrays = any(s.arrays for s in specs)
        definition = Definition.of(files, seeds, combos, render, plots, arrays)
        settle_definition(out, definition, extend, bool(recorded))
        db = ResultsDB(db_path)
        statuses = db.statuses()
        again = {"crash"} | {r.replace("-", " ") for r in retry}

        def lacking(spec: RunSpec) -> bool:
            status = statuses.get(spec.run_id)
            if status is None or status in again:
                return True
            run = out / "runs" / spec.run_id
            if status in ("ok", "not clean"):
                if spec.render and not (run / "avoiding.mp4").is_file():
                    return True
                if spec.plots and not (run / "velocity.png").is_file():
                    return True
                if spec.arrays and not (run / "avoiding" / "trajectory.npz").is_file():
                    return True
            return False

        todo = [s for s in specs if lacking(s)]
        counts = {"skipped": len(specs) - len(todo), **{s: 0 for s in STATUSES}}
        if not todo:
            db.close()
            return counts
        with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
            threads = None  # a given scheduler's workers: their own machines, numba's default
            if client is None:
                n = workers or os.cpu_count() or 1
                threads = max(1, (os.cpu_count() or 1) // n)
                cluster = local_cluster(n)
                client = Client(cluster)
            futures = {
                client.submit(execute, s, threads, key=s.run_id, pure=False): s for s in todo
            }
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=len(todo), desc="sweep", unit="run", disable=None)
            for future in as_completed(futures):
                spec = futures[future]
                try:
                    row = future.result()
                except KilledWorker as exc:
                    row = {c: None for c in COLUMNS}
                    row.update(
                        run_id=spec.run_id,
                        scenario=spec.name,
                        source=spec.path,
                        seed=spec.seed,
                        settings=json.dumps(dict(spec.settings)),
                        status="crash",
                        message=f"the worker process died twice running it ({exc})",
                        attempts=attempts_of(out, spec.run_id),
                        finished_at=time.time(),
                    )
                db.add(row)
                counts[row["status"]] += 1
                if bar is not None:
                    bar.update()
                    failed = counts["planning error"] + counts["user error"] + counts["crash"]
                    bar.set_postfix(failed=failed, not_clean=counts["not clean"], refresh=False)
        db.close()
        return counts
    except SweepError:
        if made:  # refused before any run: leave nothing behind
            import shutil

            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            try:
                client.close()
            except Exception:
                pass
        if cluster is not None:
            try:
                cluster.close()
            except Exception:
                pass
        if (out / "runs").is_dir():  # what workers killed outright left (they are gone now)
            from sim.app.output import remove_dead_staging

            remove_dead_staging(out / "runs")


def study_statuses(out: Path, specs: list[RunSpec]) -> dict[str, int]:
    """How the runs of ``specs`` stand in ``out``'s database: status -> count."""
    db = ResultsDB(Path(out) / "results.sqlite")
    try:
        statuses = db.statuses()
    finally:
        db.close()
    counts: dict[str, int] = {}
    for spec in specs:
        st = statuses.get(spec.run_id, "not run")
        counts[st] = counts.get(st, 0) + 1
    return counts


EXIT_NOT_ALL_OK = 3  # results written, but some runs not clean or failed


def run_cli(args) -> int:
    """``armsim sweep``: see :func:`sim.app.cli.build_parser`. Returns 0 when every run of
    the command is ``ok``, 3 when some are not clean or failed (their rows say why)."""
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers: expected >= 1, got {args.workers}")
    seeds, settings = parse_seeds(args.seeds), parse_settings(args.set or [])
    specs = plan_sweep(args.inputs, seeds, settings, args.out, args.render, not args.no_plots,
                       args.arrays)  # fmt: skip
    counts = run_sweep(
        specs,
        Path(args.out),
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        extend=args.extend,
        retry=tuple(args.retry or ()),
    )
    study = study_statuses(Path(args.out), specs)
    if not args.quiet:
        parts = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        standing = ", ".join(f"{v} {k}" for k, v in sorted(study.items()))
        print(f"sweep: {len(specs)} runs ({parts}); all of them now: {standing}; "
              f"results in {Path(args.out) / 'results.sqlite'}")  # fmt: skip
    return 0 if set(study) <= {"ok"} else EXIT_NOT_ALL_OK
