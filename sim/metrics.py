"""The metrics of a run (``metrics.json``) and the console table in the style of the paper's
Tables 2 and 3. The schema is documented in the README; ``SCHEMA_VERSION`` changes with it."""

from __future__ import annotations

import functools
import hashlib
import json
import math
from typing import Any

import numpy as np

from planners.ik import IKResult
from planners.plan import PATH_NAMES, PlannedPath, PlanResult
from planners.scenario import scenario_table
from planners.trajectory import path_length
from sim.mjcf import SERVO_HZ
from sim.simulate import ROBOT_FLOOR, ROBOT_OBSTACLE, ROBOT_SELF, SimResult
from sim.verdict import Verdict, judge, tracking_bound

SCHEMA_VERSION = 4


def _list(x) -> Any:
    return np.asarray(x, dtype=float).round(12).tolist()


def segment_path_curvature(path: PlannedPath) -> list[float | None]:
    """Per waypoint segment: the worst |Q''(s)| [rad per unit path fraction squared] of its
    Cartesian lines' IK-tracked joint paths (None for joint segments), at the spline's knots."""
    from planners.segments import CartesianSegment

    out, i = [], 0
    for vias in path.via_points:
        group = path.trajectory.segments[i : i + len(vias) + 1]
        i += len(vias) + 1
        values = [
            float(np.abs(seg.path.spline(seg.path.s_grid, 2)).max())
            for seg in group
            if isinstance(seg, CartesianSegment)
        ]
        out.append(max(values) if values else None)
    return out


def path_metrics(
    path: PlannedPath, sim: SimResult, robot, obstacle_names, verdict: Verdict | None = None
) -> dict:
    moving = sim.t <= sim.duration + 1e-12
    err = sim.q_ref - sim.qpos
    peak_v, peak_a = path.trajectory.peaks()
    waypoints = path.q_waypoints
    nodes = path.trajectory.nodes
    return {
        "segment_durations_s": _list(path.segment_durations),
        "total_time_s": float(path.total_time),
        "ee_path_length_m": {
            "planned": float(path.ee_path_length),
            "tracked": path_length(sim.ee[moving]),
        },
        "min_planned_clearance_m": float(path.min_clearance),
        "min_planned_floor_distance_m": path.min_floor_distance,
        "min_planned_self_distance_m": path.min_self_distance,
        "segment_min_clearance_m": _list(path.segment_clearance),
        "segment_max_path_curvature": segment_path_curvature(path),
        "via_points": [_list(v) for v in path.via_points],
        "notes": list(path.trajectory.notes),
        "contacts": {
            "robot_obstacle": sim.contacts.summary(ROBOT_OBSTACLE, obstacle_names),
            "robot_floor": sim.contacts.summary(ROBOT_FLOOR),
            "robot_self": sim.contacts.summary(ROBOT_SELF),
        },
        "tracking_error_rad": {
            "rms": _list(np.sqrt(np.mean(err[moving] ** 2, axis=0))),
            "max": _list(np.abs(err[moving]).max(axis=0)),
            "bound": _list(tracking_bound(robot, sim)),
        },
        "peak_velocity_rad_s": {
            "planned": _list(peak_v),
            "tracked": _list(np.abs(sim.qvel).max(axis=0)),
            "limit": _list(robot.max_velocity),
        },
        "peak_acceleration_rad_s2": {
            "planned": _list(peak_a),
            "tracked": _list(np.abs(sim.qdd).max(axis=0)),
            "mujoco_qacc": _list(np.abs(sim.qacc).max(axis=0)),
            "limit": _list(robot.max_acceleration),
        },
        "angular_displacement_rad": _list(np.diff(waypoints, axis=0)),
        "node_angular_displacement_rad": _list(np.diff(nodes, axis=0)),
        "verdict": (
            verdict or judge(path.name, sim, path.trajectory, robot, obstacle_names)
        ).as_dict(),
    }


def ik_metrics(order, ik: tuple[IKResult, ...], study: list[IKResult] | None) -> list[dict]:
    out = []
    for rank, (i, res) in enumerate(zip(order, ik, strict=True)):
        entry = {
            "waypoint": int(i),
            "q_rad": _list(res.q),
            "success": bool(res.success),
            "position_error_m": float(res.position_error),
            "orientation_error_rad": float(res.orientation_error),
            "pso_iterations": int(res.iterations),
            "refine_iterations": int(res.refine_iterations),
        }
        if study is not None:
            s = study[rank]
            entry["pure_pso"] = {
                "q_rad": _list(s.q),
                "iterations": int(s.iterations),
                "position_error_m": float(s.position_error),
                "orientation_error_rad": float(s.orientation_error),
                "fitness": float(s.fitness),
            }
        out.append(entry)
    return out


def scenario_metrics(result: PlanResult, sims: dict[str, SimResult], study, timing: dict) -> dict:
    sc = result.scenario
    names = [o.name for o in sc.obstacles]
    out = {
        "schema_version": SCHEMA_VERSION,
        "scenario": {
            "name": sc.name,
            "source": sc.source,
            "robot": sc.robot.name,
            "dof": sc.robot.n,
            "joint_names": list(sc.robot.joint_names),
            "interpolation": sc.interpolation,
            "via": sc.via,
            "timing_method": sc.timing,
            "order": list(result.order),
            "clearance_m": sc.planner.clearance,
            "floor_margin_m": sc.planner.floor_margin,
            "self_margin_m": sc.planner.self_margin,
            "seed": sc.planner.seed,
            "waypoints": [_list(w.position) for w in sc.waypoints],
            "obstacles": [
                {
                    "name": o.name,
                    "shape": o.shape,
                    "position": _list(o.position),
                    "size": _list(o.size),
                }
                for o in sc.obstacles
            ],
        },
        "definition": scenario_table(sc),  # the whole scenario: scenario.toml is it, as TOML
        "robot_sha256": file_sha256(sc.robot_spec) if sc.robot_spec else None,
        "versions": versions(sc.planner.method),
        "simulation": {
            "timestep_s": sims["shortest"].timestep,
            "control_rate_hz": 1.0 / sims["shortest"].timestep,
            "servo_natural_frequency_hz": SERVO_HZ,
            "velocity_feedforward": True,
        },
        "ik": ik_metrics(result.order, result.ik, study),
        "paths": {
            name: path_metrics(result.path(name), sims[name], sc.robot, names)
            for name in PATH_NAMES
        },
        "overheads": {
            "path_length_ratio": result.length_overhead,
            "time_ratio": result.time_overhead,
        },
        "timing_s": {**timing, "planning_breakdown": dict(result.timing)},
    }
    out["clean"] = out["paths"]["avoiding"]["verdict"]["clean"]
    return out


@functools.cache
def armsim_version() -> str:
    """armsim's version, and where it runs from a git checkout its commit
    (``0.1.0+g1a2b3c4d5e6f``; ``.dirty<hash>`` with uncommitted changes to ``planners/`` or
    ``sim/``, the hash of that diff): the code a result came from (an editable install keeps
    its version number while its code changes)."""
    import subprocess
    from importlib import metadata
    from pathlib import Path

    try:
        base = metadata.version("armsim")
    except metadata.PackageNotFoundError:
        base = "unknown"
    root = Path(__file__).resolve().parent.parent
    if not (root / ".git").exists():
        return base
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                                capture_output=True, text=True, timeout=10).stdout.strip()  # fmt: skip
        # uncommitted changes to the code itself (not to tests or docs), by their content
        diff = subprocess.run(["git", "-C", str(root), "diff", "HEAD", "--", "planners", "sim"],
                              capture_output=True, timeout=10).stdout  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return base
    if not commit:
        return base
    dirty = f".dirty{hashlib.sha256(diff).hexdigest()[:8]}" if diff else ""
    return f"{base}+g{commit}{dirty}"


@functools.cache
def _versions(method: str) -> tuple[tuple[str, str | None], ...]:
    """What made a run: armsim and the libraries whose numbers it depends on (OMPL when the
    scenario's planner is ``rrtconnect``), Python and the platform; looked up once per
    process (18 ms a run otherwise)."""
    import platform
    from importlib import metadata

    def version(dist: str) -> str | None:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return None

    out = {"armsim": armsim_version()}
    out |= {name: version(dist) for name, dist in (
        ("mujoco", "mujoco"), ("numpy", "numpy"), ("scipy", "scipy"),
        ("numba", "numba"), ("toppra", "toppra"))}  # fmt: skip
    if method == "rrtconnect":
        out["ompl"] = version("ompl")
    out["python"] = platform.python_version()
    out["platform"] = platform.platform()
    out["machine"] = platform.machine()
    return tuple(out.items())


def versions(method: str = "pso") -> dict:
    """:func:`_versions` as a dict (a new one each call: the caller may keep it)."""
    return dict(_versions(method))


def file_sha256(path: str) -> str | None:
    """The SHA-256 of a file's bytes (a robot file's), or None for a built-in robot's name."""
    from pathlib import Path

    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None


def to_json(metrics: dict) -> str:
    """``metrics.json``'s text: strict JSON, every non-finite number written as null (a path
    in a scene without obstacles has no clearance to measure: +inf in memory, null in the file;
    JSON has no Infinity, and Python's would be read by no other parser)."""

    def finite(v):
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, dict):
            return {k: finite(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [finite(x) for x in v]
        return v

    return json.dumps(finite(metrics), indent=2, allow_nan=False) + "\n"


def table(metrics: dict) -> str:
    """The paper's Table 2/3 layout, plus contacts, for one scenario."""
    sc = metrics["scenario"]
    paths = metrics["paths"]
    K = len(paths["shortest"]["segment_durations_s"])
    head = " ".join(f"Path {k + 1:<3}" for k in range(K))
    lines = [
        f"{sc['name']} ({sc['robot']}, {sc['dof']}-DOF, {sc['timing_method']} timing): "
        + ("avoiding path clean in simulation" if metrics["clean"] else "NOT CLEAN in simulation"),
        f"  {'':9} {head}  {'time [s]':>8}  {'distance [cm]':>13}  {'min clear [m]':>13}  contacts (robot-obstacle)",
    ]
    for name in PATH_NAMES:
        p = paths[name]
        segs = " ".join(f"{d:8.4f}" for d in p["segment_durations_s"])
        c = p["contacts"]["robot_obstacle"]
        contact = f"{c['count']}" + (
            f" (first at {c['first_time']:.3f} s: {c['first_link']} / {c['first_obstacle']})"
            if c["count"]
            else ""
        )
        lines.append(
            f"  {name:9} {segs}  {p['total_time_s']:8.4f}  {100 * p['ee_path_length_m']['planned']:13.4f}"
            f"  {p['min_planned_clearance_m']:13.4f}  {contact}"
        )
    for name in PATH_NAMES:
        for note in paths[name]["notes"]:
            lines.append(f"  note ({name}): {note}")
    for name in PATH_NAMES:
        for fault in paths[name]["verdict"]["faults"]:
            lines.append(f"  FAULT ({name}): {fault['message']}")
    o = metrics["overheads"]
    lines.append(
        f"  avoiding / shortest: distance x{o['path_length_ratio']:.3f}, time x{o['time_ratio']:.3f}"
    )
    return "\n".join(lines)
