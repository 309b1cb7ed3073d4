"""The via-point search's fitness of joint polylines in compiled code
(:func:`planners.search.pso.polyline_fitness`): for every particle, its tool's chord through
the nodes, its sampled tool path, then its clearance penalty, each stage a lower bound of the
next, stopping where one reaches the particle's bound. One call per swarm step, where NumPy had
taken a dozen array operations and two forward-kinematics passes per step.

The sums are NumPy's own (:func:`numpy_sum`: the pairwise sum ``np.add.reduce`` takes along a
contiguous row, from 0), so a fitness is the same bits as NumPy's composition of the same steps
(a test holds both)."""

from __future__ import annotations

import math

import numpy as np

from planners.kernels import kernel
from planners.kernels.chain import frames_of, tool_frame
from planners.kernels.world import path_violations, scratch

PAIRWISE_BLOCK = 128  # NumPy's PW_BLOCKSIZE


@kernel(refcounts=False, entry=False)
def _pairwise(a, first, n):
    """NumPy's pairwise sum of a[first:first + n] (``pairwise_sum`` in its umath loops): fewer
    than 8 values in order; up to PAIRWISE_BLOCK in 8 running sums; above, the halves (the
    first rounded down to a multiple of 8) summed apart and added."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[first + i]
        return res
    if n <= PAIRWISE_BLOCK:
        r0, r1, r2, r3 = a[first], a[first + 1], a[first + 2], a[first + 3]
        r4, r5, r6, r7 = a[first + 4], a[first + 5], a[first + 6], a[first + 7]
        i = 8
        while i < n - n % 8:
            k = first + i
            r0 += a[k]
            r1 += a[k + 1]
            r2 += a[k + 2]
            r3 += a[k + 3]
            r4 += a[k + 4]
            r5 += a[k + 5]
            r6 += a[k + 6]
            r7 += a[k + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += a[first + i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(a, first, n2) + _pairwise(a, first + n2, n - n2)


@kernel(refcounts=False, entry=False)
def numpy_sum(a, n):
    """a[0] + ... + a[n - 1] as ``np.add.reduce`` sums a contiguous row (NumPy 2): 0 plus the
    pairwise sum of the row."""
    zero = 0.0 * n  # 0.0, as a variable (a literal 0 would compile _pairwise a second time)
    return zero + _pairwise(a, n - n, n)


@kernel(refcounts=False, entry=False)
def _tool_path_length(chain, q, count, frames, T, tips, steps):
    """The tool's polyline length [m] through configurations q[:count] (q (>= count, n)):
    their tool positions into tips, each step's length into steps, summed as NumPy sums
    ``norm(diff(tips), axis=-1).sum()`` (a step's squares: (x^2 + y^2) + z^2)."""
    for k in range(count):
        frames_of(chain, q, k, frames)
        tool_frame(chain, frames, T)
        tips[k, 0], tips[k, 1], tips[k, 2] = T[0, 3], T[1, 3], T[2, 3]
    for k in range(count - 1):
        dx = tips[k + 1, 0] - tips[k, 0]
        dy = tips[k + 1, 1] - tips[k, 1]
        dz = tips[k + 1, 2] - tips[k, 2]
        steps[k] = math.sqrt((dx * dx + dy * dy) + dz * dz)
    return numpy_sum(steps, count - 1)


@kernel(nogil=True)
def polyline_fitness(chain, world, q_a, q_b, X, s, time_cost, bound, order, mean_weight,
                     max_weight, margins, cutoff, lever, ceiling):  # fmt: skip
    """Each particle's fitness, or a lower bound of it that reaches its bound.

    Args:
        q_a, q_b: (n,) the segment's ends [rad]; X: (P, V * n) each particle's V via points.
        s: (S,) fractions of each polyline segment sampled (0 first); the samples are those
            of the V + 1 segments in order, then q_b.
        time_cost: (P,) what the fitness adds for the polyline's duration [m].
        bound: (P,) each particle's bound (its personal best; +inf: none).
        order, mean_weight, max_weight, margins, cutoff, lever, ceiling: the penalty's
            (:func:`planners.kernels.world.bounded_violations`, with ``slack_only``).

    Returns:
        (P,): chord + time where that reaches the bound (x (1 - 1e-12)); else the sampled
        length + time where that reaches it; else that plus mean_weight x the mean and
        max_weight x the largest violation, or the penalty's lower bound where it stopped.
    """
    P = X.shape[0]
    n = q_a.shape[0]
    V = X.shape[1] // n
    S = s.shape[0]
    N = (V + 1) * S + 1
    value = np.empty(P)
    nodes = np.empty((V + 2, n))
    q = np.empty((N, n))
    tips = np.empty((N, 3))
    steps = np.empty(N)
    known = np.empty(N)
    violation = np.empty(N)
    work = scratch(world, n)
    slack_only = P >= 0  # True, as a variable (the query compiles once)
    for p in range(P):
        for i in range(n):
            nodes[0, i] = q_a[i]
            nodes[V + 1, i] = q_b[i]
        for v in range(V):
            for i in range(n):
                nodes[v + 1, i] = X[p, v * n + i]
        chord = _tool_path_length(chain, nodes, V + 2, work.frames, work.T, tips, steps)
        value[p] = chord + time_cost[p]
        if not value[p] * (1.0 - 1e-12) < bound[p]:  # rounding cannot reorder these
            continue
        for v in range(V + 1):
            for i in range(n):
                d = nodes[v + 1, i] - nodes[v, i]
                for j in range(S):
                    q[v * S + j, i] = nodes[v, i] + s[j] * d
        for i in range(n):
            q[N - 1, i] = q_b[i]
        length = _tool_path_length(chain, q, N, work.frames, work.T, tips, steps) + time_cost[p]
        value[p] = length
        if not length < bound[p]:
            continue
        done, lower, _ = path_violations(chain, world, q, order, length, bound[p], mean_weight,
                                         max_weight, margins, cutoff, slack_only, lever, ceiling,
                                         work, known, violation)  # fmt: skip
        if done:
            worst = 0.0
            for j in range(N):
                worst = max(worst, violation[j])
            value[p] = length + mean_weight * (numpy_sum(violation, N) / N) + max_weight * worst
        else:
            value[p] = lower
    return value
