"""Trajectory timing against the time-optimal parametrisation (toppra) of the same path, under
the same joint velocity and acceleration limits; and our sampling speed.

``stop``: each segment is a straight joint-space line from rest to rest; toppra times the same
line. ``continuous``: toppra re-times our own continuous trajectory's geometric path (sampled
densely, parametrised by joint-space arc length), also from rest to rest.

Run: ``python bench/trajectory.py``
"""

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _util import best_of, header  # noqa: E402

from planners import get_robot  # noqa: E402
from planners.limits import Limits  # noqa: E402
from planners.trajectory import joint_trajectory  # noqa: E402

header("trajectory durations vs toppra (time-optimal under the same limits)")
robot = get_robot("puma560")
vmax, amax = robot.max_velocity, robot.max_acceleration
limits = Limits(vmax, amax)
rng = np.random.default_rng(0)
cases = []
for _ in range(10):
    start = rng.uniform(robot.qlim[:, 0] * 0.6, robot.qlim[:, 1] * 0.6)
    steps = rng.normal(0, 0.5, size=(4, 6)).cumsum(axis=0)
    cases.append(np.clip(np.vstack([start, start + steps]), robot.qlim[:, 0], robot.qlim[:, 1]))

try:
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
except ImportError:
    ta = None
    print("toppra not installed (pip install -e '.[bench]'): durations only")


def toppra_duration(path_q: np.ndarray) -> float:
    """Time-optimal duration along the polyline/curve through path_q (M, n), rest to rest."""
    ds = np.linalg.norm(np.diff(path_q, axis=0), axis=1)
    keep = np.concatenate([[True], ds > 1e-12])
    path_q = path_q[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path_q, axis=0), axis=1))])
    path = ta.SplineInterpolator(s / s[-1], path_q)
    vel = constraint.JointVelocityConstraint(np.stack([-vmax, vmax], axis=1))
    acc = constraint.JointAccelerationConstraint(np.stack([-amax, amax], axis=1))
    inst = algo.TOPPRA(
        [vel, acc], path, gridpoints=np.linspace(0, 1, 401), parametrizer="ParametrizeConstAccel"
    )
    traj = inst.compute_trajectory(0, 0)
    return float(traj.duration)


print(
    f"{'case':>4} {'stop [s]':>9} {'toppra':>8} {'ratio':>6} | {'continuous':>10} {'toppra':>8} {'ratio':>6} | cont/stop"
)
ratios_stop, ratios_cont, gains = [], [], []
for k, W in enumerate(cases):
    stop = joint_trajectory(W, limits, via="stop")
    cont = joint_trajectory(W, limits, via="continuous")
    row = f"{k:4d} {stop.duration:9.3f}"
    if ta is not None:
        t_stop = sum(toppra_duration(np.linspace(W[i], W[i + 1], 3)) for i in range(len(W) - 1))
        t_cont = toppra_duration(cont.q)
        ratios_stop.append(stop.duration / t_stop)
        ratios_cont.append(cont.duration / t_cont)
        row += f" {t_stop:8.3f} {stop.duration / t_stop:6.3f} | {cont.duration:10.3f} {t_cont:8.3f} {cont.duration / t_cont:6.3f}"
    else:
        row += f" | {cont.duration:10.3f}"
    gains.append(cont.duration / stop.duration)
    print(row + f" | {cont.duration / stop.duration:6.3f}")
if ratios_stop:
    print(
        f"\nmean ours/toppra: stop {np.mean(ratios_stop):.3f}, continuous {np.mean(ratios_cont):.3f}; "
        f"continuous/stop {np.mean(gains):.3f}"
    )
    print(
        "(acceleration-limited moves: a rest-to-rest quintic needs sqrt(10/sqrt(3) dq/a), the "
        "bang-bang optimum 2 sqrt(dq/a), ratio 1.201; velocity-limited: 15/8 dq/v vs dq/v + v/a. "
        "The price of a smooth, jerk-bounded profile.)"
    )

traj = joint_trajectory(cases[0], limits, via="continuous")
t = np.linspace(0, traj.duration, 100_000)
dt_at = best_of(lambda: traj.at(t), repeat=5)
print(
    f"\nsampling: Trajectory.at on 100,000 times: {1e3 * dt_at:.1f} ms -> {len(t) / dt_at / 1e6:.1f} M points/s"
)
t0 = time.perf_counter()
for _ in range(10):
    joint_trajectory(cases[0], limits, via="continuous")
print(
    f"building a 4-segment continuous trajectory (exact peaks, bisection): {1e3 * (time.perf_counter() - t0) / 10:.1f} ms"
)


# ---------------------------------------------------------------------------------------------
# Cartesian lines on the demos and on random scenes: each segment against toppra's
# time-optimal duration on the same joint path (the segment's own IK grid, spline-interpolated)
# and the same limits, for both timing methods.
from dataclasses import replace as _replace  # noqa: E402

from planners.generate import SuiteOptions, generate_suite  # noqa: E402
from planners.plan import validity_of  # noqa: E402
from planners.scenario import demo_scenarios, load_scenario, scenario_from_dict  # noqa: E402
from planners.segments import CartesianSegment  # noqa: E402
from planners.shortest import shortest_trajectory, solve_waypoints, visiting_order  # noqa: E402
from planners.validity import Validity  # noqa: E402


def reference_duration(seg, vmax, amax):
    """toppra on the same path (1,001 uniform grid points, as toppra is commonly used) ->
    (its duration, its worst limit ratio on a dense check: > 1 where it breaks a limit between
    its grid points, which it only enforces at them)."""
    path = ta.SplineInterpolator(seg.path.s_grid, seg.path.q_grid)
    inst = algo.TOPPRA(
        [
            constraint.JointVelocityConstraint(np.stack([-vmax, vmax], 1)),
            constraint.JointAccelerationConstraint(np.stack([-amax, amax], 1)),
        ],
        path,
        gridpoints=np.linspace(0, 1, 1001),
        parametrizer="ParametrizeConstAccel",
    )
    traj = inst.compute_trajectory(0, 0)
    t = np.linspace(0, traj.duration, 40001)
    over = max(
        float((np.abs(traj(t, 1)) / vmax).max()), float(np.sqrt((np.abs(traj(t, 2)) / amax).max()))
    )
    return float(traj.duration), over


if ta is not None:
    count = int(os.environ.get("CARTESIAN_SCENES", "50"))
    print(
        f"\n# Cartesian segments / toppra time-optimal on the same path: demos + {count} random scenes per arm"
    )
    scenes = [load_scenario(p) for p in demo_scenarios()]
    for robot_name in ("puma560", "vx300"):
        opts = SuiteOptions(robot=robot_name, interpolations=("cartesian",), obstacles=0)
        scenes += [
            scenario_from_dict(t, source=t["name"]) for t in generate_suite(opts, count, seed=21)
        ]
    results = {("quintic", r): [] for r in ("puma560", "vx300")} | {
        ("time_optimal", r): [] for r in ("puma560", "vx300")
    }
    build = {"quintic": [], "time_optimal": []}
    for sc in scenes:
        sc = _replace(sc, robot=sc.robot.with_joint_margin(sc.planner.joint_margin))
        order = visiting_order(sc)
        validity = validity_of(sc)
        try:
            q_wp = np.stack([r.q for r in solve_waypoints(sc, order, validity)])
        except Exception as exc:  # noqa: BLE001  (a waypoint the planner rejects: not a timing case)
            print(f"  skipped {sc.name}: {str(exc)[:80]}")
            continue
        for method in ("quintic", "time_optimal"):
            t0 = time.perf_counter()
            tr = shortest_trajectory(
                _replace(sc, timing=method), order, q_wp, Validity.make(sc.robot)
            )
            build[method].append(time.perf_counter() - t0)
            for seg in tr.segments:
                if isinstance(seg, CartesianSegment):
                    ref, over = reference_duration(
                        seg, sc.robot.max_velocity, sc.robot.max_acceleration
                    )
                    # Against toppra as it comes, and against toppra slowed just enough to keep
                    # the limits on the same dense check (a uniform stretch by its overshoot).
                    results[(method, sc.robot.name)].append(
                        (seg.duration / ref, seg.duration / (ref * max(1.0, over)), over)
                    )
    for (method, robot_name), rows in results.items():
        rows = np.array(rows)
        r, fair, over = rows[:, 0], rows[:, 1], rows[:, 2]
        print(
            f"  {method:12} {robot_name:8} segments {r.size:4d}: duration / toppra median {np.median(r):.3f}, "
            f"p90 {np.percentile(r, 90):.3f}, worst {r.max():.3f}, over 2x: {(r > 2).sum()} | "
            f"/ toppra kept within the limits: median {np.median(fair):.3f}, worst {fair.max():.3f}, "
            f"over 2x: {(fair > 2).sum()} (toppra itself breaks a limit on {(over > 1 + 1e-6).sum()} "
            f"segments, by up to {100 * (over.max() ** 2 - 1):.0f} % in acceleration)"
        )
    for method, t in build.items():
        print(f"  build time per trajectory ({method}): median {1e3 * np.median(t):.0f} ms")
