"""``rrtconnect``: OMPL's RRTConnect plus path simplification in joint space, the field's
baseline, with the planner's own validity (:class:`planners.validity.Validity`: obstacles,
floor and self with the scenario's margins, inside the joint range narrowed by the joint
margin).

OMPL is an optional dependency (``pip install -e '.[ompl]'``). Its random generator is seeded
once per process (OMPL allows no later re-seeding), so RRTConnect runs are not bit-reproducible
across runs in one process, unlike the other methods.
"""

from __future__ import annotations

import importlib.util

import numpy as np

from planners.errors import PlanningError
from planners.search.base import SEARCH_MARGIN, SegmentSearch, register
from planners.validity import Validity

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


def rrtconnect_nodes(validity: Validity, q_a: np.ndarray, q_b: np.ndarray,
                     budget: float = TIME_BUDGET) -> np.ndarray | None:  # fmt: skip
    """Joint-space nodes (V + 2, n) from q_a to q_b (simplified RRTConnect path) valid by
    ``validity``, or None if none was found within ``budget`` [s]."""
    ob, og = _ompl()
    robot = validity.robot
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
        return bool(validity.slack(q[None], cutoff=validity.margins.obstacle)[0] >= 0.0)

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


@register
class RRTConnect:
    """OMPL's RRTConnect + simplify (module docstring); a path that grazes between its checked
    states is planned again with more clearance, twice."""

    name = "rrtconnect"

    def available(self) -> str | None:
        if importlib.util.find_spec("ompl") is None:
            return "'rrtconnect' needs OMPL, which is not installed: pip install -e '.[ompl]'"
        return None

    def search(self, problem: SegmentSearch):
        ends = np.stack([problem.q_a, problem.q_b])
        nodes = None
        for attempt in range(3):  # a free RRT path can graze between its checked states
            wider = problem.validity.widened(SEARCH_MARGIN * attempt)
            if np.any(wider.slack(ends) < 0):
                wider = problem.validity  # the ends themselves must stay valid states
            nodes = rrtconnect_nodes(wider, problem.q_a, problem.q_b)
            if nodes is None:
                break
            traj = problem.timed(nodes)
            if traj is not None:
                return traj, nodes[1:-1]
        raise problem.failure(
            "from RRTConnect" + (" (none found in its time budget)" if nodes is None else "")
        )
