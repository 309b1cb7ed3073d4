"""The avoiding path: the shortest path with every blocked segment replaced by a detour.

A segment is blocked when a dense sample of it comes closer than a margin to anything (the
clearance to an obstacle, the floor margin, the self margin) or leaves the joint range. Its
detour goes through joint-space via points found by the scenario's method
(:mod:`planners.search`). With ``continuous`` vias, a detour meets the kept segments without a
velocity jump: the whole path is re-timed over every node; if that is not free, each kept
segment becomes a rest-to-rest quintic (re-planned too where that is not free).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planners.scenario import Scenario
from planners.search import SegmentSearch, method
from planners.trajectory import Trajectory, concatenate, joint_trajectory, unsampled
from planners.validity import DENSE_DT, Validity


def avoid_segment(scenario: Scenario, validity: Validity, coarse: Validity, q_a: np.ndarray,
                  q_b: np.ndarray, k: int) -> tuple[Trajectory, np.ndarray]:  # fmt: skip
    """A free detour for segment k (0-based) from q_a to q_b (n,) [rad] by the scenario's
    planner method -> (trajectory, via points (V, n)). ``coarse`` is ``validity`` with fewer
    golden-section iterations (for fitness functions). Raises PlanningError naming the segment
    when none is found."""
    problem = SegmentSearch(scenario, validity, coarse, np.asarray(q_a), np.asarray(q_b), k)
    return method(scenario.planner.method).search(problem)


def avoiding_trajectory(scenario: Scenario, validity: Validity, coarse: Validity,
                        shortest: Trajectory, blocked: np.ndarray):  # fmt: skip
    """The avoiding trajectory from the shortest one (whose nodes are the waypoints' solutions)
    and its blocked segments (K,) bool -> (trajectory, via points per segment [(V_k, n)]);
    where none is blocked, ``shortest`` itself (joined anew it would be the same samples)."""
    robot = scenario.robot
    q_wp = shortest.nodes
    K = len(q_wp) - 1
    if not np.any(blocked):
        return shortest, [np.empty((0, robot.n)) for _ in range(K)]  # the shortest path itself
    # The kept segments as they are, unsampled: concatenate() samples the whole path once.
    pieces = [
        unsampled([shortest.segments[k]], q_wp[k : k + 2], DENSE_DT, shortest.kind, "stop")
        if not blocked[k]
        else None
        for k in range(K)
    ]
    found = {
        k: avoid_segment(scenario, validity, coarse, q_wp[k], q_wp[k + 1], k)
        for k in range(K)
        if blocked[k]
    }
    vias = [found[k][1] if k in found else np.empty((0, robot.n)) for k in range(K)]
    if any(blocked) and shortest.via == "continuous":
        # Kept continuous segments move through their waypoints; a detour rests at its ends.
        # Joined as they are, the velocity would jump at every junction: the whole path is
        # re-timed with continuous via velocities over every node, or else the kept segments
        # rest at their ends.
        nodes = np.vstack(
            [q_wp[:1]] + [np.vstack([vias[k], q_wp[k + 1 : k + 2]]) for k in range(K)]
        )
        whole = joint_trajectory(nodes, robot.limits, via="continuous", dt=DENSE_DT,
                                 joint_limits=robot.qlim, timing=scenario.timing)  # fmt: skip
        if validity.free(whole).free:
            return whole, vias
        for k in range(K):
            if blocked[k]:
                continue
            stop = joint_trajectory(q_wp[k : k + 2], robot.limits, dt=DENSE_DT,
                                    joint_limits=robot.qlim, timing=scenario.timing)  # fmt: skip
            if validity.free(stop).free:
                note = f"segment {k + 1}: a rest-to-rest quintic, so that it meets the detours at rest"
                pieces[k] = unsampled([replace(stop.segments[0], note=note)], q_wp[k : k + 2],
                                      DENSE_DT)  # fmt: skip
            else:
                found[k] = avoid_segment(scenario, validity, coarse, q_wp[k], q_wp[k + 1], k)
                vias[k] = found[k][1]
    pieces = [found[k][0] if k in found else pieces[k] for k in range(K)]
    return concatenate(pieces, via=scenario.via), vias
