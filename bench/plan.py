"""Planning time per scene: ``plan()`` on random scenes (planners.generate: five waypoints, 1-2
obstacles, Cartesian and joint modes, stop and continuous vias), 50 per arm by default, with
the breakdown ``PlanResult.timing`` (waypoint IK, shortest path, avoiding search, checks), and
beside it the same scenes planned with ``planner.method = "rrtconnect"`` (OMPL's RRTConnect +
simplify as the via-point search, the same validity and margins). Also the avoiding paths'
length and time ratio (ours / OMPL's) where both planned.

Run: ``python bench/plan.py [--count 50]``. Each scene is planned once after one warm-up scene
(the compiled kernels load from their on-disk cache).
"""

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:] = [str(HERE.parent)] + [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.append(str(HERE))

import numpy as np  # noqa: E402
from _util import header  # noqa: E402

from planners.errors import PlanningError  # noqa: E402
from planners.generate import SuiteOptions, generate_suite  # noqa: E402
from planners.paths import plan  # noqa: E402
from planners.scenario import scenario_from_dict  # noqa: E402

KEYS = ("waypoint_ik", "shortest_path", "avoiding_search", "checks")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=50)
    args = ap.parse_args()
    try:
        import ompl  # noqa: F401

        methods = ("pso", "rrtconnect")
    except ImportError:
        methods = ("pso",)
        print("ompl not installed: the RRTConnect column is skipped")
    header(f"planning time per scene: {args.count} random scenes per arm, 1-2 obstacles")
    for robot in ("puma560", "vx300"):
        tables = []
        for k, obstacles in enumerate((1, 2)):
            opts = SuiteOptions(robot=robot, obstacles=obstacles)
            tables += generate_suite(opts, args.count // 2 + (args.count % 2) * (1 - k), seed=2027 + k)
        warm = scenario_from_dict(tables[0], source="warm-up")
        plan(warm)
        rows = {m: [] for m in methods}
        for table in tables:
            sc = scenario_from_dict(table, source=table["name"])
            for m in methods:
                s = replace(sc, planner=replace(sc.planner, method=m))
                t0 = time.perf_counter()
                try:
                    r = plan(s)
                    rows[m].append(
                        (time.perf_counter() - t0, r.timing, r.avoiding.trajectory.duration,
                         r.avoiding.dense.ee, True)
                    )  # fmt: skip
                except PlanningError:
                    rows[m].append((time.perf_counter() - t0, {}, np.nan, None, False))
        print(f"## {robot} ({len(tables)} scenes)")
        for m in methods:
            t = np.array([r[0] for r in rows[m]])
            ok = np.mean([r[4] for r in rows[m]])
            parts = "  ".join(
                f"{k} {np.median([r[1].get(k, np.nan) for r in rows[m] if r[4]]):.3f}" for k in KEYS
            )
            print(
                f"{m:10s} planned {100 * ok:5.1f} %   total [s] median {np.median(t):.3f}  "
                f"p75 {np.percentile(t, 75):.3f}  p98 {np.percentile(t, 98):.3f}   medians: {parts}"
            )
        if len(methods) == 2:
            a, b = rows["pso"], rows["rrtconnect"]
            both = [i for i in range(len(a)) if a[i][4] and b[i][4]]
            ratio_t = [a[i][0] / b[i][0] for i in both]
            search = [a[i][1]["avoiding_search"] / max(b[i][1]["avoiding_search"], 1e-9) for i in both]

            def length(ee):
                return np.linalg.norm(np.diff(ee, axis=0), axis=1).sum()

            ratio_l = [length(a[i][3]) / length(b[i][3]) for i in both]
            ratio_d = [a[i][2] / b[i][2] for i in both]
            print(
                f"ours / rrtconnect on {len(both)} scenes both planned: total time median "
                f"{np.median(ratio_t):.2f}x, avoiding search median {np.median(search):.2f}x; "
                f"avoiding path length median {np.median(ratio_l):.3f}x, duration median {np.median(ratio_d):.3f}x"
            )
        print()


if __name__ == "__main__":
    main()
