"""The paper's shortest path: IK at every waypoint (warm-started along the sequence, other
branches where that one is not free), then straight Cartesian lines (IK per point) or joint
quintics between the solutions, timed from the joint limits. It ignores obstacles by
definition (the paper's contrast), so it may collide; where it does, the avoiding path
(:mod:`planners.avoid`) replaces the segments it blocks.

Waypoints and segments are numbered from 1 in every message (waypoint 1 is the scenario's
first ``[[waypoints]]`` table; segment k runs from waypoint k to k + 1).
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np

from planners.errors import PlanningError, TrajectoryError
from planners.ik import IKResult, solve_ik, solve_ik_batch, weights_for
from planners.kinematics import fkine, reach
from planners.scenario import Scenario
from planners.trajectory import Trajectory, cartesian_trajectory, joint_trajectory
from planners.validity import DENSE_DT, Validity

WAYPOINT_BRANCHES = 32  # IK solutions drawn at once when the warm-started one is not free


def visiting_order(scenario: Scenario) -> tuple[int, ...]:
    """``given``: 0..K; ``shortest``: first and last fixed, the middle permuted to minimise the
    straight-line distance (exhaustive, at most 8 middle waypoints)."""
    K = len(scenario.waypoints)
    if scenario.order == "given" or K <= 3:
        return tuple(range(K))
    P = np.stack([w.position for w in scenario.waypoints])
    best, best_len = None, np.inf
    for middle in itertools.permutations(range(1, K - 1)):
        order = (0, *middle, K - 1)
        length = np.linalg.norm(np.diff(P[list(order)], axis=0), axis=1).sum()
        if length < best_len - 1e-12:
            best, best_len = order, length
    return best


def _finite(x: float) -> str:
    return f"{x:.3g}" if np.isfinite(x) else "not finite"


def reach_problem(robot, position: np.ndarray) -> str | None:
    """Why no configuration of ``robot`` reaches ``position`` (3,) [m], or None: the one reach
    diagnosis of ``armsim run`` and ``armsim ik``."""
    R = reach(robot)
    offset = np.asarray(position, float) - robot.base[:3, 3]
    scale = float(np.abs(offset).max())
    dist = scale * float(np.linalg.norm(offset / scale)) if scale > 0 else 0.0  # no overflow
    if dist <= R + 1e-6:  # IK's position tolerance: a point on the reach's rim, rounded out
        return None
    return f"{dist:.4g} m from its base, and no configuration reaches beyond {R:.4g} m"


def check_reach(scenario: Scenario) -> None:
    """Reject waypoints no configuration can reach, before any IK."""
    robot = scenario.robot
    for i, wp in enumerate(scenario.waypoints):
        problem = reach_problem(robot, wp.position)
        if problem is not None:
            raise PlanningError(
                f"{scenario.source}: waypoint {i + 1} at {wp.position.tolist()} is out of reach "
                f"for {robot.name}: {problem}"
            )


def _spins(robot) -> np.ndarray:
    """(n,) bool: the joints whose range holds two turns or more (1.9 turns: see below)."""
    return (np.ptp(robot.qlim, axis=1) >= 3.8 * np.pi) & ~np.asarray(robot.prismatic, bool)


def nearest_turn(robot, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """``q`` (..., n) with each joint whose range holds two turns or more moved by whole turns
    (2 pi: the same pose, so the same collision geometry) to the value nearest ``q_ref`` (n,)
    inside its range: an arm whose joints turn twice (a UR's +-2 pi) otherwise goes the long
    way round (5-11 rad steps between a UR5e's waypoints; 33 of 54 scenes found no path)."""
    q = np.asarray(q, dtype=float)
    k = np.arange(-2, 3) * 2.0 * np.pi  # (5,) whole turns
    cand = q[..., None] + k  # (..., n, 5)
    lo, hi = robot.qlim[:, 0, None], robot.qlim[:, 1, None]
    # Joints that turn twice or more (a UR's +-2 pi): there every pose has values a turn apart
    # well inside the range. Where the range holds less than two turns (the Puma's 532 deg
    # wrist), the nearer value can sit by a range end and leave the via search no room
    # (measured: one of 10 Puma shelf scenes found no path with it, all 10 without).
    # (1.9 turns: the planner's arm is narrowed by its joint margin, 2 x 0.01 rad off 4 pi.)
    spins = _spins(robot)
    ok = (cand >= lo) & (cand <= hi) & ((k == 0) | spins[:, None])
    ok |= k == 0  # q itself always stays a candidate
    dist = np.where(ok, np.abs(cand - np.asarray(q_ref, float)[:, None]), np.inf)
    return np.take_along_axis(cand, np.argmin(dist, axis=-1)[..., None], axis=-1)[..., 0]


def _turned(robot, res: IKResult, q_prev: np.ndarray) -> IKResult:
    if not _spins(robot).any():  # no joint turns twice: nothing to move (the Puma, the ViperX)
        return res
    q = nearest_turn(robot, res.q, q_prev)
    return res if np.array_equal(q, res.q) else replace(res, q=q)


def solve_waypoints(scenario: Scenario, order, validity: Validity) -> tuple[IKResult, ...]:
    """IK at every waypoint in visiting order, each valid by ``validity``, each joint moved by
    whole turns to the value nearest the previous waypoint's (:func:`nearest_turn`).

    First from the previous waypoint's solution (the branch the path is on); if that one is
    not free, WAYPOINT_BRANCHES solutions from random starts in one vectorised call (other IK
    branches, and for a redundant target, e.g. a position-only one, other points of its
    solution set), of which the free one closest to the previous solution is taken."""
    robot = scenario.robot
    seed = scenario.planner.seed
    results = []
    q_prev = robot.home
    for i in order:
        wp = scenario.waypoints[i]
        weights = weights_for(robot, wp.rpy is not None)
        res = solve_ik(robot, wp.pose, q0=q_prev, weights=weights, seed=seed * 1000 + 17 * i)
        res = _turned(robot, res, q_prev)
        slack = float(validity.slack(res.q[None])[0]) if res.success else -np.inf
        if slack < 0.0:
            batch = solve_ik_batch(
                robot, np.broadcast_to(wp.pose, (WAYPOINT_BRANCHES, 4, 4)), weights=weights,
                seed=np.random.default_rng([seed, 17, i]),
            )  # fmt: skip
            solved = [_turned(robot, r, q_prev) for r in batch if r.success]
            if solved:
                q = np.stack([r.q for r in solved])
                slacks = validity.slack(q)
                distance = np.linalg.norm(q - q_prev, axis=1)
                k = int(np.argmin(np.where(slacks >= 0.0, distance, np.inf)))
                if slacks[k] < 0.0:
                    k = int(np.argmax(slacks))
                if not res.success or slacks[k] > slack:
                    res, slack = solved[k], float(slacks[k])
        where = f"{scenario.source}: waypoint {i + 1} at {wp.position.tolist()}"
        if not res.success:
            raise PlanningError(
                f"{where} is unreachable for {robot.name}: best IK error "
                f"{_finite(res.position_error)} m, {_finite(res.orientation_error)} rad"
            )
        if slack < 0.0:
            raise PlanningError(
                f"{where} is in collision: the best IK solution found has "
                f"{validity.describe(res.q)}"
            )
        results.append(res)
        q_prev = res.q
    return tuple(results)


def shortest_trajectory(scenario: Scenario, order, q_wp: np.ndarray,
                        validity: Validity) -> Trajectory:  # fmt: skip
    """The shortest path through the waypoints' IK solutions q_wp (K+1, n), in visiting order:
    straight Cartesian lines (each line whose tracked end would not be valid, or which cannot
    be tracked, becomes a joint quintic, noted) or joint quintics."""
    robot = scenario.robot

    def end_check(q: np.ndarray) -> str | None:
        """The avoiding path starts and ends its segments at these: they must be free."""
        return None if validity.valid(q[None])[0] else f"has {validity.describe(q)}"

    if scenario.interpolation == "joint":
        return joint_trajectory(q_wp, robot.limits, via=scenario.via, dt=DENSE_DT,
                                joint_limits=robot.qlim, timing=scenario.timing)  # fmt: skip
    wps = [scenario.waypoints[i] for i in order]
    full = all(w.rpy is not None for w in wps)
    weights = weights_for(robot, full)
    poses = [w.pose if full else fkine(robot, q) for w, q in zip(wps[1:], q_wp[1:], strict=True)]
    try:
        return cartesian_trajectory(robot, q_wp[0], poses, robot.limits, weights=weights,
                                    dt=DENSE_DT, fallback_q=q_wp[1:], end_check=end_check,
                                    timing=scenario.timing)  # fmt: skip
    except TrajectoryError as exc:
        raise PlanningError(f"{scenario.source}: shortest (Cartesian) path: {exc}") from None
