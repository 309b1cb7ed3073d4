"""Whole-arm signed distances to obstacles, vectorised over configurations x capsules x obstacles.

The arm is the capsules of :func:`planners.geometry.arm_capsules` (the same ones the MJCF uses).
Distances are signed: > 0 separated (the gap), < 0 overlapping.

Exactness by obstacle shape:

* sphere, capsule: closed form (point-segment, segment-segment), exact;
* box, cylinder: ``min over the capsule's axis of SDF(point) - r``. The signed distance field of
  a convex solid is convex, so its restriction to a segment is a convex function of the segment
  parameter, minimised by golden-section search. With the default 60 iterations the bracket is
  ~1e-12 of the segment: exact for separated shapes up to ~1e-12 m. When shapes overlap this is
  the deepest point of the axis inside the solid, which is how deep the capsule's axis reaches,
  not MuJoCo's penetration depth (a minimum translation); its sign is exact.

Only obstacles are checked here (no floor, no self-collision): the simulation measures those.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import Sequence

import numpy as np

from planners.geometry import Obstacle, capsule_segments
from planners.kinematics import fkine_all
from planners.robots import Robot

GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def point_segment_distance(p, a, b) -> np.ndarray:
    """Distance from points p to segments [a, b] (broadcast over leading axes, last axis 3)."""
    p, a, b = (np.asarray(x, dtype=float) for x in (p, a, b))
    d = b - a
    t = np.clip(_dot(p - a, d) / np.maximum(_dot(d, d), 1e-300), 0.0, 1.0)
    return np.linalg.norm(a + t[..., None] * d - p, axis=-1)


def segment_segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision Detection
    5.1.9), broadcast over leading axes; handles parallel and degenerate segments."""
    p1, q1, p2, q2 = (np.asarray(x, dtype=float) for x in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    tiny = 1e-300
    denom = a * e - b * b
    # s on the infinite lines, clamped; parallel lines (denom ~ 0) take s = 0.
    s = np.where(
        denom > 1e-14 * a * e, np.clip((b * f - c * e) / np.maximum(denom, tiny), 0, 1), 0.0
    )
    t = (b * s + f) / np.maximum(e, tiny)
    # t outside [0, 1]: clamp it and recompute s for that t.
    t_c = np.clip(t, 0.0, 1.0)
    s = np.where(t != t_c, np.clip((t_c * b - c) / np.maximum(a, tiny), 0.0, 1.0), s)
    t = t_c
    # Degenerate segments (points): Ericson's special cases.
    point2 = e <= 1e-24
    point1 = a <= 1e-24
    s = np.where(point2 & ~point1, np.clip(-c / np.maximum(a, tiny), 0.0, 1.0), s)
    t = np.where(point2, 0.0, t)
    t = np.where(point1 & ~point2, np.clip(f / np.maximum(e, tiny), 0.0, 1.0), t)
    s = np.where(point1, 0.0, s)
    c1 = p1 + s[..., None] * d1
    c2 = p2 + t[..., None] * d2
    return np.linalg.norm(c1 - c2, axis=-1)


def box_sdf(p: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance of points p (..., 3) in the box frame to a box of half extents (..., 3)."""
    qx = np.abs(p[..., 0]) - half[..., 0]
    qy = np.abs(p[..., 1]) - half[..., 1]
    qz = np.abs(p[..., 2]) - half[..., 2]
    ox, oy, oz = np.maximum(qx, 0.0), np.maximum(qy, 0.0), np.maximum(qz, 0.0)
    outside = np.sqrt(ox * ox + oy * oy + oz * oz)
    return outside + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)


def cylinder_sdf(p: np.ndarray, radius: np.ndarray, half_length: np.ndarray) -> np.ndarray:
    """Signed distance of points (..., 3) in the cylinder frame (axis z) to a finite cylinder."""
    rho = np.sqrt(p[..., 0] ** 2 + p[..., 1] ** 2)
    w0, w1 = rho - radius, np.abs(p[..., 2]) - half_length
    o0, o1 = np.maximum(w0, 0.0), np.maximum(w1, 0.0)
    return np.sqrt(o0 * o0 + o1 * o1) + np.minimum(np.maximum(w0, w1), 0.0)


def _box_sdf_sized(p: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    return box_sdf(p, sizes)


def _cylinder_sdf_sized(p: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    return cylinder_sdf(p, sizes[..., 0], sizes[..., 1])


def _min_along_segment(sdf, a, b, iterations: int) -> np.ndarray:
    """min over t in [0, 1] of the convex sdf(a + t (b - a)), by golden-section search."""
    d = b - a
    lo = np.zeros(a.shape[:-1])
    hi = np.ones(a.shape[:-1])
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1 = sdf(a + x1[..., None] * d)
    f2 = sdf(a + x2[..., None] * d)
    for _ in range(iterations):
        left = f1 < f2  # the minimum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x2n = np.where(left, x1, lo + GOLDEN * (hi - lo))
        x1n = np.where(left, hi - GOLDEN * (hi - lo), x2)
        f_new = sdf(a + np.where(left, x1n, x2n)[..., None] * d)
        f2, f1 = np.where(left, f1, f_new), np.where(left, f_new, f2)
        x1, x2 = x1n, x2n
    ends = np.minimum(sdf(a), sdf(b))
    return np.minimum(np.minimum(f1, f2), ends)


@dataclass(frozen=True, eq=False)
class CollisionModel:
    """Obstacles packed by shape for the vectorised distance queries.

    Use :meth:`distances` for the full (m, C, O) array or :meth:`clearance` for the minimum.
    """

    robot: Robot
    obstacles: tuple[Obstacle, ...]
    iterations: int = 60
    groups: dict = field(init=False, repr=False)  # shape -> (indices, positions, rotations, sizes)

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        groups = {}
        for shape in ("sphere", "capsule", "cylinder", "box"):
            idx = [k for k, o in enumerate(self.obstacles) if o.shape == shape]
            if idx:
                obs = [self.obstacles[k] for k in idx]
                groups[shape] = (
                    np.array(idx),
                    np.stack([o.position for o in obs]),
                    np.stack([o.rotation for o in obs]),
                    np.stack([o.size for o in obs]),
                )
        object.__setattr__(self, "groups", groups)  # packed once, not per query

    @staticmethod
    def make(robot: Robot, obstacles: Sequence[Obstacle], iterations: int = 60) -> CollisionModel:
        return CollisionModel(robot, tuple(obstacles), iterations)

    def segment_distances(
        self, p0: np.ndarray, p1: np.ndarray, radii: np.ndarray, cutoff: float | None = None
    ) -> np.ndarray:
        """Capsules with endpoints p0, p1 (m, C, 3) and radii (C,) -> (m, C, O) distances [m].

        With ``cutoff`` [m], box and cylinder pairs whose bounding-sphere lower bound exceeds it
        return that lower bound instead of the exact distance (everything below the cutoff is
        exact): the planner's fitness only needs exact values below the clearance.
        """
        m, C = p0.shape[:2]
        out = np.empty((m, C, len(self.obstacles)))
        a, b = p0[..., None, :], p1[..., None, :]  # (m, C, 1, 3)
        r = radii[None, :, None]
        for shape in ("sphere", "capsule", "cylinder", "box"):  # at most 4 groups
            group = self.groups.get(shape)
            if group is None:
                continue
            idx, pos, rot, size = group
            if shape == "sphere":
                out[..., idx] = point_segment_distance(pos, a, b) - r - size[:, 0]
            elif shape == "capsule":
                axis = rot[:, :, 2] * size[:, 1:2]
                out[..., idx] = (
                    segment_segment_distance(a, b, pos - axis, pos + axis) - r - size[:, 0]
                )
            else:
                # Into each obstacle's frame: x_local = R^T (x - c).
                la = np.einsum("oji,mcoj->mcoi", rot, a - pos)
                lb = np.einsum("oji,mcoj->mcoi", rot, b - pos)
                if shape == "box":
                    bound = np.linalg.norm(size, axis=-1)
                    sdf = _box_sdf_sized
                else:
                    bound = np.hypot(size[:, 0], size[:, 1])
                    sdf = _cylinder_sdf_sized
                # Broad phase: bounding spheres give a lower bound of the distance; pairs whose
                # bound already exceeds the cutoff keep it, the rest are solved exactly.
                mid = 0.5 * (la + lb)
                half_len = 0.5 * np.linalg.norm(lb - la, axis=-1)
                lower = np.linalg.norm(mid, axis=-1) - half_len - bound - r
                block = lower
                if cutoff is None:
                    near = np.ones(lower.shape, dtype=bool)
                else:
                    near = lower <= cutoff
                if np.any(near):
                    sizes = np.broadcast_to(size, lower.shape + (size.shape[-1],))[near]
                    rr = np.broadcast_to(r, lower.shape)[near]
                    block = lower.copy()
                    block[near] = (
                        _min_along_segment(
                            partial(sdf, sizes=sizes), la[near], lb[near], self.iterations
                        )
                        - rr
                    )
                out[..., idx] = block
        return out

    def distances(self, q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
        """Signed distance of every arm capsule to every obstacle: q (m, n) -> (m, C, O) [m]."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        p0, p1, radii = capsule_segments(self.robot, fkine_all(self.robot, q))
        if not self.obstacles:
            return np.full(p0.shape[:2] + (0,), np.inf)
        return self.segment_distances(p0, p1, radii, cutoff)

    def clearance(self, q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
        """Smallest signed distance over capsules and obstacles: q (m, n) -> (m,) [m]
        (+inf without obstacles); exact wherever it is below ``cutoff`` (see
        :meth:`segment_distances`)."""
        d = self.distances(q, cutoff)
        if d.shape[-1] == 0:
            return np.full(d.shape[0], np.inf)
        return d.min(axis=(1, 2))
