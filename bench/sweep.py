"""Sweeps on this machine: throughput with 1 and 2 workers (renders off; and 2 workers with the
figures off, ``--no-plots``), a 200-scene sweep
timed and extrapolated to 10^4 scenes, and the paper's PSO against OMPL's RRTConnect on the
same 200 scenes (same validity, timing and simulation).

Run: ``python bench/sweep.py [--scenes 200] [--throughput 20]``
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

# Run as a script, this file's folder comes first on sys.path and "sim" would be bench/sim.py.
HERE = Path(__file__).resolve().parent
sys.path[:] = [str(HERE.parent)] + [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.append(str(HERE))
os.environ.setdefault("MUJOCO_GL", "egl")

# First, before numpy: one BLAS thread, inherited by the workers, as `armsim` sets it.
import sim.app.cli  # noqa: E402, F401

# isort: split
import numpy as np  # noqa: E402
from _util import header  # noqa: E402

from planners.generate import SuiteOptions, generate_suite, write_suite  # noqa: E402
from sim.app.sweep import ResultsDB, plan_sweep, run_sweep  # noqa: E402


def timed_sweep(suite, out, settings, workers, plots=True):
    specs = plan_sweep([str(suite)], [0], settings, out, plots=plots)
    t0 = time.perf_counter()
    run_sweep(specs, out, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    db = ResultsDB(out / "results.sqlite")
    rows = db.rows()
    db.close()
    return wall, rows


def throughput(root: Path, runs: int) -> None:
    """``runs`` generated scenes (half per arm) swept with 2 local workers and ``--no-plots``
    (and without ``--arrays``), as ``armsim sweep`` runs them: the rate, the projection to 10^4 runs, and where a run's time
    goes (its own total, planning and simulation from the database; the rest of the wall per
    run is the driver's and dask's)."""
    suite = root / "throughput"
    for robot in ("puma560", "vx300"):
        write_suite(generate_suite(SuiteOptions(robot=robot), runs // 2, seed=500), suite)
    specs = plan_sweep([str(suite)], [0], [()], root / "tp", plots=False)
    t0 = time.perf_counter()
    run_sweep(specs, root / "tp", workers=2, progress=False)
    wall = time.perf_counter() - t0
    db = ResultsDB(root / "tp" / "results.sqlite")
    rows = db.rows()
    db.close()
    total = np.array([r["total_s"] for r in rows], float)
    plan = np.array([r["planning_s"] or 0.0 for r in rows], float)
    sim = np.array([r["simulation_s"] or 0.0 for r in rows], float)
    other = total - plan - sim
    per = wall / len(rows)
    print(f"throughput: {len(rows)} runs, 2 workers, --no-plots: {wall:.0f} s -> "
          f"{60 / per:.1f} runs/min; 10^4 runs in {1e4 * per / 60:.0f} min (goal <= 60)")  # fmt: skip
    print(f"  per run, in its worker: total median {np.median(total):.3f} s (mean {total.mean():.3f}), "
          f"planning {np.median(plan):.3f}, simulation {np.median(sim):.3f}, the rest "
          f"{np.median(other):.3f} s median / {other.mean():.3f} mean (goal <= 0.1 s)")  # fmt: skip
    print(f"  outside the runs (cluster start, scheduling, the driver's writes): "
          f"{wall - total.sum() / 2:.1f} s of {wall:.0f} s")  # fmt: skip
    disk = sum(f.stat().st_size for f in (root / "tp").rglob("*") if f.is_file())
    print(f"  on disk: {disk / len(rows) / 1e3:.0f} kB a run (no --arrays) -> "
          f"{disk / len(rows) * 1e4 / 1e9:.2f} GB for 10^4 runs")  # fmt: skip
    statuses = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    print(f"  statuses: {statuses}\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", choices=("throughput",), help="run one section")
    ap.add_argument("--runs", type=int, default=400, help="runs of the throughput section")
    ap.add_argument(
        "--scenes", type=int, default=200, help="scenes in the big sweep (half per arm)"
    )
    ap.add_argument("--throughput", type=int, default=20, help="scenes in the 1- vs 2-worker runs")
    args = ap.parse_args()
    header("sweeps: throughput, a big sweep, PSO vs RRTConnect")
    root = Path(tempfile.mkdtemp(prefix="armsim-sweep-bench-"))
    throughput(root, args.runs)
    if args.only == "throughput":
        sys.stdout.flush()
        os._exit(0)
    big = root / "suite"
    for robot in ("puma560", "vx300"):
        write_suite(generate_suite(SuiteOptions(robot=robot), args.scenes // 2, seed=100), big)
    small = root / "small"
    small.mkdir()
    for p in sorted(big.glob("*.toml"))[:: max(1, args.scenes // args.throughput)][
        : args.throughput
    ]:
        (small / p.name).write_text(p.read_text())
    n_small = len(list(small.glob("*.toml")))
    rates = {}
    for workers in (1, 2):
        wall, rows = timed_sweep(small, root / f"tp{workers}", [()], workers)
        rates[workers] = len(rows) / wall * 60
        print(
            f"throughput, {n_small} runs, {workers} worker(s): {wall:6.1f} s -> {rates[workers]:.1f} runs/min"
        )
    print(f"2 workers / 1 worker: {rates[2] / rates[1]:.2f}x (goal >= 1.8x)")
    wall, rows = timed_sweep(small, root / "tp_np", [()], 2, plots=False)
    bare = len(rows) / wall * 60
    print(
        f"throughput, {n_small} runs, 2 workers, --no-plots: {wall:6.1f} s -> {bare:.1f} runs/min"
        f" ({bare / rates[2]:.2f}x with plots; 10^4 scenes in {1e4 / bare / 60:.1f} h)\n"
    )
    settings = [(("planner.method", "pso"),), (("planner.method", "rrtconnect"),)]
    wall, rows = timed_sweep(big, root / "big", settings, 2)
    print(f"{len(rows)} runs ({args.scenes} scenes x PSO, RRTConnect) with 2 workers: {wall:.0f} s")
    per = wall / len(rows)
    print(
        f"  {60 / per:.1f} runs/min -> 10^4 scenes (one method) in {1e4 * per / 3600:.1f} h on this machine\n"
    )
    by = {}
    for r in rows:
        by.setdefault(r["method"], {})[(r["scenario"], r["seed"])] = r
    print(
        f"{'method':<11} {'runs':>5} {'planned %':>9} {'clean %':>8} {'median plan [s]':>16} {'median length overhead':>23}"
    )
    for method, rs in by.items():
        vals = list(rs.values())
        planned = [r for r in vals if r["status"] in ("ok", "not clean")]
        clean = [r for r in vals if r["status"] == "ok"]
        t = np.median([r["planning_s"] for r in planned]) if planned else float("nan")
        lo = np.median([r["length_overhead"] for r in planned]) if planned else float("nan")
        print(
            f"{method:<11} {len(vals):5d} {100 * len(planned) / len(vals):9.1f} {100 * len(clean) / len(vals):8.1f} {t:16.2f} {lo:23.3f}"
        )
    pso, rrt = by.get("pso", {}), by.get("rrtconnect", {})
    both = [
        k for k in pso if k in rrt and pso[k]["avoiding_length_m"] and rrt[k]["avoiding_length_m"]
    ]
    if both:
        ratio = np.array([rrt[k]["avoiding_length_m"] / pso[k]["avoiding_length_m"] for k in both])
        tr = np.array([rrt[k]["planning_s"] / pso[k]["planning_s"] for k in both])
        print(
            f"\nwhere both planned ({len(both)} scenes): avoiding path length RRTConnect / PSO median "
            f"{np.median(ratio):.3f}; planning time RRTConnect / PSO median {np.median(tr):.2f}x"
        )
    only = [
        k
        for k in rrt
        if rrt[k]["status"] in ("ok", "not clean")
        and pso.get(k, {}).get("status") == "planning error"
    ]
    print(f"scenes RRTConnect planned and PSO did not: {len(only)}")
    sys.stdout.flush()
    os._exit(0)  # OMPL's nanobind module reports false "leaks" at interpreter exit


if __name__ == "__main__":
    main()
