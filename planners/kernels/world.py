"""The world query in compiled code: for each configuration, forward kinematics, the arm's
capsules, and the smallest signed distance of each kind (obstacles, the floor, the arm's own
links) with where it is, and the slack against the margins. This is the one rule planning's
"free" is computed by (:mod:`planners.validity`).

Shared callees are never handed literal constants (a literal ``True`` or ``0`` is its own type
to numba, and each type compiles the callee again): flags travel as arguments.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from planners.kernels import kernel
from planners.kernels.chain import frames_of, tool_frame
from planners.kernels.distance import capsule_obstacle, segment_segment


class World(NamedTuple):
    """What the arm can touch, as the kernels take it (built by
    :class:`planners.collision.CollisionModel`).

    Attributes:
        cap_frame: (C, 2) int, the chain frame (index into X_0 ... X_n) each capsule endpoint
            is fixed in.
        cap_point: (C, 2, 3) [m] the endpoints in those frames.
        radius: (C,) [m].
        shape: (O,) obstacle shape codes (planners.kernels.distance); position (O, 3) [m];
            rotation (O, 3, 3) world_R_obstacle; size (O, 3) [m] (unused entries 0);
            extent (O,) [m] the radius of a sphere about ``position`` that holds the obstacle.
        iterations: golden-section iterations for boxes and cylinders.
        floor_caps: (F,) capsules that collide with the floor plane z = floor_height [m].
        pairs: (P, 2) capsule pairs that collide with each other.
    """

    cap_frame: np.ndarray
    cap_point: np.ndarray
    radius: np.ndarray
    shape: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    size: np.ndarray
    extent: np.ndarray
    iterations: int
    floor_caps: np.ndarray
    floor_height: float
    pairs: np.ndarray


class Scratch(NamedTuple):
    """Working arrays of one world query (:func:`scratch`), reused from one configuration to
    the next: ``frames`` (n + 1, 4, 4), ``T`` (4, 4), capsule endpoints ``p0``, ``p1`` (C, 3),
    ``hint`` (2,) int64: the (capsule, obstacle) pair that was closest at the previous
    configuration (-1: none yet), measured first at the next; at the last configuration,
    ``pair`` (C, O) [m] each capsule and obstacle's distance, ``floor_at`` (F,) each floor
    capsule's and ``self_at`` (P,) each pair of the arm's own capsules' (exact, or a lower
    bound where it could not be the closest)."""

    frames: np.ndarray
    T: np.ndarray
    p0: np.ndarray
    p1: np.ndarray
    hint: np.ndarray
    pair: np.ndarray
    floor_at: np.ndarray
    self_at: np.ndarray


@kernel(entry=False)
def scratch(world, n):
    """A :class:`Scratch` for a chain of n joints in ``world``, with no hint."""
    hint = np.empty(2, dtype=np.int64)
    hint[0] = -1
    hint[1] = -1
    C, O = world.cap_frame.shape[0], world.shape.shape[0]
    return Scratch(np.empty((n + 1, 4, 4)), np.empty((4, 4)), np.empty((C, 3)),
                   np.empty((C, 3)), hint, np.empty((C, O)), np.empty(world.floor_caps.shape[0]),
                   np.empty(world.pairs.shape[0]))  # fmt: skip


@kernel(refcounts=False, entry=False)
def capsule_endpoints(world, frames, p0, p1):
    """World endpoints p0, p1 (C, 3) of every capsule from one configuration's frames (entries
    read one by one, never through slices)."""
    P = world.cap_point
    for c in range(world.cap_frame.shape[0]):
        f0, f1 = world.cap_frame[c, 0], world.cap_frame[c, 1]
        for j in range(3):
            p0[c, j] = (frames[f0, j, 0] * P[c, 0, 0] + frames[f0, j, 1] * P[c, 0, 1]
                        + frames[f0, j, 2] * P[c, 0, 2] + frames[f0, j, 3])  # fmt: skip
            p1[c, j] = (frames[f1, j, 0] * P[c, 1, 0] + frames[f1, j, 1] * P[c, 1, 1]
                        + frames[f1, j, 2] * P[c, 1, 2] + frames[f1, j, 3])  # fmt: skip


@kernel(refcounts=False, entry=False)
def _sphere_gap(p0, p1, i, j):
    """A lower bound of the distance between capsule axes i and j (rows of p0, p1 (C, 3)): the
    distance of their midpoints less both half lengths."""
    ha = 0.5 * math.sqrt((p1[i, 0] - p0[i, 0]) ** 2 + (p1[i, 1] - p0[i, 1]) ** 2
                         + (p1[i, 2] - p0[i, 2]) ** 2)  # fmt: skip
    hb = 0.5 * math.sqrt((p1[j, 0] - p0[j, 0]) ** 2 + (p1[j, 1] - p0[j, 1]) ** 2
                         + (p1[j, 2] - p0[j, 2]) ** 2)  # fmt: skip
    dx = 0.5 * (p0[i, 0] + p1[i, 0] - p0[j, 0] - p1[j, 0])
    dy = 0.5 * (p0[i, 1] + p1[i, 1] - p0[j, 1] - p1[j, 1])
    dz = 0.5 * (p0[i, 2] + p1[i, 2] - p0[j, 2] - p1[j, 2])
    return math.sqrt(dx * dx + dy * dy + dz * dz) - ha - hb


@kernel(refcounts=False, entry=False)
def arm_pose(chain, world, q, k, work):
    """Forward kinematics of configuration q[k] (q (m, n)) into ``work`` (a :class:`Scratch`):
    its frames, the tool frame T and every capsule's endpoints p0, p1."""
    frames_of(chain, q, k, work.frames)
    tool_frame(chain, work.frames, work.T)
    capsule_endpoints(world, work.frames, work.p0, work.p1)


@kernel(refcounts=False, entry=False)
def floor_distance(world, p0, p1, floor_at):
    """The smallest floor distance [m] of the capsules p0, p1 (C, 3) and its capsule (+inf
    without floor capsules); each floor capsule's distance into floor_at (F,)."""
    floor, floor_cap = np.inf, 0
    radii = world.radius
    for j in range(world.floor_caps.shape[0]):
        f = world.floor_caps[j]
        v = min(p0[f, 2], p1[f, 2]) - radii[f] - world.floor_height
        floor_at[j] = v
        if v < floor:
            floor, floor_cap = v, f
    return floor, floor_cap


@kernel(refcounts=False, entry=False)
def self_distance(world, p0, p1, limit, self_at):
    """The smallest distance [m] between the capsule pairs that collide, and its pair, exact
    below ``limit`` [m] (a pair whose bounding-sphere gap reaches min(limit, the smallest so
    far) is skipped; +inf without pairs); each pair's distance, or the lower bound it was
    skipped at, into self_at (P,)."""
    self_d, self_pair = np.inf, 0
    radii = world.radius
    for j in range(world.pairs.shape[0]):
        i0, i1 = world.pairs[j, 0], world.pairs[j, 1]
        r01 = radii[i0] + radii[i1]
        gap = _sphere_gap(p0, p1, i0, i1) - r01
        if gap >= min(self_d, limit):
            self_at[j] = gap
            continue
        v = segment_segment(
            p0[i0, 0], p0[i0, 1], p0[i0, 2], p1[i0, 0], p1[i0, 1], p1[i0, 2],
            p0[i1, 0], p0[i1, 1], p0[i1, 2], p1[i1, 0], p1[i1, 1], p1[i1, 2],
        ) - r01  # fmt: skip
        self_at[j] = v
        if v < self_d:
            self_d, self_pair = v, j
    return self_d, self_pair


@kernel(refcounts=False, entry=False)
def obstacle_distance(world, p0, p1, cutoff, limit, hint, pair):
    """The smallest obstacle distance [m] of the capsules p0, p1 (C, 3), its obstacle and its
    capsule; exact below min(cutoff, limit) [m] (``cutoff``: boxes and cylinders whose lower
    bound exceeds it return that bound; ``limit``: pairs that cannot come below it are not
    solved; +inf without obstacles).

    Each pair's value (exact, or a lower bound where it cannot be the closest) is written to
    ``pair`` (C, O). The pair in ``hint`` (2,) (capsule, obstacle; -1: none) is measured
    first, and ``hint`` is set to the closest pair: where consecutive configurations are near
    (a trajectory's samples, a line's steps) it is mostly the closest again, and its distance
    lets every other pair stop at its cheap lower bound. Which pair is measured first changes no result below
    min(cutoff, limit): the minimum is the same value, with the same pair (the first in the
    loop's order among equals)."""
    C, O = world.cap_frame.shape[0], world.shape.shape[0]
    obstacle, obstacle_index, obstacle_cap = np.inf, 0, 0
    radii = world.radius
    exact = min(cutoff, limit)
    hc, ho = hint[0], hint[1]
    hinted = np.inf
    if hc >= 0 and hc < C and ho < O:
        hinted = capsule_obstacle(
            p0[hc, 0], p0[hc, 1], p0[hc, 2], p1[hc, 0], p1[hc, 1], p1[hc, 2], radii[hc],
            world.shape, world.position, world.rotation, world.size, ho, world.iterations,
            exact,
        )  # fmt: skip
        if hinted > exact:  # perhaps a lower bound only: bounds nothing
            hinted, hc = np.inf, -1
    else:
        hc = -1
    for c in range(C):
        # The capsule's bounding sphere: its axis's middle, half its length plus its radius.
        mx, my, mz = 0.5 * (p0[c, 0] + p1[c, 0]), 0.5 * (p0[c, 1] + p1[c, 1]), 0.5 * (p0[c, 2] + p1[c, 2])
        ball = 0.5 * math.sqrt((p1[c, 0] - p0[c, 0]) ** 2 + (p1[c, 1] - p0[c, 1]) ** 2
                               + (p1[c, 2] - p0[c, 2]) ** 2) + radii[c]  # fmt: skip
        for o in range(O):
            if c == hc and o == ho:
                v = hinted
            else:
                below = min(exact, min(obstacle, hinted))
                # Two bounding spheres farther apart than ``below``: their gap is the pair's
                # lower bound, and the pair cannot be the closest (92 % of the search's
                # pairs in clutter), without its exact distance.
                dx, dy, dz = mx - world.position[o, 0], my - world.position[o, 1], mz - world.position[o, 2]
                d2 = dx * dx + dy * dy + dz * dz
                apart = below + ball + world.extent[o]  # the spheres must lie farther apart than this
                if apart < 0.0 or d2 > apart * apart * (1.0 + 1e-12):
                    v = math.sqrt(d2) - ball - world.extent[o]
                else:
                    v = capsule_obstacle(
                        p0[c, 0], p0[c, 1], p0[c, 2], p1[c, 0], p1[c, 1], p1[c, 2], radii[c],
                        world.shape, world.position, world.rotation, world.size, o,
                        world.iterations, below,
                    )  # fmt: skip
            pair[c, o] = v
            if v < obstacle:
                obstacle, obstacle_index, obstacle_cap = v, o, c
    if O > 0:
        hint[0], hint[1] = obstacle_cap, obstacle_index
    return obstacle, obstacle_index, obstacle_cap


class Parts(NamedTuple):
    """The parts of the arm whose distances bound how far a configuration certifies a motion:
    its capsules (their obstacle distance), its floor capsules (the floor's) and its pairs of
    capsules that collide (their own), X = C + F + P rows in that order; after a query, their
    distances are in its Scratch's ``pair``, ``floor_at`` and ``self_at``.

    Attributes:
        lever: (X, n) the rate [m per rad, or per m] at which joint i's motion can change each
            part's distance (``CollisionModel.part_lever``).
        moved: (X,) each part's bound over one motion (:func:`part_bounds`) [m].
    """

    lever: np.ndarray
    moved: np.ndarray


@kernel(entry=False)
def parts(lever):
    """:class:`Parts` with these rates (X, n), with their scratch."""
    return Parts(lever, np.empty(lever.shape[0]))


@kernel(refcounts=False, entry=False)
def part_bounds(pt, a, b):
    """Each part's motion bound [m] along the joint line from a to b (n,) into pt.moved:
    sum_i lever[x, i] |b_i - a_i| (:func:`motion_bound`, per part)."""
    for x in range(pt.lever.shape[0]):
        d = 0.0
        for i in range(a.shape[0]):
            d += pt.lever[x, i] * abs(a[i] - b[i])
        pt.moved[x] = d


@kernel(refcounts=False, entry=False)
def configuration_query(chain, world, q, k, margins, cutoff, slack_only, ceiling, work):
    """The world query of configuration q[k] (q (m, n)); ``work`` is a :class:`Scratch` (its
    hint: :func:`obstacle_distance`).

    Args:
        margins: (3,) [m] obstacle, floor and self margins (for the slack).
        cutoff: obstacle distances are exact below it (boxes and cylinders whose
            lower bound exceeds it return that bound).
        slack_only: only the slack need be exact: a pair that cannot lower the smallest slack
            so far (or ``ceiling`` [m], +inf for none) is skipped, so the per-kind minima may
            then be larger than the truth (never smaller). Without it every per-kind minimum is
            exact (a pair whose lower bound exceeds its kind's smallest so far is skipped,
            which changes no minimum).

    Returns:
        (obstacle [m], its obstacle, its capsule, floor [m], its capsule, self [m], its pair,
        slack [m], tool x, y, z [m]); +inf distances where there is nothing of a kind.
    """
    mo, mf, ms = margins[0], margins[1], margins[2]
    arm_pose(chain, world, q, k, work)
    p0, p1, T = work.p0, work.p1, work.T
    s = ceiling if slack_only else np.inf  # the smallest slack so far (or the ceiling)
    floor, floor_cap = floor_distance(world, p0, p1, work.floor_at)
    s = min(s, floor - mf)
    self_d, self_pair = self_distance(world, p0, p1, s + ms if slack_only else np.inf, work.self_at)
    s = min(s, self_d - ms)
    obstacle, obstacle_index, obstacle_cap = obstacle_distance(
        world, p0, p1, cutoff, s + mo if slack_only else np.inf, work.hint, work.pair
    )
    # The true slack, not the ceiling: min over the kinds' (possibly inexact above it) minima.
    slack = min(floor - mf, self_d - ms, obstacle - mo)
    return (obstacle, obstacle_index, obstacle_cap, floor, floor_cap, self_d, self_pair, slack,
            T[0, 3], T[1, 3], T[2, 3])  # fmt: skip


@kernel(nogil=True)
def query(chain, world, q, margins, cutoff, slack_only):
    """:func:`configuration_query` of every configuration q (m, n).

    Returns:
        obstacle (m,) [m], its obstacle (m,) and capsule (m,) index; floor (m,) [m] and its
        capsule (m,); self (m,) [m] and its pair (m,) index into world.pairs; slack (m,) [m] =
        min(obstacle - margins[0], floor - margins[1], self - margins[2]); tool positions
        (m, 3) [m].
    """
    m, n = q.shape
    obstacle, floor, self_d, slack = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    o_index, o_cap = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    f_cap, pair = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    tip = np.empty((m, 3))
    work = scratch(world, n)
    for k in range(m):
        (obstacle[k], o_index[k], o_cap[k], floor[k], f_cap[k], self_d[k], pair[k], slack[k],
         tip[k, 0], tip[k, 1], tip[k, 2]) = configuration_query(
            chain, world, q, k, margins, cutoff, slack_only, np.inf, work,
        )  # fmt: skip
    return obstacle, o_index, o_cap, floor, f_cap, self_d, pair, slack, tip


@kernel(refcounts=False, entry=False)
def motion_bound(lever, a, b):
    """sum_i lever_i |a_i - b_i| [m]: how far any point of the arm moves along the straight
    joint line from a to b (n,) at most (lever (n,): planners.kernels.rrt's certified motion)."""
    d = 0.0
    for i in range(a.shape[0]):
        d += lever[i] * abs(a[i] - b[i])
    return d


@kernel(refcounts=False, entry=False)
def reach(obstacle, floor, self_d, margins, ceiling):
    """How far [m of motion bound] a configuration certifies a joint line on either side (the
    search's penalty, :func:`path_violations`; the RRT-Connect bounds each part on its own),
    from its :func:`configuration_query` (slack only, under ``ceiling`` [m]; +inf for none):
    the smallest over the kinds of a lower bound of the kind's slack over the rate at which it
    can shrink with the motion bound (1 for an obstacle or the floor, 2 for a pair of the arm's
    own capsules, both of which move). The floor's slack is exact; the obstacles' returned
    distance is a lower bound (a pair the query did not solve returns a bound); the arm's own
    pairs are skipped where they cannot come below min(floor slack, ceiling), so theirs is
    exact only below that, and bounded by it above."""
    floor_slack = floor - margins[1]
    own = min(min(self_d - margins[2], floor_slack), ceiling)
    return min(min(floor_slack, obstacle - margins[0]), 0.5 * own)


# A sample whose reach from a neighbour exceeds this [m] is free without being measured: far above
# any rounding of the query, so that skipping it changes no bit.
SKIP_GUARD = 1e-9


@kernel(refcounts=False, entry=False)
def path_violations(chain, world, path, order, base_value, bound, mean_weight, max_weight,
                    margins, cutoff, slack_only, lever, ceiling, work, known, violation):  # fmt: skip
    """:func:`bounded_violations` of one path (N, n): its violations into ``violation`` (N,)
    (zeroed first; 0 where not taken), ``known`` (N,) scratch -> (done, lower, measured)."""
    N = path.shape[0]
    total, worst = 0.0, 0.0
    lower = base_value
    measured = 0
    for j in range(N):
        known[j] = -np.inf  # each sample's reach [m], or what is left of a neighbour's
        violation[j] = 0.0
    for j in order:
        left = -np.inf
        if j > 0 and known[j - 1] > SKIP_GUARD:
            left = known[j - 1] - motion_bound(lever, path[j], path[j - 1])
        if j + 1 < N and known[j + 1] > SKIP_GUARD:
            left = max(left, known[j + 1] - motion_bound(lever, path[j], path[j + 1]))
        if left > SKIP_GUARD:
            known[j] = left
            continue  # v = 0: nothing it adds, and the bound already held without it
        r = configuration_query(chain, world, path, j, margins, cutoff, slack_only, ceiling,
                                work)  # fmt: skip
        s = r[7]
        measured += 1
        known[j] = reach(r[0], r[3], r[5], margins, ceiling)
        v = max(-s, 0.0)
        violation[j] = v
        total += v
        worst = max(worst, v)
        lower = base_value + mean_weight * total / N + max_weight * worst
        if lower * (1.0 - 1e-12) >= bound:
            return False, lower, measured
    return True, lower, measured


@kernel(nogil=True)
def bounded_violations(chain, world, q, order, base_value, bound, mean_weight, max_weight,
                       margins, cutoff, slack_only, lever, ceiling):  # fmt: skip
    """The clearance penalty of the via-point search, stopping early per particle.

    q (L, N, n): N samples of each of L particles' paths. Each particle's violations
    v = max(-slack, 0) (the query's slack, exact wherever it is negative; ``slack_only`` is
    True, an argument so that the query compiles once) are taken at the samples in ``order``
    (N,) while base_value + mean_weight sum(v) / N + max_weight max(v), a lower bound of its
    fitness, stays below bound (L,) (with a 1e-12 relative guard).

    A sample next to one already taken (j - 1 or j + 1) is not measured where that one's
    :func:`reach` covers the motion bound between them (``lever`` (n,)): its violation is 0
    exactly. The query prunes the arm's own pairs at ``ceiling`` [m] (a larger one measures
    more pairs and certifies farther), and a skipped sample passes on what is left of the
    reach.

    Returns:
        violation (L, N) at the samples' own positions (0 where not taken), done (L,) whether
        every sample was taken, lower (L,): the lower bound where a particle stopped (>= its
        bound), else the last one, and measured (L,): at how many samples the query ran.
    """
    L, N, n = q.shape
    violation = np.zeros((L, N))
    done = np.ones(L, dtype=np.bool_)
    lower = np.empty(L)
    measured = np.zeros(L, dtype=np.int64)
    work = scratch(world, n)
    known = np.empty(N)
    for l in range(L):
        done[l], lower[l], measured[l] = path_violations(
            chain, world, q[l], order, base_value[l], bound[l], mean_weight, max_weight, margins,
            cutoff, slack_only, lever, ceiling, work, known, violation[l],
        )  # fmt: skip
    return violation, done, lower, measured


@kernel
def capsule_segments(chain, world, q):
    """World endpoints (m, C, 3) twice of every capsule for configurations q (m, n) (the same
    rule the query measures with)."""
    m, n = q.shape
    C = world.cap_frame.shape[0]
    p0 = np.empty((m, C, 3))
    p1 = np.empty((m, C, 3))
    frames = np.empty((n + 1, 4, 4))
    for k in range(m):
        frames_of(chain, q, k, frames)
        capsule_endpoints(world, frames, p0[k], p1[k])
    return p0, p1
