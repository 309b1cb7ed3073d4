"""A compiled joint-space RRT-Connect with path shortcutting, whose every edge is certified free
by conservative advancement (the avoiding path's first stage, planners.search).

Certified motion. Along a straight joint line, any point of the arm moves by at most
``sum_i lever_i |dq_i|`` (``lever``: for a revolute joint, the sum of the translations of the
fixed transforms from it to the end of the chain, which bounds the distance of every capsule
point from its axis; 1 for a prismatic joint), and each capsule by at most its own sum
(``CollisionModel.capsule_lever``). A capsule's distance to an obstacle changes by at most its
own bound; its floor distance and a pair of the arm's capsules' distance by at most theirs
(``floor_lever``, ``pair_lever``: without the joints that cannot change them; the three
together: :class:`planners.kernels.world.Parts`). So where each of a configuration's capsules,
floor capsules and pairs keeps a slack (its distance less the margin) of s_x > 0, the line is
free for a fraction min_x s_x / B_x of it on both sides (B_x: x's bound over the whole line):
its reach. The check splits the line until the reaches of its points cover it
(:func:`certified`). This certifies the whole line, not samples of it, down to intervals of
MIN_STEP; a slack below MIN_SLACK [m] counts as blocked. Measured on configurations of seed
5151's clutter and shelf plans: each part's own bound gives a reach 2.3-3.0x (median) the one
bound for all of them (the smallest slack over the largest lever, halved for the arm's own
pairs), and the RRT-Connect took a third less time.

RRT-Connect (Kuffner and LaValle 2000): two trees from the ends; each round a random
configuration in the box (drawn in the box widened by FACE of each joint's range on both sides,
then clipped to it, so that about 1 draw in 6 per joint lies on a face of the box: a detour
that only exists with a joint at its limit, over a shelf's top, is otherwise a set of measure
zero the trees never reach) extends one tree by at most ``step`` (in the lever-weighted L1
metric, metres of motion bound) and the other tree is grown greedily towards the new node; the trees
swap roles every round. Shortcutting, as OMPL's ``PathSimplifier`` does: random pairs of points
along the path joined by a certified line, then nodes removed where their neighbours connect.
Randomness comes from a xorshift64* stream seeded by ``seed``: the same seed, the same bits.
"""

from __future__ import annotations

import numpy as np

from planners.kernels import kernel
from planners.kernels.world import configuration_query, motion_bound, part_bounds, parts, scratch

MIN_SLACK = 0.0  # [m]
# Near contact the certified step shrinks with the slack; below this step [m of motion bound]
# the walk samples instead (the search keeps SEARCH_MARGIN more than the margins, and the
# final path is checked densely).
MIN_STEP = 0.01
TRAPPED, ADVANCED, REACHED = 0, 1, 2
# The random configurations' share of the box's faces (module docstring). Measured on the
# families of seeds 31 and 41 (240 scenes): the Puma shelf scenes' slowest plans 7.8 -> 3.7 s
# and 7.4 -> 5.8 s (the RRT-Connect reached paths along joint 2's limit that it had missed in
# 20,000 rounds), every other family's median within 10 %.
FACE = 0.1


@kernel(refcounts=False, entry=False)
def _uniform(state):
    """The next double in [0, 1) of a xorshift64* stream (state: (1,) uint64, in place)."""
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@kernel(refcounts=False, entry=False)
def _clearance(chain, world, q, k, margins, cutoff, work, pt):
    """(slack [m], reach [fraction of the line]) of configuration q[k] (q (m, n)) on the line
    whose parts' bounds pt.moved holds (:func:`planners.kernels.world.part_bounds`): the slack
    as the world query computes it (slack only, the same bits), and the reach from each part's
    slack (module docstring)."""
    slack_only = q.shape[0] >= 0  # True, as a variable (configuration_query compiles once)
    out = configuration_query(chain, world, q, k, margins, cutoff, slack_only, np.inf, work)
    # Each part's slack (its distance, or the lower bound the query left it at, less its
    # margin) over its bound: the parts in Parts' order, capsules, floor capsules, pairs.
    r = np.inf
    C, O, F = work.pair.shape[0], work.pair.shape[1], work.floor_at.shape[0]
    for c in range(C):
        if pt.moved[c] > 0.0:
            near = np.inf
            for o in range(O):
                near = min(near, work.pair[c, o])
            r = min(r, (near - margins[0]) / pt.moved[c])
    for f in range(F):
        if pt.moved[C + f] > 0.0:
            r = min(r, (work.floor_at[f] - margins[1]) / pt.moved[C + f])
    for j in range(work.self_at.shape[0]):
        if pt.moved[C + F + j] > 0.0:
            r = min(r, (work.self_at[j] - margins[2]) / pt.moved[C + F + j])
    return out[7], r


@kernel(refcounts=False, entry=False)
def _clearance_at(chain, world, a, b, t, margins, cutoff, line, work, pt):
    """:func:`_clearance` at a + t (b - a) (line (1, n): scratch)."""
    row = a.shape[0] - a.shape[0]  # 0, as a variable
    for i in range(a.shape[0]):
        line[row, i] = a[i] + t * (b[i] - a[i])
    return _clearance(chain, world, line, row, margins, cutoff, work, pt)


@kernel(refcounts=False, entry=False)
def queue_rows(bound):
    """Rows :func:`certified`'s queue needs for a line of motion bound ``bound`` [m]."""
    return 4 * (int(bound / MIN_STEP) + 2)


@kernel(refcounts=False, entry=False)
def certified(chain, world, a, b, lever, margins, cutoff, line, work, queue, pt):
    """Whether the straight joint line from a to b (n,) is free everywhere (module docstring);
    line (1, n), work (a world Scratch), queue (rows, 4) and pt (the arm's
    :class:`~planners.kernels.world.Parts`) are scratch.

    A point certifies the line within its reach (:func:`_clearance`) [fraction of the line]
    on both sides, so an interval between two measured points is free once their reaches
    together cover it. Intervals are split at their middles breadth first: a blocked line is
    mostly found at its first few points, a free one certified with about one point per
    reach. An interval shorter than MIN_STEP [m of motion bound, ``lever`` (n,)] whose ends
    are free counts as free."""
    bound = motion_bound(lever, a, b)  # of the whole line [m]
    part_bounds(pt, a, b)
    s0, r0 = _clearance_at(chain, world, a, b, 0.0, margins, cutoff, line, work, pt)
    if s0 < MIN_SLACK:
        return False
    if bound <= 0.0:
        return True
    s1, r1 = _clearance_at(chain, world, a, b, 1.0, margins, cutoff, line, work, pt)
    if s1 < MIN_SLACK:
        return False
    # A queue of intervals (t0, t1, reach at t0, reach at t1), breadth first; it never holds
    # more than twice the leaves of the split down to MIN_STEP: queue_rows(bound) rows. The
    # callers' queue has rows for any line in their box; a longer one is not certified.
    if queue_rows(bound) > queue.shape[0]:
        return False
    head, tail = 0, 1
    queue[0, 0], queue[0, 1], queue[0, 2], queue[0, 3] = 0.0, 1.0, r0, r1
    while head < tail:
        t0, t1, ra, rb = queue[head, 0], queue[head, 1], queue[head, 2], queue[head, 3]
        head += 1
        if ra + rb >= t1 - t0 or bound * (t1 - t0) <= MIN_STEP:
            continue
        tm = 0.5 * (t0 + t1)
        sm, rm = _clearance_at(chain, world, a, b, tm, margins, cutoff, line, work, pt)
        if sm < MIN_SLACK:
            return False
        queue[tail, 0], queue[tail, 1], queue[tail, 2], queue[tail, 3] = t0, tm, ra, rm
        queue[tail + 1, 0], queue[tail + 1, 1], queue[tail + 1, 2], queue[tail + 1, 3] = (
            tm, t1, rm, rb)  # fmt: skip
        tail += 2
    return True


@kernel(refcounts=False, entry=False)
def _extend(chain, world, nodes, parent, count, target, step, lever, margins, cutoff, q_new,
            line, work, queue, start, pt):  # fmt: skip
    """Grow the tree (nodes (cap, n), parent (cap,), count (1,)) from its node nearest to
    target by at most ``step``; returns TRAPPED, ADVANCED or REACHED (target added).

    ``start`` >= 0 names that node: after an ADVANCED step towards the same target, the node
    it added is the nearest (it lies ``step`` closer than the nearest before, in the metric the
    step is measured in), so growing on towards it needs no search (-1: search)."""
    n = nodes.shape[1]
    if count[0] >= nodes.shape[0]:
        return TRAPPED
    best, near = np.inf, 0
    if start >= 0:
        near = start
        best = motion_bound(lever, nodes[near], target)
    else:
        for k in range(count[0]):  # entries read one by one, each distance left once too far
            d = 0.0
            for i in range(n):
                d += lever[i] * abs(nodes[k, i] - target[i])
                if d >= best:
                    break
            if d < best:
                best, near = d, k
    reached = best <= step
    f = 1.0 if reached else step / best
    for i in range(n):
        q_new[i] = nodes[near, i] + f * (target[i] - nodes[near, i])
    if not certified(chain, world, nodes[near], q_new, lever, margins, cutoff, line, work, queue,
                     pt):  # fmt: skip
        return TRAPPED
    k = count[0]
    for i in range(n):
        nodes[k, i] = q_new[i]
    parent[k] = near
    count[0] = k + 1
    return REACHED if reached else ADVANCED


@kernel(refcounts=False, entry=False)
def _branch(nodes, parent, last, out, first):
    """Copy the branch from node ``last`` to the root into out[first:] (root last); returns its
    length."""
    k, m = last, 0
    while True:
        for i in range(nodes.shape[1]):
            out[first + m, i] = nodes[k, i]
        m += 1
        if k == 0:
            return m
        k = parent[k]


@kernel(nogil=True)
def rrt_connect(chain, world, q_a, q_b, lower, upper, lever, part_lever, margins, cutoff, step,
                max_nodes, max_rounds, shortcuts, seed):  # fmt: skip
    """A certified-free joint path from q_a to q_b (n,) inside [lower, upper]: -> (nodes (k, n),
    rounds used); nodes is (0, n) when none was found within max_rounds (or max_nodes per
    tree). ``shortcuts``: shortcut attempts on the path found. ``lever`` (n,) is the metric
    (the largest of the capsules' rates); the certificates take each part's own rates
    (``part_lever`` (X, n), :class:`planners.kernels.world.Parts`)."""
    n = q_a.shape[0]
    pt = parts(part_lever)
    work = scratch(world, n)
    line = np.empty((1, n))
    q_new = np.empty(n)
    q_rand = np.empty(n)
    state = np.empty(1, dtype=np.uint64)
    state[0] = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(1)
    trees = np.empty((2, max_nodes, n))
    parents = np.zeros((2, max_nodes), dtype=np.int64)
    counts = np.ones((2, 1), dtype=np.int64)
    for i in range(n):
        trees[0, 0, i] = q_a[i]
        trees[1, 0, i] = q_b[i]
    path = np.empty((2 * max_nodes, n))
    queue = np.empty((queue_rows(motion_bound(lever, lower, upper)), 4))  # any line in the box
    search = n - n - 1  # _extend's start -1 (search for the nearest), as a variable
    length = 0
    rounds = 0
    side = 0
    if certified(chain, world, q_a, q_b, lever, margins, cutoff, line, work, queue, pt):
        for i in range(n):  # (element by element: a row assignment compiles numba's shape
            path[0, i] = q_a[i]  # check and its error message, ~2.5 s of a first run's compile)
            path[1, i] = q_b[i]
        return path[:2].copy(), rounds
    for rounds in range(1, max_rounds + 1):  # noqa: B007 (returned)
        for i in range(n):  # in the widened box, clipped to the box: its faces get a share
            w = upper[i] - lower[i]
            x = lower[i] + (_uniform(state) * (1.0 + 2.0 * FACE) - FACE) * w
            q_rand[i] = min(max(x, lower[i]), upper[i])
        A, B = side, 1 - side
        status = _extend(chain, world, trees[A], parents[A], counts[A], q_rand, step, lever,
                         margins, cutoff, q_new, line, work, queue, search, pt)  # fmt: skip
        if status != TRAPPED:
            target = trees[A, counts[A][0] - 1].copy()  # (the tree grows into its own array)
            status = _extend(chain, world, trees[B], parents[B], counts[B], target, step,
                             lever, margins, cutoff, q_new, line, work, queue, search, pt)  # fmt: skip
            while status == ADVANCED:
                status = _extend(chain, world, trees[B], parents[B], counts[B], target, step,
                                 lever, margins, cutoff, q_new, line, work, queue,
                                 counts[B][0] - 1, pt)  # fmt: skip
            if status == REACHED:
                # The branch in A reversed (q_a first), then the branch in B.
                # The trees met at their last nodes (the node A added, and B's that reached it).
                m0 = _branch(trees[0], parents[0], counts[0][0] - 1, path, search + 1)  # at 0
                for r in range(m0 // 2):  # reverse: q_a first
                    for i in range(n):
                        x = path[r, i]
                        path[r, i] = path[m0 - 1 - r, i]
                        path[m0 - 1 - r, i] = x
                m1 = _branch(trees[1], parents[1], counts[1][0] - 1, path, m0)
                # The meeting node appears at the end of one branch and the start of the other.
                length = m0 + m1
                for i in range(n):
                    if path[m0 - 1, i] != path[m0, i]:
                        break
                else:
                    for r in range(m0, length - 1):
                        for i in range(n):
                            path[r, i] = path[r + 1, i]
                    length -= 1
                break
        side = 1 - side
    if length == 0:
        return np.empty((0, n)), rounds
    return _shortcut(chain, world, path[:length].copy(), lever, margins, cutoff, shortcuts,
                     state, line, work, queue, pt), rounds  # fmt: skip


@kernel(entry=False)
def _shortcut(chain, world, path, lever, margins, cutoff, attempts, state, line, work, queue, pt):
    """The path (m, n) shortened: ``attempts`` random pairs of points on it joined where the
    line between them is certified, then every node removed whose neighbours connect."""
    n = path.shape[1]
    pts = path.copy()
    m = pts.shape[0]
    a = np.empty(n)
    b = np.empty(n)
    for _ in range(attempts):
        if m < 3:
            break
        # Two points on the path: segment i at fraction u, segment j > i at fraction v.
        i = int(_uniform(state) * (m - 1))
        j = int(_uniform(state) * (m - 1))
        if i == j:
            continue
        if i > j:
            i, j = j, i
        u, v = _uniform(state), _uniform(state)
        for d in range(n):
            a[d] = pts[i, d] + u * (pts[i + 1, d] - pts[i, d])
            b[d] = pts[j, d] + v * (pts[j + 1, d] - pts[j, d])
        if not certified(chain, world, a, b, lever, margins, cutoff, line, work, queue, pt):
            continue
        # pts[: i + 1], a, b, pts[j + 1:]
        out = np.empty((i + 1 + 2 + m - j - 1, n))
        for r in range(out.shape[0]):
            for d in range(n):
                if r <= i:
                    out[r, d] = pts[r, d]
                elif r == i + 1:
                    out[r, d] = a[d]
                elif r == i + 2:
                    out[r, d] = b[d]
                else:
                    out[r, d] = pts[j + 1 + r - (i + 3), d]
        pts = out
        m = pts.shape[0]
    # Drop every node whose neighbours connect directly.
    keep = np.ones(m, dtype=np.bool_)
    last = 0
    k = 1
    while k < m - 1:
        if certified(chain, world, pts[last], pts[k + 1], lever, margins, cutoff, line, work,
                     queue, pt):  # fmt: skip
            keep[k] = False
        else:
            last = k
        k += 1
    return pts[keep]
