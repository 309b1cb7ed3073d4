"""Whole-arm signed distances in the simulator's world, vectorised over configurations.

The arm is the capsules of :func:`planners.geometry.arm_capsules` (the same ones the MJCF uses);
what collides with what (the floor, which link pairs, the obstacles) is
:mod:`planners.geometry`'s one description, which the MJCF is written from too. Distances are
signed: > 0 separated (the gap), < 0 overlapping.

* obstacles: every capsule against every obstacle, (m, C, O);
* floor: every capsule whose bits collide with the floor's, against the plane
  z = FLOOR_HEIGHT: ``min(z_0, z_1) - r - FLOOR_HEIGHT``, exact (MuJoCo's planes are infinite);
* self: every capsule pair MuJoCo collides (not excluded, different links), segment-segment
  distance minus both radii, exact.

Exactness by obstacle shape:

* sphere, capsule: closed form (point-segment, segment-segment), exact;
* box, cylinder: ``min over the capsule's axis of SDF(point) - r``. The signed distance field of
  a convex solid is convex, so its restriction to a segment is a convex function of the segment
  parameter, minimised by golden-section search. With the default 60 iterations the bracket is
  ~1e-12 of the segment: exact for separated shapes up to ~1e-12 m. When shapes overlap this is
  the deepest point of the axis inside the solid, which is how deep the capsule's axis reaches,
  not MuJoCo's penetration depth (a minimum translation); its sign is exact.

A configuration is free when every obstacle distance >= the clearance, every floor distance >=
the floor margin and every self distance >= the self margin (:class:`Margins`); the smallest of
those differences is its ``slack`` (>= 0 free).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import Sequence

import numpy as np

from planners.geometry import (
    FLOOR_HEIGHT,
    Obstacle,
    arm_capsules,
    capsule_segments,
    floor_capsules,
    self_collision_pairs,
)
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


@dataclass(frozen=True)
class Margins:
    """How far the arm keeps from each kind of thing [m]: ``obstacle`` (the scenario's
    ``planner.clearance``), ``floor`` (``planner.floor_margin``), ``self`` (between link
    capsules that can collide, ``planner.self_margin``)."""

    obstacle: float = 0.02
    floor: float = 0.01
    self: float = 0.01

    def widened(self, extra: float) -> Margins:
        return Margins(self.obstacle + extra, self.floor + extra, self.self + extra)


@dataclass(frozen=True, eq=False)
class WorldDistances:
    """Smallest signed distance per configuration and kind, each (m,) [m] (+inf where there is
    nothing of that kind), and where the smallest is: ``obstacle_index`` (m,) obstacle and
    ``obstacle_link`` (m,) the 1-based link nearest it, ``floor_link`` (m,) link nearest the
    floor, ``self_links`` (m, 2) the link pair."""

    obstacle: np.ndarray
    floor: np.ndarray
    self: np.ndarray
    obstacle_index: np.ndarray
    obstacle_link: np.ndarray
    floor_link: np.ndarray
    self_links: np.ndarray

    def slack(self, margins: Margins) -> np.ndarray:
        """(m,) min over kinds of distance - margin [m]: >= 0 means free."""
        return np.minimum(
            np.minimum(self.obstacle - margins.obstacle, self.floor - margins.floor),
            self.self - margins.self,
        )

    def describe(self, i: int, margins: Margins, obstacle_names=()) -> str:
        """What configuration i comes too close to, in words (the tightest kind first), e.g.
        ``link4 0.0031 m from obstacle_0 (clearance 0.02 m)``."""
        parts = []
        if self.obstacle[i] < margins.obstacle:
            k = int(self.obstacle_index[i])
            name = obstacle_names[k] if k < len(obstacle_names) else f"obstacle_{k}"
            parts.append(
                (
                    self.obstacle[i] - margins.obstacle,
                    f"link{int(self.obstacle_link[i])} {self.obstacle[i]:.4f} m from {name} "
                    f"(clearance {margins.obstacle} m)",
                )
            )
        if self.floor[i] < margins.floor:
            parts.append(
                (
                    self.floor[i] - margins.floor,
                    f"link{int(self.floor_link[i])} "
                    f"{self.floor[i]:.4f} m above the floor (floor_margin {margins.floor} m)",
                )
            )
        if self.self[i] < margins.self:
            a, b = self.self_links[i]
            parts.append(
                (
                    self.self[i] - margins.self,
                    f"link{int(a)} {self.self[i]:.4f} m from "
                    f"link{int(b)} (self_margin {margins.self} m)",
                )
            )
        return "; ".join(text for _, text in sorted(parts)) or "nothing"


@dataclass(frozen=True, eq=False)
class CollisionModel:
    """The arm's world (obstacles packed by shape, the floor, the self-collision pairs) for
    vectorised distance queries.

    Use :meth:`distances` for the full (m, C, O) obstacle array, :meth:`clearance` for its
    minimum, :meth:`world` for every kind and :meth:`slack` for the free test.

    Attributes:
        floor: whether the floor plane z = FLOOR_HEIGHT is part of the world (scenes have one).
    """

    robot: Robot
    obstacles: tuple[Obstacle, ...]
    iterations: int = 60
    floor: bool = True
    groups: dict = field(init=False, repr=False)  # shape -> (indices, positions, rotations, sizes)
    self_pairs: np.ndarray = field(init=False, repr=False)  # (P, 2) capsule indices
    floor_caps: np.ndarray = field(init=False, repr=False)  # (F,) capsule indices
    cap_links: np.ndarray = field(init=False, repr=False)  # (C,) 1-based link of each capsule

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "self_pairs", self_collision_pairs(self.robot))
        caps = floor_capsules(self.robot) if self.floor else np.empty(0, dtype=int)
        object.__setattr__(self, "floor_caps", caps)
        object.__setattr__(
            self, "cap_links", np.array([c.link for c in arm_capsules(self.robot)], dtype=int)
        )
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
    def make(
        robot: Robot, obstacles: Sequence[Obstacle], iterations: int = 60, floor: bool = True
    ) -> CollisionModel:
        return CollisionModel(robot, tuple(obstacles), iterations, floor)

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

    def floor_distances(self, p0: np.ndarray, p1: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Capsules (m, C, 3) -> (m, F) signed distances to the floor plane [m]."""
        k = self.floor_caps
        return np.minimum(p0[:, k, 2], p1[:, k, 2]) - radii[k] - FLOOR_HEIGHT

    def self_distances(self, p0: np.ndarray, p1: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Capsules (m, C, 3) -> (m, P) signed distances between the self-collision pairs [m]."""
        i, j = self.self_pairs[:, 0], self.self_pairs[:, 1]
        return segment_segment_distance(p0[:, i], p1[:, i], p0[:, j], p1[:, j]) - (
            radii[i] + radii[j]
        )

    def world(self, q: np.ndarray, cutoff: float | None = None) -> WorldDistances:
        """Smallest distance per kind for q (m, n); obstacle distances exact below ``cutoff``."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        p0, p1, radii = capsule_segments(self.robot, fkine_all(self.robot, q))
        m = q.shape[0]

        def smallest(d):
            if d.shape[1] == 0:
                return np.full(m, np.inf), np.zeros(m, dtype=int)
            arg = np.argmin(d, axis=1)
            return d[np.arange(m), arg], arg

        if self.obstacles:
            d = self.segment_distances(p0, p1, radii, cutoff)
            obstacle, arg = smallest(d.reshape(m, -1))
            obstacle_index = arg % len(self.obstacles)
            obstacle_link = self.cap_links[arg // len(self.obstacles)]
        else:
            obstacle, obstacle_index = np.full(m, np.inf), np.zeros(m, dtype=int)
            obstacle_link = np.zeros(m, dtype=int)
        floor, f_arg = smallest(self.floor_distances(p0, p1, radii))
        self_d, s_arg = smallest(self.self_distances(p0, p1, radii))
        floor_link = self.cap_links[self.floor_caps][f_arg] if self.floor_caps.size else f_arg
        self_links = (
            self.cap_links[self.self_pairs[s_arg]]
            if self.self_pairs.size
            else np.zeros((m, 2), dtype=int)
        )
        return WorldDistances(
            obstacle, floor, self_d, obstacle_index, obstacle_link, floor_link, self_links
        )

    def slack(self, q: np.ndarray, margins: Margins, cutoff: float | None = None) -> np.ndarray:
        """(m,) min over every kind of distance - margin [m] for q (m, n): >= 0 means free."""
        return self.world(q, cutoff).slack(margins)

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
