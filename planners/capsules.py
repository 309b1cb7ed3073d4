"""The arm's collision capsules: the one shape the planner measures the arm by.

A link carries capsules fixed in it (:class:`LinkCapsule`). For a DH arm they follow its DH
offsets (:func:`planners.geometry.arm_capsules`); for an arm read from a URDF or an MJCF they
are fitted to the model's own collision geoms, each geom by the smallest capsule that
**encloses** it (so a configuration the planner finds free of an obstacle is free for MuJoCo's
geoms too):

* a capsule is itself; a sphere is a capsule of zero length;
* a cylinder (radius r, half length h): the capsule on its axis of radius sqrt(r^2 + (h-L)^2)
  and half length L, with L chosen for the least volume (L = h keeps radius r);
* a box, an ellipsoid (by its bounding box) and a mesh (by its vertices, whose convex hull is
  what MuJoCo collides): :func:`enclosing_capsule` of the points: the axis along their
  principal direction, the radius (at least the farthest point from the axis) chosen for the
  least volume, the ends just far enough to hold every point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinkCapsule:
    """One collision capsule of the arm.

    Attributes:
        link: 1-based link (body) index.
        kind: a short label, unique within the link (``"d"`` / ``"a"`` for a DH link's two
            capsules; the geom's name or index for a fitted one).
        radius: [m].
        local_from, local_to: (3,) endpoints [m] in link i's body frame (frame i-1 turned by q_i
            about its z axis), as written in the MJCF.
        frames: the chain frames (0 ... n, :mod:`planners.kernels.chain`) the two endpoints are
            fixed in, for the planner's distances;
        points: ((3,), (3,)) the endpoints [m] in those frames.
    """

    link: int
    kind: str
    radius: float
    local_from: tuple[float, float, float]
    local_to: tuple[float, float, float]
    frames: tuple[int, int]
    points: tuple[tuple[float, float, float], tuple[float, float, float]]

    @property
    def name(self) -> str:
        return f"link{self.link}_{self.kind}"


RADIUS_STEPS = np.linspace(1.0, 3.0, 201)  # radii tried, as multiples of the farthest point's


def enclosing_capsule(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The least-volume capsule on the points' principal axis that holds every point (m, 3)
    [m] -> (end a (3,), end b (3,), radius). Every point lies within the radius of the
    segment [a, b] (to rounding)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    c = p.mean(axis=0)
    if len(p) < 2 or np.ptp(p, axis=0).max() < 1e-12:
        return c.copy(), c.copy(), float(max(np.linalg.norm(p - c, axis=1).max(), 1e-9))
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    u = vt[0]
    t = (p - c) @ u
    rho = np.linalg.norm(p - c - t[:, None] * u, axis=1)
    r_min = max(float(rho.max()), 1e-9)
    r = r_min * RADIUS_STEPS  # (R,)
    reach = np.sqrt(np.maximum(r[:, None] ** 2 - rho[None, :] ** 2, 0.0))  # (R, m)
    lo = (t[None, :] + reach).min(axis=1)  # the segment must start at or before this
    hi = (t[None, :] - reach).max(axis=1)  # ... and end at or after this
    length = np.maximum(hi - lo, 0.0)
    volume = np.pi * r * r * length + 4.0 / 3.0 * np.pi * r**3
    k = int(np.argmin(volume))
    if hi[k] >= lo[k]:
        t0, t1 = lo[k], hi[k]
    else:  # a sphere holds them: any axis point in [hi, lo]
        t0 = t1 = 0.5 * (lo[k] + hi[k])
    radius = float(r[k]) * (1.0 + 1e-12)  # rounding of the ends' arithmetic
    return c + t0 * u, c + t1 * u, radius


def cylinder_capsule(radius: float, half_length: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The least-volume capsule holding a cylinder on the z axis (module docstring)."""
    L = np.linspace(0.0, half_length, 201)
    R = np.sqrt(radius**2 + (half_length - L) ** 2)
    volume = np.pi * R * R * 2.0 * L + 4.0 / 3.0 * np.pi * R**3
    k = int(np.argmin(volume))
    return np.array([0.0, 0.0, -L[k]]), np.array([0.0, 0.0, L[k]]), float(R[k]) * (1.0 + 1e-12)


def box_corners(half: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3) of a box of half extents ``half`` (3,) centred at the origin."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return signs * np.asarray(half, dtype=float)


def primitive_capsule(shape: str, size: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The enclosing capsule of a MuJoCo primitive (``sphere``, ``capsule``, ``cylinder``,
    ``box``, ``ellipsoid``; MuJoCo's ``size`` semantics) in the geom's own frame."""
    size = np.asarray(size, dtype=float)
    if shape == "sphere":
        return np.zeros(3), np.zeros(3), float(size[0])
    if shape == "capsule":
        return np.array([0.0, 0.0, -size[1]]), np.array([0.0, 0.0, size[1]]), float(size[0])
    if shape == "cylinder":
        return cylinder_capsule(float(size[0]), float(size[1]))
    if shape in ("box", "ellipsoid"):
        return enclosing_capsule(box_corners(size[:3]))
    raise ValueError(f"no capsule rule for a {shape!r} geom")
