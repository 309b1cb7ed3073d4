"""The paper's two paths: the shortest path through the waypoints, and an obstacle-avoiding
path found by PSO via points (Tables 2 and 3), both checked against the whole arm.

Shortest path: IK at every waypoint (warm-started along the sequence, retried on other seeds
until the solution keeps the clearance), then straight Cartesian lines (IK per point) or joint
quintics between the solutions, timed from the joint limits.

Obstacle-avoiding path: every segment whose dense samples come closer than the clearance is
replaced by quintics through PSO-found **joint-space** via points. Joint space, because a
rest-to-rest quintic is a straight line in joint space whatever its timing, so a candidate's
whole-arm geometry is a joint polyline that is evaluated for every particle at once with one
``fkine`` and one distance call (a Cartesian candidate would need sequential IK per sample per
particle). Fitness = end-effector path length [m] + TIME_WEIGHT x the polyline's stop-mode
duration [s] + 10 x (mean clearance violation [m]) + 1000 x (worst violation [m]); a candidate
is accepted only if its final, densely sampled trajectory keeps the clearance everywhere;
otherwise one more via point is tried, up to ``max_via_points``, and then
:class:`PlanningError` names the segment and the best clearance.

Dense sampling: every 1 ms, subdivided further wherever the end effector would move more than
5 mm between samples.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from planners.collision import CollisionModel
from planners.errors import PlanningError, TrajectoryError
from planners.ik import IKResult, default_weights, solve_ik
from planners.kinematics import fkine
from planners.pso import PSOOptions, pso
from planners.robots import Robot
from planners.scenario import Scenario
from planners.trajectory import (
    A_PEAK,
    V_PEAK,
    Trajectory,
    assemble,
    cartesian_trajectory,
    joint_trajectory,
    path_length,
)

DENSE_DT = 0.001  # [s]
DENSE_EE_STEP = 0.005  # [m]
SEARCH_MARGIN = 0.005  # [m] extra clearance the via-point search aims for
LOCAL_MARGIN = 0.75  # [rad] around the segment's joint range, for the first via-point search
TIME_WEIGHT = 0.25  # [m/s]: one second of motion costs as much as 25 cm of end-effector path


@dataclass(frozen=True, eq=False)
class DenseCheck:
    """Dense samples of a trajectory with their clearance: ``t`` (N,), ``q`` (N, n), ``ee``
    (N, 3), ``clearance`` (N,) [m]."""

    t: np.ndarray
    q: np.ndarray
    ee: np.ndarray
    clearance: np.ndarray

    @property
    def min_clearance(self) -> float:
        return float(self.clearance.min()) if self.clearance.size else float("inf")


def dense_check(
    robot: Robot,
    collision: CollisionModel,
    traj: Trajectory,
    dt: float = DENSE_DT,
    ee_step: float = DENSE_EE_STEP,
) -> DenseCheck:
    """Sample every dt, subdivide where the end effector moves more than ee_step, and measure."""
    samples = traj.sample(dt)
    t, q = samples.t, samples.q
    ee = fkine(robot, q)[:, :3, 3]
    steps = np.linalg.norm(np.diff(ee, axis=0), axis=1)
    splits = np.ceil(steps / ee_step).astype(int)
    if np.any(splits > 1):
        pieces = [np.linspace(t[i], t[i + 1], max(s, 1) + 1)[:-1] for i, s in enumerate(splits)]
        t = np.concatenate(pieces + [t[-1:]])
        q = traj.at(t)[0]
        ee = fkine(robot, q)[:, :3, 3]
    return DenseCheck(t, q, ee, collision.clearance(q))


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """One planned path (plain data).

    Attributes:
        name: ``"shortest"`` or ``"obstacle"``.
        q_waypoints: (K+1, n) joint solutions at the scenario's waypoints [rad].
        via_points: per segment, the (V, n) joint via points inserted (V = 0: unchanged).
        trajectory: the :class:`Trajectory` (its waypoints include the via points).
        segment_durations: (K,) time from waypoint k to k+1 [s] (the paper's "Path 1..4").
        total_time: [s]; ee_path_length: [m] over the dense samples; min_clearance: [m].
        dense: the :class:`DenseCheck`.
    """

    name: str
    q_waypoints: np.ndarray
    via_points: tuple[np.ndarray, ...]
    trajectory: Trajectory
    segment_durations: np.ndarray
    total_time: float
    ee_path_length: float
    min_clearance: float
    dense: DenseCheck = field(repr=False)
    segment_clearance: np.ndarray = field(default_factory=lambda: np.empty(0))


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Both paths for a scenario, the IK at each waypoint, and the overheads."""

    scenario: Scenario
    order: tuple[int, ...]
    ik: tuple[IKResult, ...]
    shortest: PlannedPath
    obstacle: PlannedPath
    planning_time: float

    @property
    def length_overhead(self) -> float:
        """Obstacle path length / shortest path length (paper: 1.36 Robot 1, 1.07 Robot 2)."""
        return self.obstacle.ee_path_length / max(self.shortest.ee_path_length, 1e-12)

    @property
    def time_overhead(self) -> float:
        return self.obstacle.total_time / max(self.shortest.total_time, 1e-12)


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


def _solve_waypoints(scenario: Scenario, order, collision: CollisionModel) -> tuple[IKResult, ...]:
    robot = scenario.robot
    seed = scenario.planner.seed
    results = []
    q_prev = robot.home
    for i in order:
        wp = scenario.waypoints[i]
        weights = default_weights(robot) if wp.rpy is not None else np.array([1.0, 1, 1, 0, 0, 0])
        best, best_clear = None, -np.inf
        for attempt in range(12):  # other seeds find other IK branches
            res = solve_ik(
                robot,
                wp.pose,
                q0=q_prev if attempt == 0 else None,
                weights=weights,
                seed=seed * 1000 + 17 * i + attempt,
            )
            if not res.success:
                if attempt == 0 or best is None:
                    best = best or res
                continue
            clear = float(collision.clearance(res.q[None])[0])
            if best is None or not best.success or clear > best_clear:
                best, best_clear = res, clear
            if clear >= scenario.planner.clearance:
                break
        if not best.success:
            raise PlanningError(
                f"{scenario.source}: waypoint {i} at {wp.position.tolist()} is unreachable for "
                f"{robot.name}: best IK error {best.position_error:.3g} m, "
                f"{best.orientation_error:.3g} rad"
            )
        if best_clear < scenario.planner.clearance:
            d = collision.distances(best.q[None])[0]
            c, o = np.unravel_index(np.argmin(d), d.shape)
            raise PlanningError(
                f"{scenario.source}: waypoint {i} at {wp.position.tolist()} is in collision: every "
                f"IK solution found comes within {best_clear:.4f} m of "
                f"{scenario.obstacles[o].name} (clearance {scenario.planner.clearance} m)"
            )
        results.append(best)
        q_prev = best.q
    return tuple(results)


def _shortest_trajectory(scenario: Scenario, order, q_wp: np.ndarray) -> Trajectory:
    robot = scenario.robot
    vmax, amax = robot.max_velocity, robot.max_acceleration
    if scenario.interpolation == "joint":
        return joint_trajectory(q_wp, vmax, amax, via=scenario.via, dt=DENSE_DT)
    wps = [scenario.waypoints[i] for i in order]
    full = all(w.rpy is not None for w in wps)
    weights = default_weights(robot) if full else np.array([1.0, 1, 1, 0, 0, 0])
    poses = [w.pose if full else fkine(robot, q) for w, q in zip(wps[1:], q_wp[1:], strict=True)]
    try:
        return cartesian_trajectory(
            robot, q_wp[0], poses, vmax, amax, weights=weights, dt=DENSE_DT, fallback_q=q_wp[1:]
        )
    except TrajectoryError as exc:
        raise PlanningError(f"{scenario.source}: shortest (Cartesian) path: {exc}") from None


def _segment_clearances(dense: DenseCheck, waypoint_times: np.ndarray) -> np.ndarray:
    K = len(waypoint_times) - 1
    idx = np.clip(np.searchsorted(waypoint_times, dense.t, side="right") - 1, 0, K - 1)
    out = np.full(K, np.inf)
    np.minimum.at(out, idx, dense.clearance)
    return out


def _polyline_fitness(
    robot: Robot, collision: CollisionModel, q_a, q_b, n_via: int, clearance: float, samples: int
):
    """PSO fitness over flattened via points X (P, n_via * n) -> (P,)."""
    n = robot.n
    s = np.linspace(0.0, 1.0, samples, endpoint=False)
    vmax, amax = robot.max_velocity, robot.max_acceleration

    def fitness(X: np.ndarray) -> np.ndarray:
        P = X.shape[0]
        nodes = np.concatenate(
            [
                np.broadcast_to(q_a, (P, 1, n)),
                X.reshape(P, n_via, n),
                np.broadcast_to(q_b, (P, 1, n)),
            ],
            axis=1,
        )  # (P, V+2, n)
        a, b = nodes[:, :-1], nodes[:, 1:]
        q = a[:, :, None, :] + s[None, None, :, None] * (b - a)[:, :, None, :]  # (P, V+1, S, n)
        q = np.concatenate([q.reshape(P, -1, n), np.broadcast_to(q_b, (P, 1, n))], axis=1)
        flat = q.reshape(-1, n)
        ee = fkine(robot, flat)[:, :3, 3].reshape(P, -1, 3)
        length = np.linalg.norm(np.diff(ee, axis=1), axis=-1).sum(axis=1)
        # Stop-mode time of the polyline, exactly as joint_trajectory will time it.
        dq = np.abs(b - a)
        seg_t = np.maximum(V_PEAK * dq / vmax, np.sqrt(A_PEAK * dq / amax)).max(axis=-1)
        d = collision.clearance(flat, cutoff=clearance).reshape(P, -1)
        violation = np.maximum(clearance - d, 0.0)
        return (
            length
            + TIME_WEIGHT * seg_t.sum(axis=1)
            + 10.0 * violation.mean(axis=1)
            + 1000.0 * violation.max(axis=1)
        )

    return fitness


def _avoid_segment(
    scenario: Scenario,
    collision: CollisionModel,
    coarse: CollisionModel,
    q_a: np.ndarray,
    q_b: np.ndarray,
    k: int,
) -> tuple[Trajectory, np.ndarray, float]:
    robot = scenario.robot
    pl = scenario.planner
    n = robot.n
    best_clear = -np.inf
    for n_via in range(1, pl.max_via_points + 1):
        # Warm starts: the straight joint line's evenly spaced points, nudged apart.
        frac = np.arange(1, n_via + 1) / (n_via + 1)
        line = (q_a + frac[:, None] * (q_b - q_a)).reshape(-1)
        rng = np.random.default_rng([pl.seed, k, n_via])
        full_lo = np.tile(robot.qlim[:, 0], n_via)
        full_hi = np.tile(robot.qlim[:, 1], n_via)
        init = np.clip(
            line + rng.normal(0.0, 0.3, (max(2, pl.particles // 4), line.size)), full_lo, full_hi
        )
        init[0] = line
        # First a box around the straight joint line (a detour rarely needs joints far outside
        # the range the segment already spans: a smaller box converges far more consistently),
        # sampled coarsely; then the whole joint range, sampled densely.
        lo_local = np.tile(np.minimum(q_a, q_b) - LOCAL_MARGIN, n_via)
        hi_local = np.tile(np.maximum(q_a, q_b) + LOCAL_MARGIN, n_via)
        boxes = [
            (np.maximum(full_lo, lo_local), np.minimum(full_hi, hi_local), 24),
            (full_lo, full_hi, 64),
        ]
        for lower, upper, samples in boxes:
            # The search keeps a little extra clearance: its samples are coarser than the final
            # dense check, and an optimum that grazes the limit at the samples dips below it
            # between them.
            fit = _polyline_fitness(
                robot, coarse, q_a, q_b, n_via, pl.clearance + SEARCH_MARGIN, samples
            )
            res = pso(
                fit,
                lower,
                upper,
                PSOOptions(
                    particles=pl.particles,
                    max_iterations=pl.iterations,
                    stall_iterations=40,
                    stall_tol=1e-6,
                ),
                seed=rng,
                init=np.clip(init, lower, upper),
            )
            vias = res.position.reshape(n_via, n)
            nodes = np.vstack([q_a, vias, q_b])
            for via in dict.fromkeys((scenario.via, "stop")):  # continuous first if asked
                traj = joint_trajectory(
                    nodes, robot.max_velocity, robot.max_acceleration, via=via, dt=DENSE_DT
                )
                check = dense_check(robot, collision, traj)
                best_clear = max(best_clear, check.min_clearance)
                if check.min_clearance >= pl.clearance:
                    return traj, vias, check.min_clearance
            init = np.vstack([res.position, init[1:]])
    raise PlanningError(
        f"{scenario.source}: no collision-free path for segment {k + 1} (waypoint {k} -> {k + 1}) "
        f"with up to {pl.max_via_points} via points: best clearance {best_clear:.4f} m, needed "
        f"{pl.clearance} m (try more planner.particles / planner.iterations, or move an obstacle)"
    )


def _summarise(name, robot, collision, traj: Trajectory, q_wp, vias, wp_index) -> PlannedPath:
    dense = dense_check(robot, collision, traj)
    times = traj.waypoint_times[wp_index]
    return PlannedPath(
        name=name,
        q_waypoints=np.asarray(q_wp),
        via_points=tuple(vias),
        trajectory=traj,
        segment_durations=np.diff(times),
        total_time=traj.duration,
        ee_path_length=path_length(dense.ee),
        min_clearance=dense.min_clearance,
        dense=dense,
        segment_clearance=_segment_clearances(dense, times),
    )


def plan(scenario: Scenario) -> PlanResult:
    """Plan the shortest and the obstacle-avoiding path for a scenario."""
    t0 = time.perf_counter()
    robot = scenario.robot
    collision = CollisionModel.make(robot, scenario.obstacles)
    coarse = CollisionModel.make(robot, scenario.obstacles, iterations=20)
    order = visiting_order(scenario)
    ik = _solve_waypoints(scenario, order, collision)
    q_wp = np.stack([r.q for r in ik])
    shortest_traj = _shortest_trajectory(scenario, order, q_wp)
    q_wp = shortest_traj.q_waypoints  # Cartesian tracking may end on the same pose, other bits
    K = len(order) - 1
    shortest = _summarise(
        "shortest",
        robot,
        collision,
        shortest_traj,
        q_wp,
        [np.empty((0, robot.n))] * K,
        np.arange(K + 1),
    )

    pieces, vias, wp_index = [], [], [0]
    for k in range(K):
        seg = shortest_traj.segments[k]
        if shortest.segment_clearance[k] >= scenario.planner.clearance:
            piece = assemble(
                [seg], q_wp[k : k + 2], DENSE_DT, shortest_traj.kind, shortest_traj.via
            )
            v = np.empty((0, robot.n))
        else:
            piece, v, _ = _avoid_segment(scenario, collision, coarse, q_wp[k], q_wp[k + 1], k)
        pieces.append(piece)
        vias.append(v)
        wp_index.append(wp_index[-1] + len(piece.segments))
    segments = [s for p in pieces for s in p.segments]
    nodes = [q_wp[0]] + [row for p in pieces for row in p.q_waypoints[1:]]
    kinds = {p.kind for p in pieces}
    obstacle_traj = assemble(
        segments,
        np.stack(nodes),
        DENSE_DT,
        kinds.pop() if len(kinds) == 1 else "mixed",
        scenario.via,
    )
    obstacle = _summarise(
        "obstacle", robot, collision, obstacle_traj, q_wp, vias, np.array(wp_index)
    )
    if obstacle.min_clearance < scenario.planner.clearance:  # cannot happen: each piece was checked
        raise PlanningError(
            f"{scenario.source}: internal: obstacle path clearance {obstacle.min_clearance:.4f} m"
        )
    return PlanResult(scenario, order, ik, shortest, obstacle, time.perf_counter() - t0)
