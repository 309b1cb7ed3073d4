"""Obstacle avoidance: our PSO via-point search beside OMPL's RRTConnect + path simplification
in joint space, with our whole-arm distance as OMPL's validity checker at the same clearance.

Scenes: every colliding segment of the two demos, plus randomised vx300 scenes (a ball on the
straight joint-space line between two random collision-free configurations). For each, in one
run: planning time, success, and end-effector path length of the resulting joint path. Both
results are re-checked densely with our exact distances.

Each time is the median of REPEATS runs, after one untimed run of the first case on both
sides (the compiled kernels and OMPL's libraries load on their first call). These searches take
0.03-0.2 s, where single runs moved a ratio by tens of per cent.

Run: ``python bench/obstacles.py``
"""

import os
import sys
import time
from functools import partial
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _util import header  # noqa: E402

from planners import PlanningError, fkine, get_robot  # noqa: E402
from planners.avoid import avoid_segment  # noqa: E402
from planners.choices import PlannerSettings  # noqa: E402
from planners.collision import CollisionModel  # noqa: E402
from planners.geometry import Obstacle  # noqa: E402
from planners.plan import plan, validity_of  # noqa: E402
from planners.scenario import Scenario, demo_scenarios, load_scenario  # noqa: E402
from planners.search.ompl import rrtconnect_nodes  # noqa: E402

try:
    import ompl as og
except ImportError:
    og = None


def polyline_length(robot, nodes, per_segment=200):
    pts = [nodes[0]]
    for a, b in zip(nodes[:-1], nodes[1:], strict=True):
        s = np.linspace(0, 1, per_segment)[1:, None]
        pts.extend(a + s * (b - a))
    ee = fkine(robot, np.array(pts))[:, :3, 3]
    return float(np.sum(np.linalg.norm(np.diff(ee, axis=0), axis=1))), np.array(pts)


REPEATS = 5


def timed(fn):
    """(the first run's result, the median wall time [s] of REPEATS runs)."""
    times, first = [], None
    for i in range(REPEATS):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        first = out if i == 0 else first
    return first, float(np.median(times))


def ompl_plan(validity, q_a, q_b, budget=10.0):
    """RRTConnect + simplify with the planner's own validity (planners.search.ompl) -> (nodes,
    time)."""
    t0 = time.perf_counter()
    nodes = rrtconnect_nodes(validity, q_a, q_b, budget=budget)
    return nodes, time.perf_counter() - t0


def cases():
    for path in demo_scenarios():
        sc = load_scenario(path)
        res = plan(sc)
        for k in np.flatnonzero(res.shortest.segment_clearance < sc.planner.clearance):
            q = res.shortest.q_waypoints
            yield f"{sc.name} seg {k + 1}", sc, q[k], q[k + 1], int(k)
    robot = get_robot("vx300")
    rng = np.random.default_rng(7)
    made = 0
    while made < 6:
        qa, qb = rng.uniform(robot.qlim[:, 0] * 0.5, robot.qlim[:, 1] * 0.5, size=(2, 5))
        mid = fkine(robot, 0.5 * (qa + qb))[:3, 3]
        if mid[2] < 0.15:
            continue
        obs = (Obstacle.make("sphere", mid, [0.05], name="obstacle_0"),)
        cm = CollisionModel.make(robot, obs)
        if cm.world(np.stack([qa, qb])).obstacle.min() < 0.03:
            continue
        sc = Scenario(
            f"random{made}",
            robot,
            (),
            obs,
            "joint",
            "stop",
            "given",
            PlannerSettings(clearance=0.01, seed=made),
            "<random>",
        )
        made += 1
        yield f"random {made}", sc, qa, qb, 0


header("obstacle avoidance: PSO via points (ours) vs OMPL RRTConnect + simplify")
print(
    f"{'scene':<18} {'ours [s]':>8} {'len [m]':>8} {'clear':>7} | {'ompl [s]':>8} {'len [m]':>8} {'clear':>7} | time ratio  length ratio"
)
rows = []
warm = True
for label, sc, qa, qb, k in cases():
    robot = sc.robot
    validity = validity_of(sc)
    collision, coarse = validity.world, validity.coarse()

    def ours(sc=sc, validity=validity, coarse=coarse, qa=qa, qb=qb, k=k):
        try:
            return avoid_segment(sc, validity, coarse, qa, qb, k)
        except PlanningError:
            return None

    if warm:  # load the kernels and OMPL once, untimed
        ours()
        if og is not None:
            ompl_plan(validity, qa, qb)
        warm = False
    found, ours_t = timed(ours)
    ours_ok = found is not None
    if ours_ok:
        traj, vias = found
        ours_len, dense = polyline_length(robot, traj.nodes)
        clear = collision.world(dense).obstacle.min()
    else:
        ours_len, clear = np.nan, np.nan
    line = f"{label:<18} {ours_t:8.3f} {ours_len:8.3f} {clear:7.4f} |"
    if og is not None:
        (nodes, _), ompl_t = timed(partial(ompl_plan, validity, qa, qb))
        if nodes is None:
            line += f" {ompl_t:8.3f}   failed         |"
            rows.append((ours_ok, False, ours_t, ompl_t, ours_len, np.nan))
        else:
            ompl_len, dense = polyline_length(robot, nodes)
            ompl_clear = collision.world(dense).obstacle.min()
            line += f" {ompl_t:8.3f} {ompl_len:8.3f} {ompl_clear:7.4f} | {ours_t / ompl_t:9.2f}x {ours_len / ompl_len:11.3f}x"
            rows.append((ours_ok, True, ours_t, ompl_t, ours_len, ompl_len))
    print(line, flush=True)
if rows:
    r = np.array(rows, dtype=float)
    both = (r[:, 0] == 1) & (r[:, 1] == 1)
    print(
        f"\nsuccess: ours {int(r[:, 0].sum())}/{len(r)}, OMPL {int(r[:, 1].sum())}/{len(r)}; where both succeed: "
        f"median time ratio ours/OMPL {np.median(r[both, 2] / r[both, 3]):.2f}x, "
        f"median path length ratio ours/OMPL {np.median(r[both, 4] / r[both, 5]):.3f}x"
    )
sys.stdout.flush()
os._exit(0)  # OMPL's nanobind module reports false "leaks" at interpreter exit
