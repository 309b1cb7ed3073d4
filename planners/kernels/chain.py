"""A serial chain of joints in compiled code: its frames, the tool and the geometric Jacobian.

Frames ``X_0 ... X_n`` (world frame): ``X_0 = base``, whose z axis is joint 1's axis, and after
joint i

* revolute: ``X_i = X_{i-1} Rz(q_i + offset_i) F_i``;
* prismatic: ``X_i = X_{i-1} Tz(q_i + offset_i) F_i``,

so joint i turns about (slides along) the z axis of ``X_{i-1}`` through its origin, and the
fixed transform ``F_i`` carries link i to the next joint's axis frame. The tool frame is
``X_n @ tool``. A standard DH table is the case ``F_i = Tz(d_i) Tx(a_i) Rx(alpha_i)``
(``A_i = Rz(theta_i) F_i``, the paper's Eq. 1): the link transform is formed entry by entry from
F's rows as ``Rz F`` (``ct F[0] - st F[1]``, ``st F[0] + ct F[1]``, ``F[2]``), which for F's zeros
and ones gives the DH matrix's own entries bit for bit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from planners.kernels import kernel


class Chain(NamedTuple):
    """A serial chain as the kernels take it (built by :meth:`planners.robots.Robot.chain`).

    Attributes:
        base: (4, 4) world_T_X0.
        fixed: (n, 4, 4) F_i, X_{i-1}-after-joint-i_T_X_i.
        offset: (n,) [rad or m] added to q_i.
        prismatic: (n,) bool, joint i slides instead of turning.
        tool: (4, 4) X_n_T_tool.
    """

    base: np.ndarray
    fixed: np.ndarray
    offset: np.ndarray
    prismatic: np.ndarray
    tool: np.ndarray


@kernel(refcounts=False, entry=False)
def frames_of(chain, q, k, frames):
    """Every frame X_0 ... X_n of configuration q[k] (q (m, n)) into frames (n + 1, 4, 4).
    Entries are read and written one by one, never through slices (on planning's hottest path
    a slice costs a reference-count round trip)."""
    for r in range(4):
        for c in range(4):
            frames[0, r, c] = chain.base[r, c]
    F = chain.fixed
    for i in range(q.shape[1]):
        x = q[k, i] + chain.offset[i]
        if chain.prismatic[i]:
            a00, a01, a02, a03 = F[i, 0, 0], F[i, 0, 1], F[i, 0, 2], F[i, 0, 3]
            a10, a11, a12, a13 = F[i, 1, 0], F[i, 1, 1], F[i, 1, 2], F[i, 1, 3]
            a23 = F[i, 2, 3] + x
        else:
            ct, st = math.cos(x), math.sin(x)
            a00 = ct * F[i, 0, 0] - st * F[i, 1, 0]
            a01 = ct * F[i, 0, 1] - st * F[i, 1, 1]
            a02 = ct * F[i, 0, 2] - st * F[i, 1, 2]
            a03 = ct * F[i, 0, 3] - st * F[i, 1, 3]
            a10 = st * F[i, 0, 0] + ct * F[i, 1, 0]
            a11 = st * F[i, 0, 1] + ct * F[i, 1, 1]
            a12 = st * F[i, 0, 2] + ct * F[i, 1, 2]
            a13 = st * F[i, 0, 3] + ct * F[i, 1, 3]
            a23 = F[i, 2, 3]
        a20, a21, a22 = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
        for r in range(3):
            t0, t1, t2 = frames[i, r, 0], frames[i, r, 1], frames[i, r, 2]
            frames[i + 1, r, 0] = t0 * a00 + t1 * a10 + t2 * a20
            frames[i + 1, r, 1] = t0 * a01 + t1 * a11 + t2 * a21
            frames[i + 1, r, 2] = t0 * a02 + t1 * a12 + t2 * a22
            frames[i + 1, r, 3] = t0 * a03 + t1 * a13 + t2 * a23 + frames[i, r, 3]
        frames[i + 1, 3, 0] = 0.0
        frames[i + 1, 3, 1] = 0.0
        frames[i + 1, 3, 2] = 0.0
        frames[i + 1, 3, 3] = 1.0


@kernel(refcounts=False, entry=False)
def tool_frame(chain, frames, T):
    """T (4, 4) = X_n @ tool from one configuration's frames (n + 1, 4, 4) (the products of
    :func:`planners.kernels.rotation.affine_product`, entry by entry)."""
    n = frames.shape[0] - 1
    A = chain.tool
    for r in range(3):
        t0, t1, t2 = frames[n, r, 0], frames[n, r, 1], frames[n, r, 2]
        for c in range(4):
            T[r, c] = t0 * A[0, c] + t1 * A[1, c] + t2 * A[2, c]
        T[r, 3] += frames[n, r, 3]
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0


@kernel
def all_frames(chain, q):
    """q (m, n) -> every frame (m, n + 1, 4, 4); index 0 is X_0."""
    m, n = q.shape
    frames = np.empty((m, n + 1, 4, 4))
    for k in range(m):
        frames_of(chain, q, k, frames[k])
    return frames


@kernel
def tool_poses(chain, q):
    """q (m, n) -> world_T_tool (m, 4, 4)."""
    m, n = q.shape
    frames = np.empty((n + 1, 4, 4))
    out = np.empty((m, 4, 4))
    for k in range(m):
        frames_of(chain, q, k, frames)
        tool_frame(chain, frames, out[k])
    return out


@kernel
def tool_positions(chain, q):
    """The tool positions (m, 3) [m] of configurations q (m, n)."""
    m, n = q.shape
    tip = np.empty((m, 3))
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    for k in range(m):
        frames_of(chain, q, k, frames)
        tool_frame(chain, frames, T)
        tip[k, 0], tip[k, 1], tip[k, 2] = T[0, 3], T[1, 3], T[2, 3]
    return tip


@kernel(refcounts=False, entry=False)
def jacobian_from_frames(chain, frames, px, py, pz, J):
    """Geometric Jacobian (6, n) of the point p from one configuration's frames (n + 1, 4, 4):
    joint i moves along or about z of X_{i-1} (through its origin)."""
    n = frames.shape[0] - 1
    for i in range(n):
        zx, zy, zz = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        if chain.prismatic[i]:
            J[0, i], J[1, i], J[2, i] = zx, zy, zz
            J[3, i] = J[4, i] = J[5, i] = 0.0
            continue
        rx = px - frames[i, 0, 3]
        ry = py - frames[i, 1, 3]
        rz = pz - frames[i, 2, 3]
        J[0, i] = zy * rz - zz * ry
        J[1, i] = zz * rx - zx * rz
        J[2, i] = zx * ry - zy * rx
        J[3, i] = zx
        J[4, i] = zy
        J[5, i] = zz


@kernel
def jacobians(chain, q):
    """Geometric Jacobians of the tool frame in the world, q (m, n) -> (m, 6, n)."""
    m, n = q.shape
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((m, 6, n))
    for k in range(m):
        frames_of(chain, q, k, frames)
        tool_frame(chain, frames, T)
        jacobian_from_frames(chain, frames, T[0, 3], T[1, 3], T[2, 3], J[k])
    return J
