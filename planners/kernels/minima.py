"""A trajectory's smallest distances per segment in compiled code, by branch and bound over its
samples: the dense check of a planned path (:meth:`planners.collision.CollisionModel.minima`),
the same bits as the world query (:mod:`planners.kernels.world`) at every sample."""

from __future__ import annotations

import numpy as np

from planners.kernels import kernel
from planners.kernels.distance import capsule_obstacle
from planners.kernels.world import (
    SKIP_GUARD,
    arm_pose,
    configuration_query,
    floor_distance,
    obstacle_distance,
    scratch,
    self_distance,
)


@kernel(refcounts=False, entry=False)
def _keep(best, at, s, c, v, j):
    """best[s, c], at[s, c] = v, j where v is smaller (or as small, at an earlier sample)."""
    if v < best[s, c] or (v == best[s, c] and j < at[s, c]):
        best[s, c], at[s, c] = v, j


@kernel(refcounts=False, entry=False)
def _capsule_minima(pair, near, j):
    """near[j, c] = min over obstacles of pair[c, :] (C, O)."""
    for c in range(pair.shape[0]):
        v = np.inf
        for o in range(pair.shape[1]):
            v = min(v, pair[c, o])
        near[j, c] = v


@kernel(refcounts=False, entry=False)
def _may_reach(near, anchor, lever, moving, q, j, target, tol):
    """Whether some moving capsule's obstacle distance at sample j could be at most ``target``
    + ``tol`` [m], from its distance at sample ``anchor`` (near (m, C)) less its motion bound
    (lever (C, n)); the capsules no joint moves (``moving`` (C,) False) are left to the caller."""
    for c in range(near.shape[1]):
        if not moving[c]:
            continue
        bound = 0.0
        for i in range(q.shape[1]):
            bound += lever[c, i] * abs(q[j, i] - q[anchor, i])
        if near[anchor, c] - bound <= target + tol:
            return True
    return False


@kernel(refcounts=False, entry=False)
def _posed(world, p0, p1, limit, floor_at, self_at):
    """The smallest floor and self distances of one posed sample (capsules p0, p1 (C, 3); the
    arm's own pairs exact below ``limit``), keeping each floor capsule's distance in floor_at
    (F,) and each pair's, or the lower bound it was skipped at, in self_at (P,): the anchor of
    :func:`_above`."""
    return floor_distance(world, p0, p1, floor_at)[0], self_distance(world, p0, p1, limit, self_at)[0]


@kernel(refcounts=False, entry=False)
def _above(at, lever, q, j, posed, limit):
    """Whether every part's distance at sample j stays above ``limit`` [m] by its lower bound
    from the posed sample ``posed``: at[k] (its distance there) less sum_i lever[k, i] |dq_i|
    (:attr:`planners.collision.CollisionModel.floor_lever`, ``pair_lever``); stops at the
    first part that may not (where a sample must be posed, that is mostly the first)."""
    for k in range(lever.shape[0]):
        b = 0.0
        for i in range(q.shape[1]):
            b += lever[k, i] * abs(q[j, i] - q[posed, i])
        if at[k] - b <= limit:
            return False
    return True


@kernel(nogil=True)
def trajectory_minima(chain, world, q, segment, K, lever, floor_lever, pair_lever, margins, slack_only,
                      stride, tol):  # fmt: skip
    """Exact per-segment minima of the world query over a trajectory's samples q (m, n),
    solving the obstacles (the costly part: golden-section searches) only at the samples that
    could hold a minimum (branch and bound on certified motion).

    The capsules fixed in the base keep the same obstacle distances, measured once. Between
    two configurations no point of capsule c moves more than ``sum_i lever[c, i] |dq_i|`` (the
    bound :mod:`planners.kernels.rrt` certifies its edges with, per capsule), so its distances
    to an obstacle change by no more than that; its floor distance and a pair of the arm's own
    capsules' distance change by no more than ``floor_lever``'s and ``pair_lever``'s sums,
    which leave out what cannot change them. A first pass measures every ``stride``-th sample
    whole (and the last), which bounds each minimum from above; the second walks the samples
    in order. A sample is posed (its forward kinematics, its exact floor and self distances)
    only where their lower bounds from the last posed sample do not exceed, by more than
    SKIP_GUARD, what its segment's minima could still be; its obstacles are solved only where
    their lower bound from the last sample solved does not exceed it by more than ``tol`` [m]
    (the query's own error: its golden-section bracket). A sample left out therefore cannot
    hold a smaller value: the minima, and the first sample holding each, are those of
    measuring every sample.

    Args:
        segment: (m,) int64, nondecreasing: the segment (0 ... K - 1) each sample belongs to.
        lever: (C, n) the motion bound's weights per capsule
            (planners.collision.CollisionModel.capsule_lever); floor_lever (F, n) per floor
            capsule, pair_lever (P, n) per pair (CollisionModel.floor_lever, pair_lever).
        margins: (3,) [m] obstacle, floor and self margins (used with slack_only).
        slack_only: minimise only the slack (min over kinds of distance - margin), as the
            query computes it; else the obstacle, floor and self distances.

    Returns:
        best (K, 3) [m]: per segment the smallest obstacle, floor and self distance (slack_only:
        the slack in column 0, the other columns +inf); at (K, 3) int64: the first sample
        holding each (-1 where a kind has nothing); the number of samples whose obstacles were
        solved, and the number posed.
    """
    m, n = q.shape
    C, O = world.cap_frame.shape[0], world.shape.shape[0]
    F, P = world.floor_caps.shape[0], world.pairs.shape[0]
    mo, mf, ms = margins[0], margins[1], margins[2]
    best = np.full((K, 3), np.inf)
    at = np.full((K, 3), -1, dtype=np.int64)
    # Where solved: each capsule's smallest obstacle distance (exact, or a lower bound where it
    # could not be the smallest).
    near = np.full((m, C), np.inf)
    solved = np.zeros(m, dtype=np.bool_)
    work = scratch(world, n)
    if m == 0:
        return best, at, 0, 0
    # The last posed sample's floor distance per floor capsule and distance (or lower bound)
    # per pair of the arm's own capsules: the scratch's (the walk queries nothing else).
    floor_at, self_at = work.floor_at, work.self_at
    # The capsules no joint moves (fixed in the base, a row of zero levers): the same
    # endpoints, so the same distances, everywhere.
    moving = np.zeros(C, dtype=np.bool_)
    for c in range(C):
        for i in range(n):
            moving[c] = moving[c] or lever[c, i] > 0.0
    still = np.inf
    if O > 0:
        zero = q.shape[0] - q.shape[0]  # 0, as a variable (a literal compiles arm_pose again)
        arm_pose(chain, world, q, zero, work)
        for c in range(C):
            if not moving[c]:
                for o in range(O):
                    still = min(still, capsule_obstacle(
                        work.p0[c, 0], work.p0[c, 1], work.p0[c, 2], work.p1[c, 0],
                        work.p1[c, 1], work.p1[c, 2], world.radius[c], world.shape,
                        world.position, world.rotation, world.size, o, world.iterations, np.inf,
                    ))  # fmt: skip
    # best's columns and the first anchor, as variables: literal constants would compile _keep
    # once per column and _may_reach twice (~1 s of a first run)
    obstacle_col = m - m
    floor_col, self_col = obstacle_col + 1, obstacle_col + 2
    first = np.arange(0, m, max(1, stride))
    count = 0  # the samples posed (forward kinematics)
    for r in range(first.shape[0] + 1):
        j = first[r] if r < first.shape[0] else m - 1
        if solved[j]:
            continue
        out = configuration_query(chain, world, q, j, margins, np.inf, slack_only, np.inf, work)
        _capsule_minima(work.pair, near, j)
        solved[j] = True
        count += 1
        if slack_only:
            _keep(best, at, segment[j], obstacle_col, out[7], j)
        else:
            _keep(best, at, segment[j], obstacle_col, out[0], j)
            _keep(best, at, segment[j], floor_col, out[3], j)
            _keep(best, at, segment[j], self_col, out[5], j)
    anchor = obstacle_col  # 0: the last sample whose obstacles were solved
    posed = anchor  # the last sample posed: samples 0 and every solved one
    arm_pose(chain, world, q, posed, work)
    _posed(world, work.p0, work.p1, np.inf, floor_at, self_at)
    count += 1
    for j in range(1, m):
        if solved[j]:
            anchor = posed = j
            arm_pose(chain, world, q, j, work)
            _posed(world, work.p0, work.p1, np.inf, floor_at, self_at)
            count += 1
            continue
        s = segment[j]
        # Left unposed where neither its self nor its floor distances can come below the
        # segment's minima so far (slack_only: the slack's, plus each kind's margin), nor its
        # obstacles (as below). A kind the arm has none of never holds a new minimum.
        if slack_only:
            low = best[s, 0] + SKIP_GUARD
            far = (still - mo > low and _above(self_at, pair_lever, q, j, posed, low + ms)
                   and _above(floor_at, floor_lever, q, j, posed, low + mf))  # fmt: skip
            target = best[s, 0] + mo
        else:
            far = ((P == 0 or _above(self_at, pair_lever, q, j, posed, best[s, 2] + SKIP_GUARD))
                   and (F == 0 or _above(floor_at, floor_lever, q, j, posed, best[s, 1] + SKIP_GUARD)))  # fmt: skip
            target = best[s, 0]
        if far and not (O > 0 and _may_reach(near, anchor, lever, moving, q, j, target, tol)):
            if not slack_only:
                _keep(best, at, s, obstacle_col, still, j)  # no moving capsule comes nearer
            continue
        arm_pose(chain, world, q, j, work)
        posed = j
        count += 1
        # The arm's own pairs only where they could hold a new minimum: exact below the
        # segment's smallest so far (slack_only: of the slack, plus the self margin), plus
        # SKIP_GUARD so that no rounding of the sum can leave out a pair that would.
        below = best[s, 0] + ms if slack_only else best[s, 2]
        floor, self_d = _posed(world, work.p0, work.p1, below + SKIP_GUARD, floor_at, self_at)
        rest = min(floor - mf, self_d - ms, still - mo)  # the slack but for moving capsules
        if slack_only:
            target = min(best[s, 0], rest) + mo  # obstacles matter only below this
        else:
            _keep(best, at, s, floor_col, floor, j)
            _keep(best, at, s, self_col, self_d, j)
            target = best[s, 0]
        if O > 0 and _may_reach(near, anchor, lever, moving, q, j, target, tol):
            v = obstacle_distance(world, work.p0, work.p1, np.inf, target + tol, work.hint,
                                  work.pair)[0]  # fmt: skip
            _capsule_minima(work.pair, near, j)
            solved[j] = True
            anchor = j
            if not slack_only:
                _keep(best, at, s, obstacle_col, v, j)
            else:
                rest = min(rest, v - mo)
        elif not slack_only:
            _keep(best, at, s, obstacle_col, still, j)  # the moving capsules are farther than the minimum
        if slack_only:
            _keep(best, at, s, obstacle_col, rest, j)
    measured = 0
    for j in range(m):
        measured += solved[j]
    return best, at, measured, count
