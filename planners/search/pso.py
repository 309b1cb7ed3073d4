"""``pso``: the paper's obstacle avoidance by PSO, over joint-space via points.

Joint space, because a rest-to-rest quintic is a straight line in joint space whatever its
timing, so a candidate's whole-arm geometry is a joint polyline that is evaluated for every
particle at once with one forward-kinematics pass and one distance pass (a Cartesian candidate
would need sequential IK per sample per particle). Fitness (:func:`polyline_fitness`) = tool
path length [m] + TIME_WEIGHT x the polyline's stop-mode duration [s] + 10 x (mean margin
violation [m]) + 1000 x (worst violation [m]); a candidate is accepted only if its final,
densely sampled trajectory keeps every margin everywhere and no sample leaves the joint range.

The swarm starts from a free path: the certified RRT-Connect's (:mod:`planners.search.rrt`,
with the search margin, else with the narrow one), whose via points (resampled to at most
``max_via_points``) seed a small constriction swarm (POLISH) that shortens the path under the
fitness within +-POLISH_BOX of them. The first free of (the swarm's answer, its seed, the RRT's
own nodes) is taken. Where none of them times free, the swarm searches alone, as the paper's
method does (:func:`swarm_alone`; also the method ``swarm``): 1, then 2 ... ``max_via_points``
via points, first in a box around the straight joint line, then in the whole joint range, each
by a fast swarm (SEARCH_SWARM) and, where its answer is not free, a patient one.

Where the RRT-Connect finds no path at all (both its tries, 22,000 rounds), the segment fails
at once: the swarm alone searches a smaller space (``max_via_points`` via points at most, 2 by
default, and the search margin, more clearance than the RRT's narrow one), and on 960 unseen
scenes (seeds 5353, 7171, 7272, 8484 and 9191, every family, both arms) it found none of the 8
such segments, after 1.4-6.2 s each.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planners.pso import PSOOptions, constriction, pso
from planners.quintic import rest_to_rest_duration
from planners.search.base import SEARCH_MARGIN, SegmentSearch, register
from planners.search.rrt import FIRST_ROUNDS, ROUNDS, narrow_nodes
from planners.validity import Validity

LOCAL_MARGIN = 0.75  # [rad] around the segment's joint range, for the first swarm-only search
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
# The swarm that shortens the RRT's path: few particles, a box of +-POLISH_BOX [rad] around its
# via points, POLISH_JITTER [rad] around them at the start, and a short stall rule (6
# iterations, 1 mm of fitness): it starts from a free path, so it only has to shorten it.
POLISH = PSOOptions(**constriction(), particles=12, max_iterations=40, stall_iterations=6,
                    stall_tol=1e-3)  # fmt: skip
POLISH_BOX = 0.3
POLISH_JITTER = 0.05
# Samples per polyline segment in the polish's penalty (the swarm alone takes 24, then 64): the
# polish starts from a free path and its answer is checked densely like every other, so coarser
# samples cost only where that check sends it back to its seed. Measured on seeds 31 and 41's
# families against 24: planning -8 % on each, tool length +0.2 % and +0.1 % on average.
POLISH_SAMPLES = 16


def polyline_fitness(robot, coarse: Validity, q_a, q_b, n_via: int, samples: int):
    """PSO fitness over flattened via points X (P, n_via * n) -> (P,): tool path length [m] +
    TIME_WEIGHT x the stop-mode duration + penalties on the shortfall of ``coarse``'s margins at
    the samples. ``fitness(X, bound)``: a particle whose lower bound (its tool chord through
    the nodes, then its sampled length, each with the time) reaches its bound (P,) (its
    personal best) cannot win, so the rest is not computed and that lower bound is returned
    (the bounded protocol of :func:`planners.pso.swarm_batch`). Compiled:
    :meth:`planners.collision.CollisionModel.polyline_fitness`, the same bits as
    :func:`polyline_fitness_numpy`."""
    world, margins = coarse.world, coarse.margins
    s, order, time_cost = _fitness_parts(robot, q_a, q_b, n_via, samples)

    def fitness(X: np.ndarray, bound: np.ndarray) -> np.ndarray:
        return world.polyline_fitness(q_a, q_b, X, s, time_cost(X), bound, order, PENALTY,
                                      margins, cutoff=margins.obstacle)  # fmt: skip

    return fitness


def _fitness_parts(robot, q_a, q_b, n_via: int, samples: int):
    """The fitness's sample fractions (samples,), the order its penalty takes the samples in
    (the V + 1 segments' middles first, q_b last), and its time cost X (P, n_via * n) -> (P,)
    [m]: TIME_WEIGHT x the polyline's stop-mode duration, exactly as joint_trajectory will
    time it."""
    n = robot.n
    s = np.linspace(0.0, 1.0, samples, endpoint=False)
    k = np.arange((n_via + 1) * samples + 1)
    order = np.argsort(np.abs(k % samples - samples / 2) + (k == k[-1]) * samples, kind="stable")
    limits = robot.limits

    def time_cost(X: np.ndarray) -> np.ndarray:
        P = X.shape[0]
        nodes = np.concatenate(
            [np.broadcast_to(q_a, (P, 1, n)), X.reshape(P, n_via, n), np.broadcast_to(q_b, (P, 1, n))],
            axis=1,
        )  # (P, V+2, n)
        return TIME_WEIGHT * rest_to_rest_duration(nodes[:, 1:] - nodes[:, :-1], limits).sum(axis=1)

    return s, order, time_cost


def polyline_fitness_numpy(robot, coarse: Validity, q_a, q_b, n_via: int, samples: int):
    """:func:`polyline_fitness` composed of NumPy operations and the world's batched queries:
    the reference the compiled fitness is tested against, bit for bit."""
    n = robot.n
    world, margins = coarse.world, coarse.margins
    s, order, time_cost_of = _fitness_parts(robot, q_a, q_b, n_via, samples)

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
        time_cost = time_cost_of(X)
        # Coarse to fine, each stage a lower bound of the next: the tool's chord through the
        # nodes (the sampled tool path passes through them), the sampled tool path, then the
        # clearance penalties. A particle leaves once its bound reaches its personal best.
        tips = world.tool_positions(nodes.reshape(-1, n)).reshape(P, -1, 3)
        chord = np.linalg.norm(np.diff(tips, axis=1), axis=-1).sum(axis=1) + time_cost
        value = chord
        live = np.flatnonzero(chord * (1.0 - 1e-12) < bound)  # rounding cannot reorder these
        if live.size == 0:
            return value
        L = live.size
        a, b = a[live], b[live]
        q = a[:, :, None, :] + s[None, None, :, None] * (b - a)[:, :, None, :]  # (L, V+1, S, n)
        q = np.concatenate([q.reshape(L, -1, n), np.broadcast_to(q_b, (L, 1, n))], axis=1)
        ee = world.tool_positions(q.reshape(-1, n)).reshape(L, -1, 3)
        value[live] = np.linalg.norm(np.diff(ee, axis=1), axis=-1).sum(axis=1) + time_cost[live]
        todo = np.flatnonzero(value[live] < bound[live])
        if todo.size:
            # The clearance penalties, each particle's samples middles first (where detours
            # graze), stopping once its penalty lower bound reaches its personal best; a
            # particle that takes every sample gets the same bits as from all at once.
            i = live[todo]
            violation, done, lower, _ = world.bounded_violations(
                q[todo], order, value[i], bound[i], PENALTY, margins, cutoff=margins.obstacle
            )
            full, j = violation[done], i[done]
            value[j] = value[j] + PENALTY[0] * full.mean(axis=1) + PENALTY[1] * full.max(axis=1)
            value[i[~done]] = lower[~done]
        return value

    return fitness


def _resample(nodes: np.ndarray, count: int, lever: np.ndarray) -> np.ndarray:
    """``count`` points (count, n) evenly spaced along the polyline ``nodes`` (lever-weighted
    length), its ends excluded."""
    steps = (np.abs(np.diff(nodes, axis=0)) * lever).sum(axis=1)
    at = np.concatenate([[0.0], np.cumsum(steps)])
    want = at[-1] * np.arange(1, count + 1) / (count + 1)
    return np.stack([np.interp(want, at, nodes[:, j]) for j in range(nodes.shape[1])], axis=1)


def seeded(problem: SegmentSearch, nodes: np.ndarray):
    """The swarm seeded by the RRT-Connect's path ``nodes`` (k, n) from q_a to q_b (module
    docstring) -> (trajectory, vias), or None where nothing it led to is free."""
    robot, pl = problem.robot, problem.scenario.planner
    q_a, q_b = problem.q_a, problem.q_b
    lever = problem.coarse.world.lever
    rrt_vias = nodes[1:-1] if len(nodes) > 2 else problem.straight_line()[1:2]
    V = min(len(rrt_vias), pl.max_via_points)
    seed = rrt_vias if len(rrt_vias) == V else _resample(nodes, V, lever)
    rng = np.random.default_rng([pl.seed, problem.k, 99])
    x0 = seed.reshape(-1)
    lower = np.maximum(np.tile(robot.qlim[:, 0], V), x0 - POLISH_BOX)
    upper = np.minimum(np.tile(robot.qlim[:, 1], V), x0 + POLISH_BOX)
    swarm = replace(POLISH, max_iterations=min(POLISH.max_iterations, pl.iterations))
    rows = min(swarm.particles, max(2, pl.particles // 4))
    init = np.clip(x0 + rng.normal(0.0, POLISH_JITTER, (rows, x0.size)), lower, upper)
    init[0] = x0
    fit = polyline_fitness(robot, problem.coarse.widened(SEARCH_MARGIN), q_a, q_b, V,
                           POLISH_SAMPLES)  # fmt: skip
    res = pso(fit, lower, upper, swarm, seed=rng, init=init, bounded=True)
    for vias in (res.position.reshape(V, robot.n), seed, rrt_vias):
        found = problem.timed(np.vstack([q_a, vias, q_b]))
        if found is not None:
            return found, vias
    return None


def swarm_alone(problem: SegmentSearch):
    """The paper's search without a seed (module docstring) -> (trajectory, vias) or None."""
    robot, pl = problem.robot, problem.scenario.planner
    q_a, q_b, n = problem.q_a, problem.q_b, problem.robot.n
    wider = problem.coarse.widened(SEARCH_MARGIN)
    for n_via in range(1, pl.max_via_points + 1):
        # Warm starts: the straight joint line's evenly spaced points, nudged apart.
        frac = np.arange(1, n_via + 1) / (n_via + 1)
        line = (q_a + frac[:, None] * (q_b - q_a)).reshape(-1)
        rng = np.random.default_rng([pl.seed, problem.k, n_via])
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
            fit = polyline_fitness(robot, wider, q_a, q_b, n_via, samples)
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
                found = problem.timed(np.vstack([q_a, vias, q_b]))
                if found is not None:
                    return found, vias
                init = np.vstack([res.position, init[1:]])
    return None


def _swarm_failure(problem: SegmentSearch):
    return problem.failure(
        f"with up to {problem.scenario.planner.max_via_points} via points (try more "
        "planner.particles / planner.iterations, or move an obstacle)"
    )


@register
class PSO:
    """The RRT-seeded swarm, then the swarm alone where the RRT's path did not time free
    (module docstring)."""

    name = "pso"

    def available(self) -> str | None:
        return None

    def search(self, problem: SegmentSearch):
        nodes = narrow_nodes(problem)
        if nodes is None:
            # The straight joint line, timed and checked as the avoiding path would be: free
            # only where it keeps the margins but not the RRT's extra clearance; otherwise what
            # blocks it is what the message names.
            line = problem.straight_line()
            found = problem.timed(line)
            if found is not None:
                return found, line[1:2]
            raise problem.failure(
                f"from the RRT-Connect (none in {FIRST_ROUNDS} + {ROUNDS} rounds: move an "
                "obstacle or a waypoint)"
            )
        found = seeded(problem, nodes) or swarm_alone(problem)
        if found is None:
            raise _swarm_failure(problem)
        return found


@register
class Swarm:
    """The paper's search alone, without the RRT-Connect (:func:`swarm_alone`)."""

    name = "swarm"

    def available(self) -> str | None:
        return None

    def search(self, problem: SegmentSearch):
        found = swarm_alone(problem)
        if found is None:
            raise _swarm_failure(problem)
        return found
