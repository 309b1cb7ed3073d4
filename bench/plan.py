"""Planning as users meet it: per scene family, warm, against OMPL RRTConnect + simplify; beside a
busy process; in a fresh ``armsim run`` process per scene; and the quintic time law against
the time-optimal one on every Cartesian segment.

Sections (``--sections``, default all):

* ``families``: for each family of ``armsim generate`` (path, clutter, wall, shelf, pose, low)
  and arm, ``--count`` scenes drawn with ``--seed`` (2027: the planner was tuned on seeds 101
  and 777, never on this one), planned warm in this process with ``planner.method = "pso"``
  (ours) and ``"rrtconnect"`` (OMPL's RRTConnect + simplify as the via-point search, the same
  validity and margins). Per family: planned %, avoiding path clean in its own MuJoCo
  simulation %, planning time median and p98 (ours and OMPL's), and the avoiding path's tool
  length, ours / OMPL's, where both planned.
* ``load``: the first 4 scenes of every family (Puma), planned warm alone and then while a
  second process spins on a core (the machine has 2), alternating rounds; the ratio of medians.
* ``cli``: the first 2 scenes of every family (both arms), each in a fresh ``armsim run SCENE
  --no-render --no-plots`` process: its own planning time (metrics.json) against the same
  scene planned warm here, and the process's wall time.
* ``timing``: every Cartesian segment of the shortest paths of the families' scenes: the
  quintic law's duration over the time-optimal law's (TOPP-RA, the same path and limits).

Run: ``python bench/plan.py [--count 10] [--seed 2027] [--sections families,load,cli,timing]``.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:] = [str(HERE.parent)] + [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.append(str(HERE))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from _util import header  # noqa: E402

from planners.errors import ArmsimError  # noqa: E402
from planners.generate import FAMILIES, SuiteOptions, generate_suite, to_toml  # noqa: E402
from planners.plan import plan  # noqa: E402
from planners.scenario import scenario_from_dict  # noqa: E402

ROBOTS = ["puma560", "vx300"]  # the paper's arms; --robots adds others (ur5e, panda, files)


def scenes(family: str, robot: str, count: int, seed: int):
    tables = generate_suite(SuiteOptions(robot=robot, family=family), count, seed=seed)
    return [(t, scenario_from_dict(t, source=t["name"])) for t in tables]


def planned(scenario, method: str):
    """(seconds, PlanResult or None)."""
    s = replace(scenario, planner=replace(scenario.planner, method=method))
    t0 = time.perf_counter()
    try:
        r = plan(s)
    except ArmsimError:
        r = None
    return time.perf_counter() - t0, r


def tool_length(result) -> float:
    return float(np.linalg.norm(np.diff(result.avoiding.dense.ee, axis=0), axis=1).sum())


def clean_in_simulation(scenario, result) -> bool:
    from sim.scene import compile_scene, scene_xml
    from sim.simulate import Simulator
    from sim.verdict import judge

    model = compile_scene(scene_xml(scenario.robot, scenario.obstacles), scenario.robot)
    run = Simulator(model, scenario.robot).run(result.avoiding.trajectory)
    return judge("avoiding", run, result.avoiding.trajectory, scenario.robot).clean


def stats(times) -> str:
    t = np.asarray(times, float)
    return f"{np.median(t):6.3f} {np.percentile(t, 98):6.3f}"


def section_families(count: int, seed: int, methods) -> None:
    print("## families: warm planning, ours against OMPL RRTConnect + simplify")
    print(f"{count} scenes per family and arm, seed {seed}; times [s]: median, p98\n")
    print("| family | arm | planned ours / OMPL | clean in sim (ours) | ours median p98 | "
          "OMPL median p98 | length ours/OMPL median (max) |")
    print("|---|---|---|---|---|---|---|")
    every = {m: [] for m in methods}
    for family in FAMILIES:
        for robot in ROBOTS:
            rows = {m: [] for m in methods}
            clean = []
            for _, sc in scenes(family, robot, count, seed):
                for m in methods:
                    rows[m].append(planned(sc, m))
                r = rows["pso"][-1][1]
                if r is not None:
                    clean.append(clean_in_simulation(sc, r))
            for m in methods:
                every[m] += rows[m]
            ok = {m: sum(r is not None for _, r in rows[m]) for m in methods}
            line = f"| {family} | {robot} | {ok['pso']}/{count}"
            line += f" / {ok['rrtconnect']}/{count}" if "rrtconnect" in methods else ""
            line += f" | {sum(clean)}/{len(clean)} | {stats([t for t, _ in rows['pso']])} |"
            if "rrtconnect" in methods:
                line += f" {stats([t for t, _ in rows['rrtconnect']])} |"
                ratio = [tool_length(a) / tool_length(b)
                         for (_, a), (_, b) in zip(rows["pso"], rows["rrtconnect"], strict=True)
                         if a is not None and b is not None]  # fmt: skip
                line += f" {np.median(ratio):.3f} ({np.max(ratio):.3f}) |"
            print(line, flush=True)
    for m in methods:
        t = [x for x, _ in every[m]]
        ok = np.mean([r is not None for _, r in every[m]])
        print(f"\n{m}: all families: planned {100 * ok:.1f} %, median {np.median(t):.3f} s, "
              f"p98 {np.percentile(t, 98):.3f} s")  # fmt: skip
    print()


def section_load(seed: int) -> None:
    print("## load: warm planning alone and beside one busy process (2 cores)")
    todo = [sc for family in FAMILIES for _, sc in scenes(family, "puma560", 4, seed)]
    alone, busy = [], []
    for _rnd in range(2):
        alone += [planned(sc, "pso")[0] for sc in todo]
        spin = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            time.sleep(0.5)
            busy += [planned(sc, "pso")[0] for sc in todo]
        finally:
            spin.kill()
            spin.wait()
    a, b = np.median(alone), np.median(busy)
    print(f"{len(todo)} scenes x 2 rounds: median alone {a:.3f} s, beside a busy process "
          f"{b:.3f} s: {b / a:.2f}x (p98 {np.percentile(alone, 98):.3f} / "
          f"{np.percentile(busy, 98):.3f} s)\n")  # fmt: skip


def section_cli(seed: int) -> None:
    print("## cli: one fresh `armsim run --no-render --no-plots` process per scene")
    fresh, warm, wall = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for family in FAMILIES:
            for robot in ROBOTS:
                for table, sc in scenes(family, robot, 2, seed):
                    path = Path(tmp) / f"{table['name']}_{family}.toml"
                    path.write_text(to_toml(table))
                    out = Path(tmp) / f"out_{path.stem}"
                    t0 = time.perf_counter()
                    proc = subprocess.run(
                        [sys.executable, "-m", "sim", "run", str(path), "--out", str(out),
                         "--no-render", "--no-plots", "--quiet", "--force"],
                        capture_output=True, text=True,
                    )  # fmt: skip
                    wall.append(time.perf_counter() - t0)
                    if proc.returncode not in (0, 3):
                        continue
                    fresh.append(json.loads((out / "metrics.json").read_text())["timing_s"]["planning"])
                    warm.append(planned(sc, "pso")[0])
    gap = np.array(fresh) - np.array(warm)
    print(f"{len(fresh)} scenes: planning in the fresh process median {np.median(fresh):.3f} s, "
          f"the same scenes warm {np.median(warm):.3f} s: the fresh process spends "
          f"{np.median(gap):.3f} s more (median; p90 {np.percentile(gap, 90):.3f} s); process "
          f"wall time median {np.median(wall):.2f} s\n")  # fmt: skip


def section_timing(count: int, seed: int) -> None:
    from planners.segments import CartesianSegment
    from planners.timing import time_optimal_law

    print("## timing: quintic law / time-optimal law on every Cartesian segment")
    ratios, notes = [], 0
    for family in FAMILIES:
        for robot in ROBOTS:
            for _, sc in scenes(family, robot, count, seed):
                if sc.interpolation != "cartesian":
                    continue
                _, r = planned(sc, "pso")
                if r is None:
                    continue
                for seg in r.shortest.trajectory.segments:
                    if not isinstance(seg, CartesianSegment):
                        notes += 1  # a line that became a joint quintic (noted in metrics)
                        continue
                    path = seg.path
                    law = time_optimal_law(path, sc.robot.limits, knots=path.knots, solver="toppra")
                    ratios.append(seg.duration / law.duration)
    ratios = np.array(ratios)
    print(f"{ratios.size} Cartesian segments ({notes} lines became joint quintics): quintic / "
          f"time-optimal median {np.median(ratios):.3f}x, p98 {np.percentile(ratios, 98):.3f}x, "
          f"worst {ratios.max():.3f}x; over 2x: {int(np.sum(ratios > 2.0))}\n")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--seed", type=int, default=2027)
    ap.add_argument("--sections", default="families,load,cli,timing")
    ap.add_argument("--robots", default="puma560,vx300", help="arms by name or file, comma-separated")
    args = ap.parse_args()
    ROBOTS[:] = args.robots.split(",")
    try:
        import ompl  # noqa: F401

        methods = ("pso", "rrtconnect")
    except ImportError:
        methods = ("pso",)
        print("ompl not installed: the RRTConnect columns are skipped")
    header("planning as users meet it")
    from planners.warmup import warm

    # Every kernel compiled or loaded untimed, so that none compiles inside a timed scene after
    # the kernels changed (one plan alone did not cover them: a run here had the Puma path
    # cell's p98 at 3.6 s, 0.22 s when re-run after warm()); then one plan of ours and one of
    # OMPL's, for the first-call costs outside the kernels.
    warm()
    plan(scenes("clutter", "puma560", 1, 99)[0][1])
    if "rrtconnect" in methods:
        planned(scenes("clutter", "puma560", 1, 99)[0][1], "rrtconnect")
    sections = args.sections.split(",")
    if "families" in sections:
        section_families(args.count, args.seed, methods)
    if "load" in sections:
        section_load(args.seed)
    if "cli" in sections:
        section_cli(args.seed)
    if "timing" in sections:
        section_timing(args.count, args.seed)


if __name__ == "__main__":
    main()
