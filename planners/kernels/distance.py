"""Distances between the primitives the arm and its world are made of, in compiled code:
point-segment and segment-segment (exact), the signed distance fields of a box and a finite
cylinder, and a capsule against one obstacle (exact for spheres and capsules; boxes and
cylinders by golden-section search of their convex SDF along the capsule's axis)."""

from __future__ import annotations

import math

import numpy as np

from planners.kernels import kernel

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

# Obstacle shape codes.
SPHERE, CAPSULE, BOX, CYLINDER = 0, 1, 2, 3
SHAPE_CODES = {"sphere": SPHERE, "capsule": CAPSULE, "box": BOX, "cylinder": CYLINDER}


@kernel(refcounts=False, entry=False)
def point_segment(px, py, pz, ax, ay, az, bx, by, bz):
    """Distance from the point p to the segment [a, b]."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    t = ((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / max(dx * dx + dy * dy + dz * dz, 1e-300)
    t = min(max(t, 0.0), 1.0)
    ex, ey, ez = ax + t * dx - px, ay + t * dy - py, az + t * dz - pz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@kernel(refcounts=False, entry=False)
def segment_segment(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """Distance between segments [p1, q1] and [p2, q2] (given by their coordinates), after
    Ericson, Real-Time Collision Detection 5.1.9; handles parallel and degenerate segments."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    tiny = 1e-300
    point1, point2 = a <= 1e-24, e <= 1e-24
    if point1 and point2:
        s, t = 0.0, 0.0
    elif point1:
        s, t = 0.0, min(max(f / max(e, tiny), 0.0), 1.0)
    elif point2:
        s, t = min(max(-c / max(a, tiny), 0.0), 1.0), 0.0
    else:
        denom = a * e - b * b
        if denom <= 1e-14 * a * e:
            # (Nearly) parallel: where the lines meet is ill-conditioned. The closest points
            # are either an end of one segment (the four end-to-segment distances, exact) or,
            # for lines a hair from parallel that cross inside both, near that crossing (the
            # clamped line solution, where the distance varies only by the tiny angle).
            best = min(
                point_segment(p1x, p1y, p1z, p2x, p2y, p2z, q2x, q2y, q2z),
                point_segment(q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z),
                point_segment(p2x, p2y, p2z, p1x, p1y, p1z, q1x, q1y, q1z),
                point_segment(q2x, q2y, q2z, p1x, p1y, p1z, q1x, q1y, q1z),
            )
            if denom <= 0.0:
                return best
            s = min(max((b * f - c * e) / denom, 0.0), 1.0)
            t = min(max((b * s + f) / e, 0.0), 1.0)
            ex = p1x + s * d1x - p2x - t * d2x
            ey = p1y + s * d1y - p2y - t * d2y
            ez = p1z + s * d1z - p2z - t * d2z
            return min(best, math.sqrt(ex * ex + ey * ey + ez * ez))
        # s on the infinite lines, clamped
        s = min(max((b * f - c * e) / max(denom, tiny), 0.0), 1.0)
        t = (b * s + f) / max(e, tiny)
        if t < 0.0 or t > 1.0:  # clamp t and recompute s for it
            t = min(max(t, 0.0), 1.0)
            s = min(max((t * b - c) / max(a, tiny), 0.0), 1.0)
    ex = p1x + s * d1x - p2x - t * d2x
    ey = p1y + s * d1y - p2y - t * d2y
    ez = p1z + s * d1z - p2z - t * d2z
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@kernel(refcounts=False, entry=False)
def box_sdf(x, y, z, hx, hy, hz):
    """Signed distance of the point (x, y, z), in the box frame, to a box of half extents h."""
    qx, qy, qz = abs(x) - hx, abs(y) - hy, abs(z) - hz
    ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
    return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(max(qx, qy), qz), 0.0)


@kernel(refcounts=False, entry=False)
def cylinder_sdf(x, y, z, radius, half_length):
    """Signed distance of the point (x, y, z), in the cylinder frame (axis z), to the solid."""
    w0 = math.sqrt(x * x + y * y) - radius
    w1 = abs(z) - half_length
    o0, o1 = max(w0, 0.0), max(w1, 0.0)
    return math.sqrt(o0 * o0 + o1 * o1) + min(max(w0, w1), 0.0)


@kernel(refcounts=False, entry=False)
def sdf(shape, x, y, z, s0, s1, s2):
    """The SDF of a box (s: half extents) or a cylinder (s0 radius, s1 half length)."""
    if shape == BOX:
        return box_sdf(x, y, z, s0, s1, s2)
    return cylinder_sdf(x, y, z, s0, s1)


@kernel(refcounts=False, entry=False)
def min_sdf_along_segment(shape, ax, ay, az, bx, by, bz, s0, s1, s2, iterations, cutoff):
    """min over t in [0, 1] of the convex SDF(a + t (b - a)) of a box or cylinder (points in
    its frame), by golden-section search (bracket GOLDEN^iterations of the segment); or, once
    a lower bound of it exceeds ``cutoff``, that bound (the caller needs no more).

    The bound: the minimum lies in the bracket [lo, hi] (f is convex), and the SDF is
    1-Lipschitz in space, so f(t) >= f(x) - |t - x| |b - a| for each probe x in it."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    length = math.sqrt(dx * dx + dy * dy + dz * dz) * (1.0 + 1e-12)  # rounding, on the safe side
    lo, hi = 0.0, 1.0
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1 = sdf(shape, ax + x1 * dx, ay + x1 * dy, az + x1 * dz, s0, s1, s2)
    f2 = sdf(shape, ax + x2 * dx, ay + x2 * dy, az + x2 * dz, s0, s1, s2)
    for _ in range(iterations):
        bound = max(f1 - length * max(x1 - lo, hi - x1), f2 - length * max(x2 - lo, hi - x2))
        if bound > cutoff:
            return bound
        if f1 < f2:  # the minimum lies in [lo, x2]
            hi = x2
            x2 = x1
            x1 = hi - GOLDEN * (hi - lo)
            f2 = f1
            f1 = sdf(shape, ax + x1 * dx, ay + x1 * dy, az + x1 * dz, s0, s1, s2)
        else:
            lo = x1
            x1 = x2
            x2 = lo + GOLDEN * (hi - lo)
            f1 = f2
            f2 = sdf(shape, ax + x2 * dx, ay + x2 * dy, az + x2 * dz, s0, s1, s2)
    ends = min(sdf(shape, ax, ay, az, s0, s1, s2), sdf(shape, bx, by, bz, s0, s1, s2))
    return min(min(f1, f2), ends)


@kernel(refcounts=False, entry=False)
def capsule_obstacle(ax, ay, az, bx, by, bz, radius, shape, position, rotation, size, o,
                     iterations, cutoff):  # fmt: skip
    """Signed distance [m] of the capsule [a, b] (radius) to obstacle o of the packed arrays
    shape (O,) codes, position (O, 3), rotation (O, 3, 3) world_R_obstacle, size (O, 3) (as
    planners.geometry.Obstacle). Boxes and cylinders whose lower bound (the SDF at the axis's
    middle less half its length) exceeds ``cutoff`` return that bound. Reads entries, never
    slices (a slice of an array the caller owns costs a reference-count round trip, on the
    hottest path of planning)."""
    kind = shape[o]
    cx, cy, cz = position[o, 0], position[o, 1], position[o, 2]
    s0, s1, s2 = size[o, 0], size[o, 1], size[o, 2]
    if kind == SPHERE:
        return point_segment(cx, cy, cz, ax, ay, az, bx, by, bz) - radius - s0
    if kind == CAPSULE:
        ux, uy, uz = rotation[o, 0, 2] * s1, rotation[o, 1, 2] * s1, rotation[o, 2, 2] * s1
        return (segment_segment(ax, ay, az, bx, by, bz, cx - ux, cy - uy, cz - uz,
                                cx + ux, cy + uy, cz + uz) - radius - s0)  # fmt: skip
    # Into the obstacle's frame: x_local = R^T (x - c).
    lax = rotation[o, 0, 0] * (ax - cx) + rotation[o, 1, 0] * (ay - cy) + rotation[o, 2, 0] * (az - cz)
    lay = rotation[o, 0, 1] * (ax - cx) + rotation[o, 1, 1] * (ay - cy) + rotation[o, 2, 1] * (az - cz)
    laz = rotation[o, 0, 2] * (ax - cx) + rotation[o, 1, 2] * (ay - cy) + rotation[o, 2, 2] * (az - cz)
    lbx = rotation[o, 0, 0] * (bx - cx) + rotation[o, 1, 0] * (by - cy) + rotation[o, 2, 0] * (bz - cz)
    lby = rotation[o, 0, 1] * (bx - cx) + rotation[o, 1, 1] * (by - cy) + rotation[o, 2, 1] * (bz - cz)
    lbz = rotation[o, 0, 2] * (bx - cx) + rotation[o, 1, 2] * (by - cy) + rotation[o, 2, 2] * (bz - cz)
    # The SDF is 1-Lipschitz: no point of the axis is nearer than its middle's SDF less half
    # its length (tighter than a bounding sphere, most of all for walls and plates).
    mx, my, mz = 0.5 * (lax + lbx), 0.5 * (lay + lby), 0.5 * (laz + lbz)
    half_len = 0.5 * math.sqrt((lbx - lax) ** 2 + (lby - lay) ** 2 + (lbz - laz) ** 2)
    lower = sdf(kind, mx, my, mz, s0, s1, s2) - half_len - radius
    if lower > cutoff:
        return lower
    return min_sdf_along_segment(kind, lax, lay, laz, lbx, lby, lbz, s0, s1, s2, iterations,
                                 cutoff + radius) - radius


@kernel
def segment_segment_many(p1, q1, p2, q2):
    """Row-wise segment_segment over (N, 3) arrays -> (N,)."""
    N = p1.shape[0]
    out = np.empty(N)
    for k in range(N):
        out[k] = segment_segment(p1[k, 0], p1[k, 1], p1[k, 2], q1[k, 0], q1[k, 1], q1[k, 2],
                                 p2[k, 0], p2[k, 1], p2[k, 2], q2[k, 0], q2[k, 1], q2[k, 2])  # fmt: skip
    return out


@kernel
def point_segment_many(p, a, b):
    """Row-wise point_segment over (N, 3) arrays -> (N,)."""
    N = p.shape[0]
    out = np.empty(N)
    for k in range(N):
        out[k] = point_segment(p[k, 0], p[k, 1], p[k, 2], a[k, 0], a[k, 1], a[k, 2], b[k, 0], b[k, 1], b[k, 2])
    return out


@kernel
def sdf_many(shape, p, size):
    """Row-wise box or cylinder SDF of points p (N, 3) with sizes (N, 3) -> (N,)."""
    N = p.shape[0]
    out = np.empty(N)
    for k in range(N):
        out[k] = sdf(shape, p[k, 0], p[k, 1], p[k, 2], size[k, 0], size[k, 1], size[k, 2])
    return out
