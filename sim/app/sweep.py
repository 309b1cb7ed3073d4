"""Sweeps: the cross product of scenarios x seeds x settings, run on dask.distributed (a
``LocalCluster`` of worker processes by default, an existing scheduler when given), one row per
run in ``DIR/results.sqlite``.

* Each run writes its folder as ``armsim run`` does (``DIR/runs/<run_id>/``; renders off unless
  asked) and returns one row; the driver is the only writer of the database, and commits each
  row as it arrives, so an interrupted sweep leaves a consistent database.
* Resumable: a run whose ``run_id`` (scenario, seed and settings) is already recorded is
  skipped.
* A worker process that dies mid-run costs that run only: dask retries it once
  (``distributed.scheduler.allowed-failures = 1``), then it is recorded as ``crash`` with the
  cause. An exception inside a run is caught there and recorded (``crash`` for a bug, with its
  message).

Row status: ``ok`` (clean in simulation), ``not clean`` (written, with faults found in
simulation), ``planning error`` (no path, or a waypoint out of reach / in collision),
``user error`` (a bad scenario or setting), ``crash``. The columns are :data:`COLUMNS`
(documented in the README).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import sqlite3
import time
import tomllib
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planners.errors import ArmsimError, PlanningError, ScenarioError

COLUMNS = {
    "run_id": "TEXT PRIMARY KEY",
    "scenario": "TEXT",
    "source": "TEXT",
    "robot": "TEXT",
    "seed": "INTEGER",
    "settings": "TEXT",  # JSON of the --set overrides of this run
    "method": "TEXT",
    "status": "TEXT",
    "message": "TEXT",
    "planning_s": "REAL",
    "simulation_s": "REAL",
    "total_s": "REAL",
    "shortest_length_m": "REAL",
    "avoiding_length_m": "REAL",
    "shortest_time_s": "REAL",
    "avoiding_time_s": "REAL",
    "length_overhead": "REAL",
    "time_overhead": "REAL",
    "min_clearance_m": "REAL",
    "contacts_obstacle": "INTEGER",
    "contacts_floor": "INTEGER",
    "contacts_self": "INTEGER",
    "max_tracking_rad": "REAL",
    "tracking_over_bound": "REAL",
    "peak_velocity_over_limit": "REAL",
    "peak_acceleration_over_limit": "REAL",
    "attempts": "INTEGER",
    "finished_at": "REAL",
}
STATUSES = ("ok", "not clean", "planning error", "user error", "crash")


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario file, a seed and settings overrides (``{"planner.particles": 20}``)."""

    path: str
    seed: int
    settings: tuple[tuple[str, Any], ...]
    out: str
    render: bool = False
    plots: bool = True  # (not part of run_id: the figures do not change the results)

    @property
    def run_id(self) -> str:
        key = json.dumps([Path(self.path).stem, self.seed, list(self.settings)], sort_keys=True)
        digest = hashlib.sha1(key.encode()).hexdigest()[:10]
        return f"{Path(self.path).stem}__s{self.seed}__{digest}"


def parse_seeds(text: str) -> list[int]:
    """``0:4`` -> 0, 1, 2, 3 (half-open, as in Python); ``5``; ``1,3,7``."""
    try:
        if ":" in text:
            lo, hi = (int(x) for x in text.split(":"))
            if hi <= lo:
                raise ValueError
            return list(range(lo, hi))
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise ScenarioError(
            f"--seeds: expected START:STOP (half-open), N or a comma list, got {text!r}"
        ) from None


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text, text)


def parse_settings(items: list[str]) -> list[tuple[tuple[str, Any], ...]]:
    """``["planner.particles=20,40", "via=stop"]`` -> the cross product of the values."""
    axes = []
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise ScenarioError(f"--set: expected KEY=V1[,V2...], got {item!r}")
        axes.append([(key.strip(), _value(v.strip())) for v in values.split(",")])
    return [tuple(combo) for combo in itertools.product(*axes)] if axes else [()]


def scenario_files(inputs: list[str]) -> list[Path]:
    """Scenario files from files and folders (every ``*.toml`` of a folder, sorted)."""
    out = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            out.extend(sorted(p.glob("*.toml")))
        elif p.is_file():
            out.append(p)
        else:
            raise ScenarioError(f"{p}: no such scenario file or folder")
    if not out:
        raise ScenarioError(f"no scenario files in {inputs}")
    return out


def load_with(path: str, seed: int, settings) -> Any:
    """The scenario at ``path`` with the run's seed and settings applied (validated)."""
    from planners.scenario import scenario_from_dict

    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read: {exc}") from None
    for key, value in settings:
        table = data
        *parents, leaf = key.split(".")
        for part in parents:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise ScenarioError(f"--set {key}: {part} is not a table")
        table[leaf] = value
    data.setdefault("planner", {})["seed"] = int(seed)
    return scenario_from_dict(data, source=str(p), base_dir=p.parent)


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
            scenario, out, JobOptions(render=spec.render, plots=spec.plots, force=True, quiet=True)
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


ATTEMPTS = "attempts"  # DIR/attempts/<run_id>: one line per start of the run, by any worker


def note_attempt(out: Path, run_id: str) -> int:
    """Record that a worker starts ``run_id`` -> how many times it has been started (this
    one included). Also removes what an earlier attempt left half-written (its private
    ``runs/.<run_id>.*`` folder, if its worker died)."""
    import shutil

    folder = out / ATTEMPTS
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / run_id
    with open(path, "a") as f:  # O_APPEND: one short line per write, never interleaved
        f.write(f"{os.getpid()} {time.time()}\n")
    for stale in (out / "runs").glob(f".{run_id}.*"):
        shutil.rmtree(stale, ignore_errors=True)
    return len(path.read_text().splitlines())


def attempts_of(out: Path, run_id: str) -> int:
    """How many times ``run_id`` was started (0 if never)."""
    path = Path(out) / ATTEMPTS / run_id
    return len(path.read_text().splitlines()) if path.exists() else 0


class ResultsDB:
    """``DIR/results.sqlite``: table ``runs`` (:data:`COLUMNS`), written by the driver only."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.conn = sqlite3.connect(self.path)
        self.conn.execute("PRAGMA journal_mode=WAL")
        cols = ", ".join(f'"{c}" {t}' for c, t in COLUMNS.items())
        self.conn.execute(f"CREATE TABLE IF NOT EXISTS runs ({cols})")
        self.conn.commit()

    def done(self) -> set[str]:
        return {r[0] for r in self.conn.execute("SELECT run_id FROM runs")}

    def add(self, row: dict) -> None:
        cols = list(COLUMNS)
        marks = ", ".join("?" for _ in cols)
        names = ", ".join(f'"{c}"' for c in cols)
        with self.conn:  # one transaction per row: a row is there whole or not at all
            self.conn.execute(
                f"INSERT OR IGNORE INTO runs ({names}) VALUES ({marks})", [row.get(c) for c in cols]
            )

    def rows(self) -> list[dict]:
        cur = self.conn.execute("SELECT * FROM runs ORDER BY run_id")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur]

    def close(self) -> None:
        self.conn.close()


def plan_sweep(inputs, seeds, settings, out, render=False, plots=True) -> list[RunSpec]:
    files = scenario_files(inputs)
    return [
        RunSpec(str(f), s, combo, str(out), render, plots)
        for f in files
        for combo in settings
        for s in seeds
    ]


def run_sweep(
    specs: list[RunSpec],
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> dict:
    """Run the specs not yet in ``out/results.sqlite`` -> counts by status (and ``skipped``)."""
    import logging
    import os

    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    db = ResultsDB(out / "results.sqlite")
    done = db.done()
    todo = [s for s in specs if s.run_id not in done]
    counts = {"skipped": len(specs) - len(todo), **{s: 0 for s in STATUSES}}
    if not todo:
        db.close()
        return counts
    cluster = None
    bar = None
    logging.getLogger("distributed").setLevel(logging.ERROR)  # one line per message, ours
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        try:
            threads = None  # a given scheduler's workers: their own machines, numba's default
            if scheduler:
                client = Client(scheduler)
            else:
                n = workers or os.cpu_count() or 1
                threads = max(1, (os.cpu_count() or 1) // n)
                cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=40,
                )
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
                        scenario=Path(spec.path).stem,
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
        finally:
            if bar is not None:
                bar.close()
            db.close()
            try:
                client.close()
            except Exception:
                pass
            if cluster is not None:
                cluster.close()
    return counts


def run_cli(args) -> int:
    """``armsim sweep``: see :func:`sim.app.cli.build_parser`."""
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers: expected >= 1, got {args.workers}")
    seeds, settings = parse_seeds(args.seeds), parse_settings(args.set or [])
    specs = plan_sweep(args.inputs, seeds, settings, args.out, args.render, not args.no_plots)
    for combo in settings:  # a bad key or value is a user error now, not one row per run later
        load_with(specs[0].path, seeds[0], combo)
    counts = run_sweep(
        specs,
        Path(args.out),
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
    )
    if not args.quiet:
        parts = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        print(f"sweep: {len(specs)} runs ({parts}); results in {Path(args.out) / 'results.sqlite'}")
    return 0
