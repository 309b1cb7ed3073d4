"""Deliberate faults, one at a time: does the test suite catch them?

Each mutant changes one rule of ``planners/``, ``sim/metrics.py``, ``sim/verdict.py``,
``sim/simulate.py`` or ``sim/app/output.py`` (a wrong number written into metrics.json, a margin
ignored, a timing constant off, a contact put in the wrong class...). The script copies the
project into a temporary folder, applies the mutant there, and runs the test files that cover
that code (stopping at the first failure). A mutant is *killed* when a test fails, *survives*
when all pass. Nothing in the working tree is touched.

Run: ``python bench/mutate.py [--only SUBSTRING]`` (about 10 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# (name, file, original text, mutated text, test files that should catch it)
MUTANTS = [
    # --- the faults of issue 15: wrong numbers written into metrics.json
    (
        "tracked peak velocity = 0",
        "sim/metrics.py",
        '"tracked": _list(np.abs(sim.qvel).max(axis=0)),',
        '"tracked": _list(0 * sim.qvel[0]),',
        ["tests/test_metrics.py"],
    ),
    (
        "tracked peak acceleration = 0",
        "sim/metrics.py",
        '"tracked": _list(np.abs(sim.qdd).max(axis=0)),',
        '"tracked": _list(0 * sim.qdd[0]),',
        ["tests/test_metrics.py"],
    ),
    (
        "tracking RMS = 0",
        "sim/metrics.py",
        '"rms": _list(np.sqrt(np.mean(err[moving] ** 2, axis=0))),',
        '"rms": _list(0 * err[0]),',
        ["tests/test_metrics.py"],
    ),
    (
        "floor summary from the self contacts",
        "sim/metrics.py",
        '"robot_floor": sim.contacts.summary(ROBOT_FLOOR),',
        '"robot_floor": sim.contacts.summary(ROBOT_SELF),',
        ["tests/test_metrics.py"],
    ),
    (
        "angular displacement = 0",
        "sim/metrics.py",
        '"angular_displacement_rad": _list(np.diff(waypoints, axis=0)),',
        '"angular_displacement_rad": _list(0 * np.diff(waypoints, axis=0)),',
        ["tests/test_metrics.py"],
    ),
    # --- their like in the other fields
    (
        "node angular displacement = 0",
        "sim/metrics.py",
        '"node_angular_displacement_rad": _list(np.diff(nodes, axis=0)),',
        '"node_angular_displacement_rad": _list(0 * np.diff(nodes, axis=0)),',
        ["tests/test_metrics.py"],
    ),
    (
        "tracking max = rms",
        "sim/metrics.py",
        '"max": _list(np.abs(err[moving]).max(axis=0)),',
        '"max": _list(np.sqrt(np.mean(err[moving] ** 2, axis=0))),',
        ["tests/test_metrics.py"],
    ),
    (
        "tracked length over the settling too",
        "sim/metrics.py",
        '"tracked": path_length(sim.ee[moving]),',
        '"tracked": path_length(sim.ee),',
        ["tests/test_metrics.py"],
    ),
    (
        "planned peak velocity from the tracked",
        "sim/metrics.py",
        '"planned": _list(peak_v),',
        '"planned": _list(np.abs(sim.qvel).max(axis=0)),',
        ["tests/test_metrics.py"],
    ),
    (
        "self summary from the floor contacts",
        "sim/metrics.py",
        '"robot_self": sim.contacts.summary(ROBOT_SELF),',
        '"robot_self": sim.contacts.summary(ROBOT_FLOOR),',
        ["tests/test_metrics.py"],
    ),
    (
        "floor clearance not reported",
        "sim/metrics.py",
        '"min_planned_floor_distance_m": path.min_floor_distance,',
        '"min_planned_floor_distance_m": path.min_clearance,',
        ["tests/test_metrics.py"],
    ),
    (
        "clean flag from the shortest path",
        "sim/metrics.py",
        'out["clean"] = out["paths"]["avoiding"]["verdict"]["clean"]',
        'out["clean"] = out["paths"]["shortest"]["verdict"]["clean"]',
        ["tests/test_metrics.py", "tests/test_golden.py", "tests/test_safety.py"],
    ),
    # --- the verdict
    (
        "verdict ignores floor contacts",
        "sim/verdict.py",
        "        [ROBOT_FLOOR, ROBOT_SELF]\n",
        "        [ROBOT_SELF]\n",
        ["tests/test_metrics.py", "tests/test_safety.py"],
    ),
    (
        "tracking bound 10x",
        "sim/verdict.py",
        "return 2.0 * (own + coupled)",
        "return 20.0 * (own + coupled)",
        ["tests/test_metrics.py"],
    ),
    (
        "joint range not judged",
        "sim/verdict.py",
        "if np.any(past > 0):",
        "if False:",
        ["tests/test_metrics.py"],
    ),
    # --- the simulator
    (
        "floor contacts classed as self",
        "sim/simulate.py",
        "kind[(robot_a & fb) | (robot_b & fa)] = ROBOT_FLOOR",
        "kind[(robot_a & fb) | (robot_b & fa)] = ROBOT_SELF",
        ["tests/test_simulate.py", "tests/test_metrics.py"],
    ),
    (
        "no velocity feed-forward",
        "sim/simulate.py",
        "ctrl = q_ref + (self.kv / self.kp) * qd_ref if feedforward else q_ref.copy()",
        "ctrl = q_ref.copy()",
        ["tests/test_simulate.py"],
    ),
    (
        "realised acceleration = MuJoCo's qacc",
        "sim/simulate.py",
        "qdd[:-1] = np.diff(qvel, axis=0) / dt",
        "qdd[:-1] = qacc[:-1]",
        ["tests/test_metrics.py", "tests/test_simulate.py"],
    ),
    (
        "IK position error written 0.5 m high",
        "sim/metrics.py",
        '"position_error_m": float(res.position_error),',
        '"position_error_m": float(res.position_error) + 0.5,',
        ["tests/test_metrics.py"],
    ),
    (
        "self contacts written as none",
        "sim/metrics.py",
        '"robot_self": sim.contacts.summary(ROBOT_SELF),',
        '"robot_self": {**sim.contacts.summary(ROBOT_SELF), "count": 0},',
        ["tests/test_metrics.py"],
    ),
    (
        "sphere distance with the radius 0.1 % small",
        "planners/kernels/distance.py",
        "        return point_segment(cx, cy, cz, ax, ay, az, bx, by, bz) - radius - s0",
        "        return point_segment(cx, cy, cz, ax, ay, az, bx, by, bz) - radius - 0.999 * s0",
        ["tests/test_sim_distances.py"],
    ),
    # --- the job
    (
        "npz planned q is the tracked q",
        "sim/app/output.py",
        "        q=traj.q,",
        "        q=sim.qpos[: len(traj.q)],",
        ["tests/test_metrics.py", "tests/test_cli.py"],
    ),
    # --- planners
    (
        "quintic velocity constant 5 % off",
        "planners/quintic.py",
        "V_PEAK = 15.0 / 8.0",
        "V_PEAK = 1.05 * 15.0 / 8.0",
        ["tests/test_trajectory.py", "tests/test_golden.py"],
    ),
    (
        "floor margin ignored",
        "planners/collision.py",
        "np.minimum(self.obstacle - margins.obstacle, self.floor - margins.floor),",
        "np.minimum(self.obstacle - margins.obstacle, self.floor + 1.0),",
        ["tests/test_safety.py", "tests/test_golden.py"],
    ),
    (
        "self margin ignored",
        "planners/collision.py",
        "            self.self - margins.self,",
        "            self.self + 1.0,",
        ["tests/test_collision.py", "tests/test_safety.py", "tests/test_golden.py"],
    ),
    (
        "floor plane 5 cm low",
        "planners/kernels/world.py",
        "v = min(p0[f, 2], p1[f, 2]) - radii[f] - world.floor_height",
        "v = min(p0[f, 2], p1[f, 2]) - radii[f] - world.floor_height + 0.05",
        ["tests/test_sim_distances.py"],
    ),
    (
        "self radii forgotten",
        "planners/kernels/world.py",
        "r01 = radii[i0] + radii[i1]",
        "r01 = radii[i0]",
        ["tests/test_sim_distances.py"],
    ),
    (
        "no joint margin",
        "planners/plan.py",
        "scenario.robot.with_joint_margin(scenario.planner.joint_margin)",
        "scenario.robot.with_joint_margin(0.0)",
        ["tests/test_safety.py", "tests/test_golden.py"],
    ),
    (
        "continuous overshoot not checked",
        "planners/trajectory.py",
        "if joint_limits is not None and np.any(V[k : k + 2] != 0.0):",
        "if False:",
        ["tests/test_safety.py"],
    ),
    (
        "reach bound 3x",
        "planners/kinematics.py",
        "return float(links + np.linalg.norm(robot.tool[:3, 3]))",
        "return 3 * float(links + np.linalg.norm(robot.tool[:3, 3]))",
        ["tests/test_cli.py", "tests/test_plan.py"],
    ),
    (
        "PSO inertia never falls",
        "planners/pso.py",
        "w_min: float = 0.4",
        "w_min: float = 0.9",
        ["tests/test_pso.py", "tests/test_golden.py"],
    ),
    (
        "IK success tolerance 1e-3",
        "planners/ik.py",
        "    tol_position: float = 1e-6\n    tol_orientation: float = 1e-6\n\n    def with_",
        "    tol_position: float = 1e-3\n    tol_orientation: float = 1e-6\n\n    def with_",
        ["tests/test_ik.py"],
    ),
]


def run_mutant(name, rel, old, new, tests) -> tuple[str, float, str]:
    with tempfile.TemporaryDirectory(prefix="armsim-mutant-") as tmp:
        tmp = Path(tmp)
        for part in ("planners", "sim", "tests", "assets", "pyproject.toml", "README.md"):
            src = ROOT / part
            (shutil.copytree if src.is_dir() else shutil.copy)(src, tmp / part)
        path = tmp / rel
        if not path.is_file():
            return "stale", 0.0, f"{rel} does not exist"
        text = path.read_text()
        if text.count(old) != 1:
            return "stale", 0.0, f"the original text occurs {text.count(old)} times in {rel}"
        path.write_text(text.replace(old, new))
        env = dict(os.environ, PYTHONPATH=str(tmp), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        t0 = time.perf_counter()
        res = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
            cwd=tmp,
            env=env,
            capture_output=True,
            text=True,
        )
        took = time.perf_counter() - t0
        if res.returncode == 0:
            return "SURVIVED", took, ""
        failed = [ln for ln in res.stdout.splitlines() if ln.startswith("FAILED")]
        return "killed", took, (failed[0][7:90] if failed else res.stdout.strip()[-80:])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="", help="run the mutants whose name contains this")
    args = ap.parse_args()
    print("# deliberate faults: one mutant at a time against the tests that cover it\n")
    t_all = time.perf_counter()
    results = []
    for name, rel, old, new, tests in MUTANTS:
        if args.only not in name:
            continue
        status, took, why = run_mutant(name, rel, old, new, tests)
        results.append(status)
        print(f"{status:9} {took:6.1f} s  {name:42} {rel:24} {why}", flush=True)
    killed = results.count("killed")
    print(
        f"\n{killed}/{len(results)} killed, {results.count('SURVIVED')} survived, "
        f"{results.count('stale')} stale, in {time.perf_counter() - t_all:.0f} s"
    )


if __name__ == "__main__":
    main()
