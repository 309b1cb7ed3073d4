"""The paper's two paths for a scenario (Tables 2 and 3): the shortest path through the waypoints
(:mod:`planners.shortest`) and the obstacle-avoiding path (:mod:`planners.avoid`), both
checked against the whole arm in the simulator's world (:mod:`planners.validity`).

Everything is planned inside the joint range narrowed by the scenario's joint margin. A path's
**nodes** are its trajectory's segment ends: the waypoints (``waypoint_index`` says which nodes
they are) and, on the avoiding path, via points between them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from planners.avoid import avoiding_trajectory
from planners.collision import Margins
from planners.errors import PlanningError
from planners.ik import POSITION_ONLY, IKOptions, IKResult, solve_ik_batch
from planners.pso import RING_CONSTRICTION, PSOOptions
from planners.scenario import Scenario
from planners.shortest import check_reach, shortest_trajectory, solve_waypoints, visiting_order
from planners.trajectory import Trajectory, path_length
from planners.validity import JOINT_RANGE_TOL, DenseCheck, Validity

PATH_NAMES = ("shortest", "avoiding")


def margins_of(scenario: Scenario) -> Margins:
    """The scenario's margins (obstacle clearance, floor, self) [m]."""
    pl = scenario.planner
    return Margins(pl.clearance, pl.floor_margin, pl.self_margin)


def validity_of(scenario: Scenario) -> Validity:
    """The world a scenario plans in: its robot (as given: narrow it first to plan) among its
    obstacles and the floor, with its margins."""
    return Validity.make(scenario.robot, scenario.obstacles, margins_of(scenario))


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """One planned path (plain data).

    Attributes:
        name: ``"shortest"`` or ``"avoiding"``.
        q_waypoints: (K+1, n) joint solutions at the scenario's waypoints [rad].
        via_points: per segment, the (V, n) joint via points inserted (V = 0: unchanged).
        trajectory: the :class:`Trajectory` (its nodes: the waypoints and the via points).
        waypoint_index: (K+1,) which of the trajectory's nodes are the waypoints.
        segment_durations: (K,) time from waypoint k to k+1 [s] (the paper's "Path 1..4").
        total_time: [s]; ee_path_length: [m] over the dense samples; min_clearance: [m]
            smallest obstacle distance; min_floor_distance, min_self_distance: [m].
        dense: the :class:`planners.validity.DenseCheck`.
        segment_clearance: (K,) smallest obstacle distance per segment [m];
        segment_slack: (K,) smallest distance - margin per segment, every kind [m];
        segment_range_violation: (K,) farthest a sample lies outside the joint range [rad].
    """

    name: str
    q_waypoints: np.ndarray
    via_points: tuple[np.ndarray, ...]
    trajectory: Trajectory
    waypoint_index: np.ndarray
    segment_durations: np.ndarray
    total_time: float
    ee_path_length: float
    min_clearance: float
    dense: DenseCheck = field(repr=False)
    segment_clearance: np.ndarray = field(default_factory=lambda: np.empty(0))
    segment_slack: np.ndarray = field(default_factory=lambda: np.empty(0))
    segment_range_violation: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def min_floor_distance(self) -> float:
        return float(self.dense.floor.min())

    @property
    def min_self_distance(self) -> float:
        return float(self.dense.self.min())


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Both paths for a scenario, the IK at each waypoint, and the overheads.

    ``timing`` [s] breaks ``planning_time`` down: ``waypoint_ik``, ``shortest_path``,
    ``avoiding_search`` and ``checks`` (dense checks of the final paths)."""

    scenario: Scenario
    order: tuple[int, ...]
    ik: tuple[IKResult, ...]
    shortest: PlannedPath
    avoiding: PlannedPath
    planning_time: float
    timing: dict = field(default_factory=dict)

    def path(self, name: str) -> PlannedPath:
        """``"shortest"`` or ``"avoiding"``."""
        return {"shortest": self.shortest, "avoiding": self.avoiding}[name]

    @property
    def length_overhead(self) -> float:
        """Avoiding path length / shortest path length (paper: 1.36 Robot 1, 1.07 Robot 2)."""
        return self.avoiding.ee_path_length / max(self.shortest.ee_path_length, 1e-12)

    @property
    def time_overhead(self) -> float:
        return self.avoiding.total_time / max(self.shortest.total_time, 1e-12)


def summarise(name: str, validity: Validity, traj: Trajectory, q_wp, vias) -> PlannedPath:
    """A :class:`PlannedPath` from its trajectory, measured densely."""
    index = np.concatenate([[0], np.cumsum([len(v) + 1 for v in vias])])
    times = traj.node_times[index]
    dense = validity.dense(traj, times)
    return PlannedPath(
        name=name,
        q_waypoints=np.asarray(q_wp),
        via_points=tuple(vias),
        trajectory=traj,
        waypoint_index=index,
        segment_durations=np.diff(times),
        total_time=traj.duration,
        ee_path_length=path_length(dense.ee),
        min_clearance=dense.min_clearance,
        dense=dense,
        segment_clearance=dense.obstacle,
        segment_slack=dense.segment_slack,
        segment_range_violation=dense.segment_range_violation,
    )


PURE_PSO = replace(RING_CONSTRICTION, particles=50, max_iterations=100)  # the paper's ranges


def pure_pso_study(result: PlanResult, options: PSOOptions = PURE_PSO) -> list[IKResult]:
    """PSO alone at every waypoint's position (no refinement), as the paper's Table 1 plots it:
    by default the reliable variant (:data:`planners.pso.RING_CONSTRICTION`, 50 particles x 100
    iterations); ``planners.pso.ALGORITHM_I`` gives the paper's method as written. The paths use
    the refined solutions (:attr:`PlanResult.ik`)."""
    sc = result.scenario
    poses = np.stack([sc.waypoints[i].pose for i in result.order])
    opts = IKOptions(pso=options, refine=False)
    return solve_ik_batch(sc.robot, poses, weights=POSITION_ONLY, seed=sc.planner.seed,
                          options=opts)  # fmt: skip


def plan(scenario: Scenario) -> PlanResult:
    """Plan the shortest and the obstacle-avoiding path for a scenario.

    Raises PlanningError for a waypoint out of reach or in collision (naming what it touches),
    or a segment no via points make free; the avoiding path returned keeps every margin at
    every dense sample and stays in the joint range.
    """
    t_start = time.perf_counter()
    timing = {}
    asked = scenario
    scenario = replace(
        scenario, robot=scenario.robot.with_joint_margin(scenario.planner.joint_margin)
    )
    robot = scenario.robot
    validity = validity_of(scenario)
    coarse = validity.coarse(20)
    check_reach(scenario)
    order = visiting_order(scenario)
    t0 = time.perf_counter()
    ik = solve_waypoints(scenario, order, validity)
    timing["waypoint_ik"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    shortest_traj = shortest_trajectory(scenario, order, np.stack([r.q for r in ik]), validity)
    timing["shortest_path"] = time.perf_counter() - t0
    q_wp = shortest_traj.nodes  # Cartesian tracking may end on the same pose, other bits
    K = len(order) - 1
    t0 = time.perf_counter()
    shortest = summarise("shortest", validity, shortest_traj, q_wp, [np.empty((0, robot.n))] * K)
    timing["checks"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    blocked = (shortest.segment_slack < 0.0) | (shortest.segment_range_violation > JOINT_RANGE_TOL)
    avoiding_traj, vias = avoiding_trajectory(scenario, validity, coarse, shortest_traj, blocked)
    timing["avoiding_search"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if avoiding_traj is shortest_traj:  # nothing blocked: the same path, measured already
        avoiding = replace(shortest, name="avoiding")
    else:
        avoiding = summarise("avoiding", validity, avoiding_traj, q_wp, vias)
    timing["checks"] += time.perf_counter() - t0
    if not avoiding.dense.free:  # cannot happen: each piece was checked
        raise PlanningError(
            f"{scenario.source}: internal: the avoiding path is not free (slack "
            f"{avoiding.dense.min_slack:.4f} m)"
        )
    return PlanResult(asked, order, ik, shortest, avoiding, time.perf_counter() - t_start, timing)
