"""One world for planning and physics, judged on scenes nobody tuned: random suites per arm
(planners.generate, seeded), each planned and simulated in MuJoCo by armsim, and judged by the
simulation's own verdict (contacts of every kind, tracking bound, joint range).

For every scene whose avoiding path fails with a PlanningError naming a segment, OMPL's
RRTConnect + simplify gets 5 s on that segment with the same validity (obstacles, floor and
self, with the same margins): where OMPL finds a path, we should have found one too.

Run: ``python bench/safety.py [--count 100] [--workers 2]``
"""

import argparse
import os
import sys
import time
from multiprocessing import Pool
from pathlib import Path

# Run as a script, this file's folder comes first on sys.path and "sim" would be bench/sim.py:
# put the project root first and the bench folder (for _util) last.
HERE = Path(__file__).resolve().parent
sys.path[:] = [str(HERE.parent)] + [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.append(str(HERE))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from _util import header  # noqa: E402

from planners.errors import PlanningError  # noqa: E402
from planners.generate import SuiteOptions, generate_suite  # noqa: E402
from planners.plan import margins_of  # noqa: E402
from planners.scenario import scenario_from_dict  # noqa: E402
from sim.evaluate import evaluate  # noqa: E402


def run_one(table):
    sc = scenario_from_dict(table, source=table["name"])
    row = {"name": table["name"], "robot": table["robot"], "mode": f"{sc.interpolation}/{sc.via}"}
    t0 = time.perf_counter()
    try:
        ev = evaluate(sc)
    except PlanningError as exc:
        row.update(status="planning error", message=str(exc), segment=exc.segment)
        row["endpoints"] = None if exc.endpoints is None else exc.endpoints.tolist()
        row["time"] = time.perf_counter() - t0
        return row
    m = ev.metrics()
    v = m["paths"]["avoiding"]["verdict"]
    row.update(
        status="ok" if v["clean"] else "not clean",
        faults=[f["kind"] for f in v["faults"]],
        messages=[f["message"] for f in v["faults"]],
        shortest_faults=[f["kind"] for f in m["paths"]["shortest"]["verdict"]["faults"]],
        shortest_collides=m["paths"]["shortest"]["min_planned_clearance_m"] < sc.planner.clearance,
        planning=m["timing_s"]["planning"],
        time=time.perf_counter() - t0,
    )
    return row


def ompl_segment(table, endpoints, budget=5.0):
    """Whether RRTConnect finds a path on the segment within budget [s] (same validity)."""
    from planners.search.ompl import rrtconnect_nodes
    from planners.validity import Validity

    sc = scenario_from_dict(table, source=table["name"])
    robot = sc.robot.with_joint_margin(sc.planner.joint_margin)
    validity = Validity.make(robot, sc.obstacles, margins_of(sc))
    nodes = rrtconnect_nodes(validity, *np.asarray(endpoints), budget=budget)
    return nodes is not None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=100, help="scenes per arm")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    header(f"safety: {args.count} random scenes per arm (seed {args.seed}), judged in MuJoCo")
    tables = []
    for robot in ("puma560", "vx300"):
        for obstacles in (1, 2):
            opts = SuiteOptions(robot=robot, obstacles=obstacles)
            tables += generate_suite(opts, args.count // 2, seed=args.seed + obstacles)
    t0 = time.perf_counter()
    with Pool(args.workers) as pool:
        rows = pool.map(run_one, tables, chunksize=1)
    wall = time.perf_counter() - t0
    try:
        import ompl  # noqa: F401

        have_ompl = True
    except ImportError:
        have_ompl = False
    by_name = {t["name"]: t for t in tables}
    for robot in ("puma560", "vx300"):
        rs = [r for r in rows if r["robot"] == robot]
        ok = [r for r in rs if r["status"] == "ok"]
        dirty = [r for r in rs if r["status"] == "not clean"]
        failed = [r for r in rs if r["status"] == "planning error"]
        named = [r for r in failed if r.get("segment") is not None]
        planned = len(ok) + len(dirty)
        print(f"{robot}: {len(rs)} scenes")
        print(
            f"  avoiding path clean in simulation: {len(ok)}/{planned} planned "
            f"({100 * len(ok) / max(planned, 1):.1f} %)"
        )
        print(
            f"  planning errors: {len(failed)} ({len(named)} naming a segment, "
            f"{len(failed) - len(named)} at a waypoint)"
        )
        collide = sum(r["shortest_collides"] for r in ok + dirty)
        print(f"  shortest path collides with an obstacle (plan): {collide}/{planned}")
        sfloor = sum(("robot-floor" in r["shortest_faults"]) for r in ok + dirty)
        sself = sum(("robot-self" in r["shortest_faults"]) for r in ok + dirty)
        print(f"  shortest path touches the floor / itself in simulation: {sfloor} / {sself}")
        for r in dirty:
            print(f"  NOT CLEAN {r['name']} ({r['mode']}): {'; '.join(r['messages'])}")
        for r in failed:
            line = f"  FAILED {r['name']} ({r['mode']}): {r['message'].split(': ', 1)[1][:150]}"
            if have_ompl and r.get("endpoints") is not None:
                found = ompl_segment(by_name[r["name"]], r["endpoints"])
                line += f" | OMPL RRTConnect 5 s: {'FOUND a path' if found else 'no path'}"
            print(line)
        times = np.array([r["planning"] for r in ok + dirty])
        if times.size:
            print(
                f"  planning time: median {np.median(times):.2f} s, p75 "
                f"{np.percentile(times, 75):.2f} s, p98 {np.percentile(times, 98):.2f} s"
            )
    print(f"\nwall time {wall:.0f} s with {args.workers} workers")
    sys.stdout.flush()
    os._exit(0)  # OMPL's nanobind module reports false "leaks" at interpreter exit


if __name__ == "__main__":
    main()
