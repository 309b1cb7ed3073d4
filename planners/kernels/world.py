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
            rotation (O, 3, 3) world_R_obstacle; size (O, 3) [m] (unused entries 0).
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
    iterations: int
    floor_caps: np.ndarray
    floor_height: float
    pairs: np.ndarray


@kernel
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


@kernel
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


@kernel
def configuration_query(chain, world, q, k, margins, cutoff, slack_only, ceiling, frames, T,
                        p0, p1):  # fmt: skip
    """The world query of configuration q[k] (q (m, n)); frames, T, p0, p1 are scratch.

    Args:
        margins: (3,) [m] obstacle, floor and self margins (for the slack).
        cutoff: obstacle distances are exact below it (boxes and cylinders whose
            bounding-sphere lower bound exceeds it return that bound).
        slack_only: only the slack need be exact: a pair that cannot lower the smallest slack
            so far (or ``ceiling`` [m], +inf for none) is skipped, so the per-kind minima may
            then be larger than the truth (never smaller). Without it every per-kind minimum is
            exact (a pair whose lower bound exceeds its kind's smallest so far is skipped,
            which changes no minimum).

    Returns:
        (obstacle [m], its obstacle, its capsule, floor [m], its capsule, self [m], its pair,
        slack [m], tool x, y, z [m]); +inf distances where there is nothing of a kind.
    """
    C, O = world.cap_frame.shape[0], world.shape.shape[0]
    P, F = world.pairs.shape[0], world.floor_caps.shape[0]
    mo, mf, ms = margins[0], margins[1], margins[2]
    obstacle = floor = self_d = np.inf
    obstacle_index = obstacle_cap = floor_cap = self_pair = 0
    frames_of(chain, q, k, frames)
    tool_frame(chain, frames, T)
    capsule_endpoints(world, frames, p0, p1)
    radii = world.radius
    s = ceiling if slack_only else np.inf  # the smallest slack so far (or the ceiling)
    for j in range(F):
        f = world.floor_caps[j]
        v = min(p0[f, 2], p1[f, 2]) - radii[f] - world.floor_height
        if v < floor:
            floor, floor_cap = v, f
    s = min(s, floor - mf)
    for j in range(P):
        i0, i1 = world.pairs[j, 0], world.pairs[j, 1]
        # Bounding spheres first: a pair that cannot beat what is needed is not solved.
        need = min(self_d, s + ms) if slack_only else self_d
        r01 = radii[i0] + radii[i1]
        if _sphere_gap(p0, p1, i0, i1) - r01 >= need:
            continue
        v = segment_segment(
            p0[i0, 0], p0[i0, 1], p0[i0, 2], p1[i0, 0], p1[i0, 1], p1[i0, 2],
            p0[i1, 0], p0[i1, 1], p0[i1, 2], p1[i1, 0], p1[i1, 1], p1[i1, 2],
        ) - r01  # fmt: skip
        if v < self_d:
            self_d, self_pair = v, j
    s = min(s, self_d - ms)
    for c in range(C):
        for o in range(O):
            need = min(obstacle, s + mo) if slack_only else obstacle
            v = capsule_obstacle(
                p0[c, 0], p0[c, 1], p0[c, 2], p1[c, 0], p1[c, 1], p1[c, 2], radii[c],
                world.shape, world.position, world.rotation, world.size, o, world.iterations,
                min(cutoff, need),
            )  # fmt: skip
            if v < obstacle:
                obstacle, obstacle_index, obstacle_cap = v, o, c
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
    C = world.cap_frame.shape[0]
    obstacle, floor, self_d, slack = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    o_index, o_cap = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    f_cap, pair = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    tip = np.empty((m, 3))
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    p0 = np.empty((C, 3))
    p1 = np.empty((C, 3))
    for k in range(m):
        (obstacle[k], o_index[k], o_cap[k], floor[k], f_cap[k], self_d[k], pair[k], slack[k],
         tip[k, 0], tip[k, 1], tip[k, 2]) = configuration_query(
            chain, world, q, k, margins, cutoff, slack_only, np.inf, frames, T, p0, p1,
        )  # fmt: skip
    return obstacle, o_index, o_cap, floor, f_cap, self_d, pair, slack, tip


@kernel(nogil=True)
def bounded_violations(chain, world, q, order, base_value, bound, mean_weight, max_weight,
                       margins, cutoff, slack_only):  # fmt: skip
    """The clearance penalty of the via-point search, stopping early per particle.

    q (L, N, n): N samples of each of L particles' paths. Each particle's violations
    v = max(-slack, 0) (the query's slack, exact wherever it is negative; ``slack_only`` is
    True, an argument so that the query compiles once) are taken at the samples in ``order``
    (N,) while base_value + mean_weight sum(v) / N + max_weight max(v), a lower bound of its
    fitness, stays below bound (L,) (with a 1e-12 relative guard).

    Returns:
        violation (L, N) at the samples' own positions (0 where not taken), done (L,) whether
        every sample was taken, and lower (L,): the lower bound where a particle stopped
        (>= its bound), else the last one.
    """
    L, N, n = q.shape
    C = world.cap_frame.shape[0]
    violation = np.zeros((L, N))
    done = np.ones(L, dtype=np.bool_)
    lower = np.empty(L)
    ceiling = 0.0
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    p0 = np.empty((C, 3))
    p1 = np.empty((C, 3))
    for l in range(L):
        path = q[l]
        total, worst = 0.0, 0.0
        lower[l] = base_value[l]
        for j in order:
            s = configuration_query(
                chain, world, path, j, margins, cutoff, slack_only, ceiling, frames, T, p0, p1,
            )[7]  # fmt: skip
            v = max(-s, 0.0)
            violation[l, j] = v
            total += v
            worst = max(worst, v)
            lower[l] = base_value[l] + mean_weight * total / N + max_weight * worst
            if lower[l] * (1.0 - 1e-12) >= bound[l]:
                done[l] = False
                break
    return violation, done, lower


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
