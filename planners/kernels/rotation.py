"""Rigid transforms and rotations in compiled code: products, inverses, the log map, slerp.

Transforms are (4, 4) row-major with last row 0 0 0 1; quaternions [w, x, y, z].
"""

from __future__ import annotations

import math

import numpy as np

from planners.kernels import kernel


@kernel(refcounts=False, entry=False)
def affine_product(T, A, out):
    """out = T @ A for rigid transforms T, A (4, 4) (last rows 0 0 0 1)."""
    for r in range(3):
        t0, t1, t2 = T[r, 0], T[r, 1], T[r, 2]
        for c in range(4):
            out[r, c] = t0 * A[0, c] + t1 * A[1, c] + t2 * A[2, c]
        out[r, 3] += T[r, 3]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@kernel(refcounts=False, entry=False)
def invert_rigid(T, out):
    """out = T^-1 for a rigid transform T (4, 4)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = T[j, i]
        out[i, 3] = -(T[0, i] * T[0, 3] + T[1, i] * T[1, 3] + T[2, i] * T[2, 3])
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@kernel(refcounts=False, entry=False)
def rotation_log(R, out):
    """The log map of the rotation R[:3, :3] (R (3, 3), or a (4, 4) transform) into out (3,)
    [rad]: axis times angle, robust at 0 and
    near pi (where the skew part loses the axis and the symmetric part keeps it)."""
    vx = 0.5 * (R[2, 1] - R[1, 2])
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if c >= -0.99:
        scale = theta / max(s, 1e-300)
        out[0], out[1], out[2] = vx * scale, vy * scale, vz * scale
        return
    # (R + R^T)/2 - c I = (1 - c) u u^T: the column with the largest diagonal gives u.
    best, col = -1.0, 0
    for j in range(3):
        if R[j, j] - c > best:
            best, col = R[j, j] - c, j
    root = math.sqrt(max(best, 1e-300))
    ux = (0.5 * (R[0, col] + R[col, 0]) - (c if col == 0 else 0.0)) / root
    uy = (0.5 * (R[1, col] + R[col, 1]) - (c if col == 1 else 0.0)) / root
    uz = (0.5 * (R[2, col] + R[col, 2]) - (c if col == 2 else 0.0)) / root
    norm = math.sqrt(ux * ux + uy * uy + uz * uz)
    sign = -1.0 if ux * vx + uy * vy + uz * vz < 0.0 else 1.0
    f = sign * theta / norm
    out[0], out[1], out[2] = ux * f, uy * f, uz * f


@kernel
def rotation_logs(R):
    """R (m, 3, 3) -> rotation vectors (m, 3) [rad]."""
    m = R.shape[0]
    out = np.empty((m, 3))
    for k in range(m):
        rotation_log(R[k], out[k])
    return out


@kernel(refcounts=False, entry=False)
def slerp_matrix(qa, qb, s, out):
    """The rotation (3, 3) into out at fraction s of the short-way slerp between unit
    quaternions qa, qb ([w, x, y, z]; qb already on qa's side)."""
    dot = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3]
    if dot > 1.0 - 1e-12:
        w = qa[0] + s * (qb[0] - qa[0])
        x = qa[1] + s * (qb[1] - qa[1])
        y = qa[2] + s * (qb[2] - qa[2])
        z = qa[3] + s * (qb[3] - qa[3])
    else:
        theta = math.acos(dot)
        f0 = math.sin((1.0 - s) * theta) / math.sin(theta)
        f1 = math.sin(s * theta) / math.sin(theta)
        w, x, y, z = (f0 * qa[0] + f1 * qb[0], f0 * qa[1] + f1 * qb[1],
                      f0 * qa[2] + f1 * qb[2], f0 * qa[3] + f1 * qb[3])  # fmt: skip
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - z * w)
    out[0, 2] = 2.0 * (x * z + y * w)
    out[1, 0] = 2.0 * (x * y + z * w)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - x * w)
    out[2, 0] = 2.0 * (x * z - y * w)
    out[2, 1] = 2.0 * (y * z + x * w)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)
