"""The paper's two paths: the shortest path through the waypoints, and an obstacle-avoiding
path found by PSO via points (Tables 2 and 3), both checked against the whole arm in the
simulator's world: obstacles, the floor and the arm's own links (:mod:`planners.collision`).

Shortest path: IK at every waypoint (warm-started along the sequence, retried on other seeds
until the solution keeps every margin), then straight Cartesian lines (IK per point) or joint
quintics between the solutions, timed from the joint limits. It ignores obstacles by
definition (the paper's contrast), so it may collide.

Avoiding path: every segment whose dense samples come closer than a margin (the clearance to
an obstacle, the floor margin, the self margin) is replaced by quintics through PSO-found
**joint-space** via points, inside the joint range. Joint space, because a
rest-to-rest quintic is a straight line in joint space whatever its timing, so a candidate's
whole-arm geometry is a joint polyline that is evaluated for every particle at once with one
``fkine`` and one distance call (a Cartesian candidate would need sequential IK per sample per
particle). Fitness = end-effector path length [m] + TIME_WEIGHT x the polyline's stop-mode
duration [s] + 10 x (mean margin violation [m]) + 1000 x (worst violation [m]); a candidate
is accepted only if its final, densely sampled trajectory keeps every margin everywhere and no
sample leaves the joint range;
otherwise one more via point is tried, up to ``max_via_points``, and then
:class:`PlanningError` names the segment and the best clearance.

Dense sampling: every 1 ms, subdivided further wherever the end effector would move more than
5 mm between samples.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace

import numpy as np

from planners.collision import CollisionModel, Margins, WorldDistances
from planners.errors import PlanningError, TrajectoryError
from planners.ik import POSITION_ONLY, IKOptions, IKResult, solve_ik, solve_ik_batch, weights_for
from planners.kinematics import fkine, reach
from planners.pso import RING_CONSTRICTION, PSOOptions, constriction, pso
from planners.robots import Robot
from planners.scenario import Scenario
from planners.timing import rest_to_rest_duration
from planners.trajectory import (
    Trajectory,
    assemble,
    cartesian_trajectory,
    concatenate,
    joint_trajectory,
    path_length,
    segment_index,
)

DENSE_DT = 0.001  # [s]
DENSE_EE_STEP = 0.005  # [m]
SEARCH_MARGIN = 0.005  # [m] extra clearance the via-point search aims for
LOCAL_MARGIN = 0.75  # [rad] around the segment's joint range, for the first via-point search
TIME_WEIGHT = 0.25  # [m/s]: one second of motion costs as much as 25 cm of end-effector path
PENALTY = (10.0, 1000.0)  # [1]: x the mean and x the largest clearance shortfall [m] sampled
# The via-point swarm: Clerc-Kennedy constriction (w = 0.7298, c1 = c2 = 1.496: it converges,
# where the paper's inertia 0.9 -> 0.4 keeps exploring until its last iterations); it stops
# when its best improved by less than stall_tol (fitness: metres of tool path, so 1 mm) in
# stall_iterations iterations. Measured against the paper's inertia with stall 40 / 1e-6 on 30
# random scenes per arm (bench/README.md): search median 0.134 -> 0.095 s (Puma), 0.235 ->
# 0.106 s (vx300), path length the same (mean ratio 0.9996 / 1.0000), both demos shorter.
SEARCH_SWARM = PSOOptions(**constriction(), stall_iterations=20, stall_tol=1e-3)
# Where its answer is not free, the same box is searched again from it by a patient swarm (the
# paper's inertia, stall 40 iterations / 1 um) before more room or via points are tried: a
# swarm that stops early can stop on a detour that grazes an obstacle.
SEARCH_PATIENT = PSOOptions(stall_iterations=40, stall_tol=1e-6)
SEARCH_SWARMS = (SEARCH_SWARM, SEARCH_PATIENT)
JOINT_RANGE_TOL = 1e-9  # [rad] a planned sample may lie this far outside the joint range
PATH_NAMES = ("shortest", "avoiding")


def margins_of(scenario: Scenario) -> Margins:
    """The scenario's margins (obstacle clearance, floor, self) [m]."""
    pl = scenario.planner
    return Margins(pl.clearance, pl.floor_margin, pl.self_margin)


@dataclass(frozen=True, eq=False)
class DenseCheck:
    """Dense samples of a trajectory with their distances: ``t`` (N,), ``q`` (N, n), ``ee``
    (N, 3); ``world`` the smallest obstacle / floor / self distance per sample [m];
    ``slack`` (N,) min over kinds of distance - margin [m] (>= 0 free); ``range_violation``
    (N,) how far the sample lies outside the joint range [rad] (0 inside)."""

    t: np.ndarray
    q: np.ndarray
    ee: np.ndarray
    world: WorldDistances
    slack: np.ndarray
    range_violation: np.ndarray

    @property
    def clearance(self) -> np.ndarray:
        """(N,) smallest obstacle distance per sample [m]."""
        return self.world.obstacle

    @property
    def min_clearance(self) -> float:
        return float(self.clearance.min()) if self.clearance.size else float("inf")

    @property
    def min_slack(self) -> float:
        return float(self.slack.min()) if self.slack.size else float("inf")

    @property
    def free(self) -> bool:
        """Every sample keeps every margin and lies in the joint range."""
        return self.min_slack >= 0.0 and float(self.range_violation.max()) <= JOINT_RANGE_TOL


def dense_check(
    robot: Robot,
    collision: CollisionModel,
    traj: Trajectory,
    margins: Margins,
    dt: float = DENSE_DT,
    ee_step: float = DENSE_EE_STEP,
) -> DenseCheck:
    """Sample every dt, subdivide where the end effector moves more than ee_step, and measure."""
    t, q, ee = _dense_samples(collision, traj, dt, ee_step)
    world = collision.world(q)
    return DenseCheck(t, q, ee, world, world.slack(margins), _range_violation(robot, q))


def _range_violation(robot: Robot, q: np.ndarray) -> np.ndarray:
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    return np.maximum(np.maximum(lo - q, q - hi), 0.0).max(axis=1)


@dataclass(frozen=True, eq=False)
class FreeCheck:
    """:func:`free_check`'s answer: ``free`` (as DenseCheck.free), the smallest slack [m] and
    the sample it is at (q (n,))."""

    free: bool
    min_slack: float
    worst: np.ndarray


def free_check(
    robot: Robot, collision: CollisionModel, traj: Trajectory, margins: Margins
) -> FreeCheck:
    """Whether a trajectory is free, on :func:`dense_check`'s samples, from the slack alone (the
    world query's slack-only pass skips the pairs that cannot lower it): the search's test of a
    candidate, where the per-kind distances of every sample are not needed."""
    _, q, _ = _dense_samples(collision, traj, DENSE_DT, DENSE_EE_STEP)
    slack = collision.slack(q, margins)
    k = int(np.argmin(slack))
    free = float(slack[k]) >= 0.0 and float(_range_violation(robot, q).max()) <= JOINT_RANGE_TOL
    return FreeCheck(free, float(slack[k]), q[k])


def _dense_samples(collision: CollisionModel, traj: Trajectory, dt: float, ee_step: float):
    """Samples (t, q, tool positions) of a trajectory every dt, subdivided where the tool moves
    more than ee_step."""
    samples = traj.sample(dt)
    t, q = samples.t, samples.q
    ee = collision.tool_positions(q)
    steps = np.linalg.norm(np.diff(ee, axis=0), axis=1)
    splits = np.maximum(np.ceil(steps / ee_step).astype(int), 1)
    split = np.flatnonzero(splits > 1)
    if split.size:
        # Only the inserted times are evaluated (at() is pointwise: the samples kept are the
        # same bits), and merged in order: interval i holds t[i] then its splits[i] - 1 points.
        start = np.concatenate([[0], np.cumsum(splits)])
        kept = np.append(start[:-1], start[-1])  # where t[0..N-1] land
        new = np.ones(start[-1] + 1, dtype=bool)
        new[kept] = False
        t_new = np.concatenate([np.linspace(t[i], t[i + 1], splits[i] + 1)[1:-1] for i in split])
        q_new = traj.at(t_new)[0]
        t_all = np.empty(new.size)
        q_all = np.empty((new.size, q.shape[1]))
        ee_all = np.empty((new.size, 3))
        t_all[kept], q_all[kept], ee_all[kept] = t, q, ee
        t_all[new], q_all[new], ee_all[new] = t_new, q_new, collision.tool_positions(q_new)
        t, q, ee = t_all, q_all, ee_all
    return t, q, ee


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """One planned path (plain data).

    Attributes:
        name: ``"shortest"`` or ``"avoiding"``.
        q_waypoints: (K+1, n) joint solutions at the scenario's waypoints [rad].
        via_points: per segment, the (V, n) joint via points inserted (V = 0: unchanged).
        trajectory: the :class:`Trajectory` (its waypoints include the via points).
        segment_durations: (K,) time from waypoint k to k+1 [s] (the paper's "Path 1..4").
        total_time: [s]; ee_path_length: [m] over the dense samples; min_clearance: [m]
            smallest obstacle distance; min_floor_distance, min_self_distance: [m].
        dense: the :class:`DenseCheck`.
        segment_clearance: (K,) smallest obstacle distance per segment [m];
        segment_slack: (K,) smallest distance - margin per segment, every kind [m];
        segment_range_violation: (K,) farthest a sample lies outside the joint range [rad].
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
    segment_slack: np.ndarray = field(default_factory=lambda: np.empty(0))
    segment_range_violation: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def min_floor_distance(self) -> float:
        return float(self.dense.world.floor.min())

    @property
    def min_self_distance(self) -> float:
        return float(self.dense.world.self.min())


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


def _check_reach(scenario: Scenario) -> None:
    """Reject waypoints no configuration can reach, before any IK."""
    robot = scenario.robot
    R = reach(robot)
    base = robot.base[:3, 3]
    for i, wp in enumerate(scenario.waypoints):
        offset = wp.position - base
        scale = float(np.abs(offset).max())
        dist = scale * float(np.linalg.norm(offset / scale)) if scale > 0 else 0.0  # no overflow
        if not dist <= R:
            raise PlanningError(
                f"{scenario.source}: waypoint {i} at {wp.position.tolist()} is out of reach for "
                f"{robot.name}: {dist:.4g} m from its base, and no configuration reaches beyond "
                f"{R:.4g} m"
            )


WAYPOINT_BRANCHES = 32  # IK solutions drawn at once when the warm-started one is not free


def solve_waypoints(scenario: Scenario, order, collision: CollisionModel) -> tuple[IKResult, ...]:
    """IK at every waypoint in visiting order, each kept free of every margin.

    First from the previous waypoint's solution (the branch the path is on); if that one is
    not free, WAYPOINT_BRANCHES solutions from random starts in one vectorised call (other IK
    branches, and for a redundant target, e.g. a position-only one, other points of its
    solution set), of which the free one closest to the previous solution is taken."""
    robot = scenario.robot
    seed = scenario.planner.seed
    margins = margins_of(scenario)
    names = [o.name for o in scenario.obstacles]
    results = []
    q_prev = robot.home
    for i in order:
        wp = scenario.waypoints[i]
        weights = weights_for(robot, wp.rpy is not None)
        res = solve_ik(robot, wp.pose, q0=q_prev, weights=weights, seed=seed * 1000 + 17 * i)
        slack = float(collision.slack(res.q[None], margins)[0]) if res.success else -np.inf
        if slack < 0.0:
            batch = solve_ik_batch(
                robot, np.broadcast_to(wp.pose, (WAYPOINT_BRANCHES, 4, 4)), weights=weights,
                seed=np.random.default_rng([seed, 17, i]),
            )  # fmt: skip
            solved = [r for r in batch if r.success]
            if solved:
                q = np.stack([r.q for r in solved])
                slacks = collision.slack(q, margins)
                distance = np.linalg.norm(q - q_prev, axis=1)
                k = int(np.argmin(np.where(slacks >= 0.0, distance, np.inf)))
                if slacks[k] < 0.0:
                    k = int(np.argmax(slacks))
                if not res.success or slacks[k] > slack:
                    res, slack = solved[k], float(slacks[k])
        if not res.success:
            raise PlanningError(
                f"{scenario.source}: waypoint {i} at {wp.position.tolist()} is unreachable for "
                f"{robot.name}: best IK error {_finite(res.position_error)} m, "
                f"{_finite(res.orientation_error)} rad"
            )
        if slack < 0.0:
            what = collision.world(res.q[None]).describe(0, margins, names)
            raise PlanningError(
                f"{scenario.source}: waypoint {i} at {wp.position.tolist()} is in collision: the "
                f"best IK solution found has {what}"
            )
        results.append(res)
        q_prev = res.q
    return tuple(results)


def shortest_trajectory(
    scenario: Scenario, order, q_wp: np.ndarray, collision: CollisionModel
) -> Trajectory:
    robot = scenario.robot
    margins = margins_of(scenario)
    names = [o.name for o in scenario.obstacles]

    def end_check(q: np.ndarray) -> str | None:
        """The avoiding path starts and ends its segments at these: they must be free."""
        w = collision.world(q[None])
        return None if w.slack(margins)[0] >= 0 else f"has {w.describe(0, margins, names)}"

    vmax, amax = robot.max_velocity, robot.max_acceleration
    if scenario.interpolation == "joint":
        return joint_trajectory(
            q_wp,
            vmax,
            amax,
            via=scenario.via,
            dt=DENSE_DT,
            joint_limits=robot.qlim,
            timing=scenario.timing,
        )
    wps = [scenario.waypoints[i] for i in order]
    full = all(w.rpy is not None for w in wps)
    weights = weights_for(robot, full)
    poses = [w.pose if full else fkine(robot, q) for w, q in zip(wps[1:], q_wp[1:], strict=True)]
    try:
        return cartesian_trajectory(
            robot,
            q_wp[0],
            poses,
            vmax,
            amax,
            weights=weights,
            dt=DENSE_DT,
            fallback_q=q_wp[1:],
            end_check=end_check,
            timing=scenario.timing,
        )
    except TrajectoryError as exc:
        raise PlanningError(f"{scenario.source}: shortest (Cartesian) path: {exc}") from None


def _segment_minima(values: np.ndarray, t: np.ndarray, waypoint_times: np.ndarray) -> np.ndarray:
    """Smallest of values (N,) at times t (N,) within each segment between waypoint_times."""
    idx = segment_index(waypoint_times, t)
    out = np.full(len(waypoint_times) - 1, np.inf)
    np.minimum.at(out, idx, values)
    return out


def _polyline_fitness(
    robot: Robot, collision: CollisionModel, q_a, q_b, n_via: int, margins: Margins, samples: int
):
    """PSO fitness over flattened via points X (P, n_via * n) -> (P,): tool path length [m] +
    TIME_WEIGHT x the stop-mode duration + penalties on the clearance shortfall at the
    samples. ``fitness(X, bound)``: a particle whose lower bound (its tool chord through the
    nodes, then its sampled length, each with the time) reaches its bound (P,) (its personal
    best) cannot win, so the rest is not computed and that lower bound is returned (the
    bounded protocol of :func:`planners.pso.swarm_batch`)."""
    n = robot.n
    s = np.linspace(0.0, 1.0, samples, endpoint=False)
    vmax, amax = robot.max_velocity, robot.max_acceleration
    # The samples of the V + 1 segments (then q_b), in the order the penalty takes them.
    k = np.arange((n_via + 1) * samples + 1)
    order = np.argsort(np.abs(k % samples - samples / 2) + (k == k[-1]) * samples, kind="stable")

    def fitness(X: np.ndarray, bound: np.ndarray) -> np.ndarray:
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
        # Stop-mode time of the polyline, exactly as joint_trajectory will time it.
        time_cost = TIME_WEIGHT * rest_to_rest_duration(b - a, vmax, amax).sum(axis=1)
        # Coarse to fine, each stage a lower bound of the next: the tool's chord through the
        # nodes (the sampled tool path passes through them), the sampled tool path, then the
        # clearance penalties. A particle leaves once its bound reaches its personal best.
        tips = collision.tool_positions(nodes.reshape(-1, n)).reshape(P, -1, 3)
        chord = np.linalg.norm(np.diff(tips, axis=1), axis=-1).sum(axis=1) + time_cost
        value = chord
        live = np.flatnonzero(chord * (1.0 - 1e-12) < bound)  # rounding cannot reorder these
        if live.size == 0:
            return value
        L = live.size
        a, b = a[live], b[live]
        q = a[:, :, None, :] + s[None, None, :, None] * (b - a)[:, :, None, :]  # (L, V+1, S, n)
        q = np.concatenate([q.reshape(L, -1, n), np.broadcast_to(q_b, (L, 1, n))], axis=1)
        ee = collision.tool_positions(q.reshape(-1, n)).reshape(L, -1, 3)
        value[live] = np.linalg.norm(np.diff(ee, axis=1), axis=-1).sum(axis=1) + time_cost[live]
        todo = np.flatnonzero(value[live] < bound[live])
        if todo.size:
            # The clearance penalties, each particle's samples middles first (where detours
            # graze), stopping once its penalty lower bound reaches its personal best; a
            # particle that takes every sample gets the same bits as from all at once.
            i = live[todo]
            violation, done, lower = collision.bounded_violations(
                q[todo], order, value[i], bound[i], PENALTY, margins, cutoff=margins.obstacle
            )
            full, j = violation[done], i[done]
            value[j] = value[j] + PENALTY[0] * full.mean(axis=1) + PENALTY[1] * full.max(axis=1)
            value[i[~done]] = lower[~done]
        return value

    return fitness


def avoid_segment(
    scenario: Scenario,
    collision: CollisionModel,
    coarse: CollisionModel,
    q_a: np.ndarray,
    q_b: np.ndarray,
    k: int,
) -> tuple[Trajectory, np.ndarray]:
    """A free detour for segment k from q_a to q_b (n,) [rad]: via points by the scenario's
    planner method (PSO, or RRTConnect) -> (trajectory, via points (V, n)).

    ``collision`` is the exact world, ``coarse`` the same with fewer golden-section iterations
    (for the swarm's fitness). Raises PlanningError naming the segment when none is found.
    """
    robot = scenario.robot
    pl = scenario.planner
    margins = margins_of(scenario)
    names = [o.name for o in scenario.obstacles]
    n = robot.n
    best = {"slack": -np.inf, "what": "nowhere near free"}

    def timed_free(nodes: np.ndarray) -> Trajectory | None:
        """The trajectory through nodes (V + 2, n), continuous vias first if asked, then stops:
        the first one free (every margin at every dense sample, inside the range), or None."""
        for via in dict.fromkeys((scenario.via, "stop")):
            traj = joint_trajectory(
                nodes,
                robot.max_velocity,
                robot.max_acceleration,
                via=via,
                dt=DENSE_DT,
                joint_limits=robot.qlim,
                timing=scenario.timing,
            )
            check = free_check(robot, collision, traj, margins)
            if check.min_slack > best["slack"]:
                what = collision.world(check.worst[None]).describe(0, margins, names)
                best.update(slack=check.min_slack, what=what)
            if check.free:
                if via != scenario.via:
                    note = (
                        f"segment {k + 1}: with continuous via velocities the detour was not "
                        "free; its via points are stops"
                    )
                    first = replace(traj.segments[0], note=note)
                    traj = assemble(
                        (first, *traj.segments[1:]), traj.nodes, DENSE_DT, "joint", via
                    )
                return traj
        return None

    if pl.method == "rrtconnect":
        from planners.rrt import rrtconnect_nodes

        for attempt in range(3):  # a free RRT path can graze between its checked states
            wider = margins.widened(SEARCH_MARGIN * attempt)
            if np.any(collision.slack(np.stack([q_a, q_b]), wider) < 0):
                wider = margins  # the ends themselves must stay valid states
            nodes = rrtconnect_nodes(robot, collision, wider, q_a, q_b)
            if nodes is None:
                break
            found = timed_free(nodes)
            if found is not None:
                return found, nodes[1:-1]
        raise PlanningError(
            f"{scenario.source}: no collision-free path for segment {k + 1} (waypoint {k} -> "
            f"{k + 1}) from RRTConnect: "
            + (
                "none found in its time budget"
                if nodes is None
                else f"the best one has {best['what']}"
            ),
            segment=k,
            endpoints=np.stack([q_a, q_b]),
        )
    seeded = _rrt_seeded_search(scenario, collision, coarse, q_a, q_b, k, timed_free)
    if seeded is not None:
        return seeded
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
                robot, coarse, q_a, q_b, n_via, margins.widened(SEARCH_MARGIN), samples
            )
            for swarm in SEARCH_SWARMS:
                res = pso(
                    fit,
                    lower,
                    upper,
                    replace(swarm, particles=pl.particles, max_iterations=pl.iterations),
                    seed=rng,
                    init=np.clip(init, lower, upper),
                    bounded=True,
                )
                vias = res.position.reshape(n_via, n)
                nodes = np.vstack([q_a, vias, q_b])
                found = timed_free(nodes)
                if found is not None:
                    return found, vias
                init = np.vstack([res.position, init[1:]])
    raise PlanningError(
        f"{scenario.source}: no collision-free path for segment {k + 1} (waypoint {k} -> {k + 1}) "
        f"with up to {pl.max_via_points} via points: the best one found has {best['what']} "
        f"(try more planner.particles / planner.iterations, or move an obstacle)",
        segment=k,
        endpoints=np.stack([q_a, q_b]),
    )


RRT_STEP = 0.2  # [m of motion bound] the RRT's extension
RRT_NODES = 8000  # per tree
RRT_ROUNDS = 20_000  # narrow passages (reaching into a shelf) take thousands
RRT_SHORTCUTS = 200
# The swarm that shortens the RRT's path: few particles, a box of +-POLISH_BOX [rad] around its
# via points, POLISH_JITTER [rad] around them at the start, and a short stall rule (6
# iterations, 1 mm of fitness): it starts from a free path, so it only has to shorten it.
POLISH = PSOOptions(**constriction(), particles=12, max_iterations=40, stall_iterations=6,
                    stall_tol=1e-3)  # fmt: skip
POLISH_BOX = 0.3
POLISH_JITTER = 0.05


def _resample(nodes: np.ndarray, count: int, lever: np.ndarray) -> np.ndarray:
    """``count`` points (count, n) evenly spaced along the polyline ``nodes`` (lever-weighted
    length), its ends excluded."""
    steps = (np.abs(np.diff(nodes, axis=0)) * lever).sum(axis=1)
    at = np.concatenate([[0.0], np.cumsum(steps)])
    want = at[-1] * np.arange(1, count + 1) / (count + 1)
    return np.stack([np.interp(want, at, nodes[:, j]) for j in range(nodes.shape[1])], axis=1)


def _rrt_seeded_search(scenario, collision, coarse, q_a, q_b, k, timed_free):
    """The via-point search's first stage: a certified-free path by the compiled RRT-Connect
    (planners.kernels.rrt), its via points (resampled to at most max_via_points) seeding the
    PSO swarm, which shortens the path within a box around them. Returns the first free of
    (the swarm's answer, the seed, the RRT's own nodes) as avoid_segment does, or None where
    the RRT found nothing (the swarm then searches alone)."""
    from planners.kernels import as_input
    from planners.kernels import rrt as krrt

    robot, pl = scenario.robot, scenario.planner
    margins = margins_of(scenario)
    wider = margins.widened(SEARCH_MARGIN)
    if np.any(coarse.slack(np.stack([q_a, q_b]), wider) < krrt.MIN_SLACK):
        wider = margins  # the ends themselves must be free
    lever = coarse.lever
    nodes, _ = krrt.rrt_connect(
        robot.chain, coarse.kernel_world, as_input(q_a), as_input(q_b), robot.lower,
        robot.upper, lever, np.array([wider.obstacle, wider.floor, wider.self]),
        float(wider.obstacle), RRT_STEP, RRT_NODES, RRT_ROUNDS, RRT_SHORTCUTS,
        int(np.random.default_rng([pl.seed, k]).integers(2**62)),
    )  # fmt: skip
    if len(nodes) == 0:
        return None
    rrt_vias = nodes[1:-1] if len(nodes) > 2 else 0.5 * (q_a + q_b)[None]
    V = min(len(rrt_vias), pl.max_via_points)
    seed = rrt_vias if len(rrt_vias) == V else _resample(nodes, V, lever)
    rng = np.random.default_rng([pl.seed, k, 99])
    x0 = seed.reshape(-1)
    lower = np.maximum(np.tile(robot.qlim[:, 0], V), x0 - POLISH_BOX)
    upper = np.minimum(np.tile(robot.qlim[:, 1], V), x0 + POLISH_BOX)
    init = np.clip(x0 + rng.normal(0.0, POLISH_JITTER, (max(2, pl.particles // 4), x0.size)),
                   lower, upper)  # fmt: skip
    init[0] = x0
    fit = _polyline_fitness(robot, coarse, q_a, q_b, V, margins.widened(SEARCH_MARGIN), 24)
    swarm = replace(POLISH, max_iterations=min(POLISH.max_iterations, pl.iterations))
    res = pso(fit, lower, upper, swarm, seed=rng, init=init, bounded=True)
    for vias in (res.position.reshape(V, robot.n), seed, rrt_vias):
        found = timed_free(np.vstack([q_a, vias, q_b]))
        if found is not None:
            return found, vias
    return None


def _summarise(name, robot, collision, margins, traj: Trajectory, q_wp, vias, wp_index):
    dense = dense_check(robot, collision, traj, margins)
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
        segment_clearance=_segment_minima(dense.clearance, dense.t, times),
        segment_slack=_segment_minima(dense.slack, dense.t, times),
        segment_range_violation=-_segment_minima(-dense.range_violation, dense.t, times),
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
    return solve_ik_batch(
        sc.robot, poses, weights=POSITION_ONLY, seed=sc.planner.seed, options=opts
    )


def plan(scenario: Scenario) -> PlanResult:
    """Plan the shortest and the obstacle-avoiding path for a scenario.

    Raises PlanningError for a waypoint out of reach or in collision (naming what it touches),
    or a segment no via points make free; the avoiding path returned keeps every margin at
    every dense sample and stays in the joint range.
    """
    t_start = time.perf_counter()
    timing = {}
    asked = scenario
    # Everything is planned inside the joint range narrowed by the joint margin.
    scenario = replace(
        scenario, robot=scenario.robot.with_joint_margin(scenario.planner.joint_margin)
    )
    robot = scenario.robot
    margins = margins_of(scenario)
    collision = CollisionModel.make(robot, scenario.obstacles)
    coarse = CollisionModel.make(robot, scenario.obstacles, iterations=20)
    _check_reach(scenario)
    order = visiting_order(scenario)
    t0 = time.perf_counter()
    ik = solve_waypoints(scenario, order, collision)
    timing["waypoint_ik"] = time.perf_counter() - t0
    q_wp = np.stack([r.q for r in ik])
    t0 = time.perf_counter()
    shortest_traj = shortest_trajectory(scenario, order, q_wp, collision)
    timing["shortest_path"] = time.perf_counter() - t0
    q_wp = shortest_traj.nodes  # Cartesian tracking may end on the same pose, other bits
    K = len(order) - 1
    t0 = time.perf_counter()
    shortest = _summarise(
        "shortest",
        robot,
        collision,
        margins,
        shortest_traj,
        q_wp,
        [np.empty((0, robot.n))] * K,
        np.arange(K + 1),
    )
    timing["checks"] = time.perf_counter() - t0

    t0 = time.perf_counter()

    replan = (shortest.segment_slack < 0.0) | (shortest.segment_range_violation > JOINT_RANGE_TOL)
    pieces = [
        assemble([shortest_traj.segments[k]], q_wp[k : k + 2], DENSE_DT, shortest_traj.kind, "stop")
        if not replan[k]
        else None
        for k in range(K)
    ]
    found = {
        k: avoid_segment(scenario, collision, coarse, q_wp[k], q_wp[k + 1], k)
        for k in range(K)
        if replan[k]
    }
    vias = [found[k][1] if k in found else np.empty((0, robot.n)) for k in range(K)]
    avoiding_traj = None
    if any(replan) and shortest_traj.via == "continuous":
        # Kept continuous segments move through their waypoints; a detour rests at its ends.
        # Joined as they are, the velocity would jump at every junction, so the whole path is
        # re-timed with continuous via velocities over every node; if that is not free, each
        # kept segment becomes a rest-to-rest quintic (re-planned too where that is not free).
        nodes = np.vstack(
            [q_wp[:1]] + [np.vstack([vias[k], q_wp[k + 1 : k + 2]]) for k in range(K)]
        )
        whole = joint_trajectory(
            nodes,
            robot.max_velocity,
            robot.max_acceleration,
            via="continuous",
            dt=DENSE_DT,
            joint_limits=robot.qlim,
            timing=scenario.timing,
        )
        if free_check(robot, collision, whole, margins).free:
            avoiding_traj = whole
        else:
            for k in range(K):
                if replan[k]:
                    continue
                stop = joint_trajectory(
                    q_wp[k : k + 2],
                    robot.max_velocity,
                    robot.max_acceleration,
                    dt=DENSE_DT,
                    joint_limits=robot.qlim,
                    timing=scenario.timing,
                )
                if free_check(robot, collision, stop, margins).free:
                    note = (
                        f"segment {k + 1}: a rest-to-rest quintic, so that it meets the detours "
                        "at rest"
                    )
                    pieces[k] = assemble(
                        [replace(stop.segments[0], note=note)], q_wp[k : k + 2], DENSE_DT
                    )
                else:
                    found[k] = avoid_segment(scenario, collision, coarse, q_wp[k], q_wp[k + 1], k)
                    vias[k] = found[k][1]
    if avoiding_traj is None:
        pieces = [found[k][0] if k in found else pieces[k] for k in range(K)]
        avoiding_traj = concatenate(pieces, via=scenario.via)
    wp_index = np.concatenate([[0], np.cumsum([len(v) + 1 for v in vias])])
    timing["avoiding_search"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    avoiding = _summarise(
        "avoiding", robot, collision, margins, avoiding_traj, q_wp, vias, wp_index
    )
    timing["checks"] += time.perf_counter() - t0
    if not avoiding.dense.free:  # cannot happen: each piece was checked
        raise PlanningError(
            f"{scenario.source}: internal: the avoiding path is not free (slack "
            f"{avoiding.dense.min_slack:.4f} m)"
        )
    return PlanResult(asked, order, ik, shortest, avoiding, time.perf_counter() - t_start, timing)
