"""The field's baseline for the avoiding path's via points: OMPL's RRTConnect plus path
simplification in joint space, with the planner's own validity (obstacles, floor and self, with
the scenario's margins, inside the joint range narrowed by the joint margin).

OMPL is an optional dependency (``pip install -e '.[ompl]'``). Its random generator is seeded
once per process (OMPL allows no later re-seeding), so RRTConnect runs are not bit-reproducible
across runs in one process, unlike the PSO's.
"""

from __future__ import annotations

import numpy as np

from planners.collision import CollisionModel, Margins
from planners.errors import PlanningError
from planners.robots import Robot

VALIDITY_RESOLUTION = 0.002  # fraction of the joint space's extent between checked states
TIME_BUDGET = 5.0  # [s] per segment

_SEEDED = False


def _ompl():
    global _SEEDED
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        raise PlanningError(
            "planner.method = 'rrtconnect' needs OMPL: pip install -e '.[ompl]'"
        ) from None
    if not _SEEDED:
        ou.setLogLevel(ou.LOG_ERROR)
        ou.RNG.setSeed(1)
        _SEEDED = True
    return ob, og


def rrtconnect_nodes(
    robot: Robot,
    collision: CollisionModel,
    margins: Margins,
    q_a: np.ndarray,
    q_b: np.ndarray,
    budget: float = TIME_BUDGET,
) -> np.ndarray | None:
    """Joint-space nodes (V + 2, n) from q_a to q_b (simplified RRTConnect path), or None if
    none was found within ``budget`` [s]."""
    ob, og = _ompl()
    n = robot.n
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for j in range(n):
        bounds.setLow(j, float(robot.qlim[j, 0]))
        bounds.setHigh(j, float(robot.qlim[j, 1]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

    def valid(state) -> bool:
        q = np.array([state[j] for j in range(n)])
        return bool(collision.slack(q[None], margins, cutoff=margins.obstacle)[0] >= 0.0)

    ss.setStateValidityChecker(valid)
    ss.getSpaceInformation().setStateValidityCheckingResolution(VALIDITY_RESOLUTION)
    start, goal = space.allocState(), space.allocState()
    for j in range(n):
        start[j], goal[j] = float(q_a[j]), float(q_b[j])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    if not ss.solve(budget) or not ss.haveExactSolutionPath():
        return None
    ss.simplifySolution()
    path = ss.getSolutionPath()
    return np.array([[path.getState(i)[j] for j in range(n)] for i in range(path.getStateCount())])
