"""Compiled inner loops (numba): the one implementation of each hot geometric rule.

Planning calls forward kinematics, the IK error and its Jacobian, and capsule distances tens of
thousands of times on small batches, where numpy's per-call overhead (~1 us a ufunc) is most of
the cost. Each rule below is written once, as a scalar numba function, and looped over the
batch in compiled code; the public numpy-facing functions (:mod:`planners.kinematics`,
:mod:`planners.collision`, :mod:`planners.ik`, :mod:`planners.transforms`) are thin wrappers
that shape the arrays and call these. No ``fastmath``: the arithmetic is IEEE, as numpy's.

Conventions: transforms are 4x4 row-major; DH parameters as in :class:`planners.robots.Robot`
(``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, Eq. 1). The compiled code is cached on disk
(``cache=True``), so only the first import on a machine compiles it (a few seconds).
"""

from __future__ import annotations

import ctypes
import math
import os
import sys
import sysconfig
from pathlib import Path


def _load_tbb() -> bool:
    """Load Intel TBB (the ``tbb`` wheel, a dependency) before numba picks its threading layer.

    pip puts ``libtbb.so.12`` in the environment's own ``lib/`` folder, which is on the loader's
    path for the system interpreter but not in a virtual environment, where numba's TBB layer
    then fails to load and numba silently takes GNU OpenMP: not fork-safe (a child forked after
    a parallel kernel aborts) and it spins under load (numba issues 6108, 7148). Loaded here by
    its full path (RTLD_GLOBAL), the layer's own ``dlopen("libtbb.so.12")`` finds it by its
    soname. Returns whether it is loaded."""
    if not sys.platform.startswith("linux"):
        return False
    folders = dict.fromkeys(
        Path(p) / "lib" for p in (sys.prefix, sys.base_prefix, sysconfig.get_path("data"))
    )
    for folder in folders:
        lib = folder / "libtbb.so.12"
        if lib.is_file():
            try:
                ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
                return True
            except OSError:
                continue
    return False


TBB_LOADED = _load_tbb()

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

# The threading layer is chosen, not left to numba's search: one that survives fork (TBB, or
# numba's own workqueue where TBB is missing), never GNU OpenMP. A user's NUMBA_THREADING_LAYER
# wins.
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "forksafe"

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

# Rotation-error modes (see planners.ik): a full rotation log, none, or a free axis k = 0, 1, 2.
ROT_FULL = -1
ROT_NONE = -2

# Obstacle shape codes for obstacle_distances.
SPHERE, CAPSULE, BOX, CYLINDER = 0, 1, 2, 3
SHAPE_CODES = {"sphere": SPHERE, "capsule": CAPSULE, "box": BOX, "cylinder": CYLINDER}


# --- kinematics -----------------------------------------------------------------------------


@njit(cache=True)
def dh_matrix(theta, a, ca, sa, d, out):
    """The DH link transform A (Eq. 1) into out (4, 4); ca, sa = cos, sin of alpha."""
    ct, st = math.cos(theta), math.sin(theta)
    out[0, 0] = ct
    out[0, 1] = -st * ca
    out[0, 2] = st * sa
    out[0, 3] = a * ct
    out[1, 0] = st
    out[1, 1] = ct * ca
    out[1, 2] = -ct * sa
    out[1, 3] = a * st
    out[2, 0] = 0.0
    out[2, 1] = sa
    out[2, 2] = ca
    out[2, 3] = d
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def link_transforms(theta, a, alpha, d):
    """theta (m, n) [rad] (joint angle + offset) -> A (m, n, 4, 4)."""
    m, n = theta.shape
    out = np.empty((m, n, 4, 4))
    for k in range(m):
        for i in range(n):
            dh_matrix(theta[k, i], a[i], math.cos(alpha[i]), math.sin(alpha[i]), d[i], out[k, i])
    return out


@njit(cache=True)
def _affine_product(T, A, out):
    """out = T @ A for rigid transforms (last rows 0 0 0 1)."""
    for r in range(3):
        t0, t1, t2 = T[r, 0], T[r, 1], T[r, 2]
        for c in range(4):
            out[r, c] = t0 * A[0, c] + t1 * A[1, c] + t2 * A[2, c]
        out[r, 3] += T[r, 3]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def _chain(q, offset, a, ca, sa, d, base, frames):
    """Every DH frame of one configuration q (n,) into frames (n + 1, 4, 4); ca, sa: cos and
    sin of the DH alphas (n,). Each step is _affine_product(frames[i], dh_matrix(...)) with the
    link transform kept in registers: the same products in the same order, so the same bits
    (the zero entries' products included), 28 % faster than through a (4, 4) scratch."""
    frames[0] = base
    for i in range(q.shape[0]):
        theta = q[i] + offset[i]
        ct, st = math.cos(theta), math.sin(theta)
        cai, sai, ai, di = ca[i], sa[i], a[i], d[i]
        a00, a01, a02, a03 = ct, -st * cai, st * sai, ai * ct
        a10, a11, a12, a13 = st, ct * cai, -ct * sai, ai * st
        F, out = frames[i], frames[i + 1]
        for r in range(3):
            t0, t1, t2 = F[r, 0], F[r, 1], F[r, 2]
            out[r, 0] = t0 * a00 + t1 * a10 + t2 * 0.0
            out[r, 1] = t0 * a01 + t1 * a11 + t2 * sai
            out[r, 2] = t0 * a02 + t1 * a12 + t2 * cai
            out[r, 3] = t0 * a03 + t1 * a13 + t2 * di + F[r, 3]
        out[3, 0] = 0.0
        out[3, 1] = 0.0
        out[3, 2] = 0.0
        out[3, 3] = 1.0


@njit(cache=True)
def dh_frames(q, offset, a, alpha, d, base):
    """q (m, n) [rad] -> every DH frame in the world (m, n + 1, 4, 4); index 0 is the base."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    m, n = q.shape
    frames = np.empty((m, n + 1, 4, 4))
    for k in range(m):
        _chain(q[k], offset, a, ca, sa, d, base, frames[k])
    return frames


@njit(cache=True)
def _jacobian_from_frames(frames, p, J):
    """Geometric Jacobian (6, n) of the point p (3,) from the frames (n + 1, 4, 4) of one
    configuration: joint i turns about z of frame i-1 through its origin."""
    n = frames.shape[0] - 1
    for i in range(n):
        zx, zy, zz = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        rx = p[0] - frames[i, 0, 3]
        ry = p[1] - frames[i, 1, 3]
        rz = p[2] - frames[i, 2, 3]
        J[0, i] = zy * rz - zz * ry
        J[1, i] = zz * rx - zx * rz
        J[2, i] = zx * ry - zy * rx
        J[3, i] = zx
        J[4, i] = zy
        J[5, i] = zz


@njit(cache=True)
def jacobians(q, offset, a, alpha, d, base, tool):
    """Geometric Jacobians of the tool frame in the world, q (m, n) -> (m, 6, n)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    m, n = q.shape
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    J = np.empty((m, 6, n))
    for k in range(m):
        _chain(q[k], offset, a, ca, sa, d, base, frames)
        _affine_product(frames[n], tool, T)
        _jacobian_from_frames(frames, T[:3, 3], J[k])
    return J


# --- rotations ------------------------------------------------------------------------------


@njit(cache=True)
def rotation_log(R, out):
    """The log map of a rotation R (3, 3) into out (3,) [rad]: axis times angle, robust at 0 and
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


@njit(cache=True)
def rotation_logs(R):
    """R (m, 3, 3) -> rotation vectors (m, 3) [rad]."""
    m = R.shape[0]
    out = np.empty((m, 3))
    for k in range(m):
        rotation_log(R[k], out[k])
    return out


# --- the IK error (planners.ik's objective, Eq. 5) ----------------------------------------------


@njit(cache=True)
def pose_error(Tinv, T, mode, E, e):
    """e (6,) of the tool pose T against the target (Tinv = target_T_world): E = Tinv @ T;
    e[:3] its translation, e[3:] the rotation error of ``mode`` (planners.ik's docstring)."""
    _affine_product(Tinv, T, E)
    e[0], e[1], e[2] = E[0, 3], E[1, 3], E[2, 3]
    if mode == ROT_FULL:
        rotation_log(E[:3, :3], e[3:])
    elif mode == ROT_NONE:
        e[3] = e[4] = e[5] = 0.0
    else:
        k = mode
        ax, ay, az = E[0, k], E[1, k], E[2, k]  # tool axis k in the target frame
        # axis_k x a
        if k == 0:
            cx, cy, cz = 0.0, -az, ay
        elif k == 1:
            cx, cy, cz = az, 0.0, -ax
        else:
            cx, cy, cz = -ay, ax, 0.0
        s = math.sqrt(cx * cx + cy * cy + cz * cz)
        if s > 1e-300:
            f = math.atan2(s, E[k, k]) / s
            e[3], e[4], e[5] = cx * f, cy * f, cz * f
        else:
            e[3] = e[4] = e[5] = 0.0
            if E[k, k] < 0.0:  # axes exactly opposed: any perpendicular direction
                e[3 + (k + 1) % 3] = math.pi


@njit(cache=True)
def _error_jacobian(frames, T, Tinv, E, mode, J):
    """J (6, n): d e / d q at the configuration of ``frames``, in the target frame (e as in
    pose_error, whose E = Tinv @ T is given). The position rows are exact; the rotation rows are
    the Gauss-Newton ones, exact at the solution (e_r -> 0): the angular velocity for the full
    log, axis_k x (w x a) for a free axis."""
    n = frames.shape[0] - 1
    _jacobian_from_frames(frames, T[:3, 3], J)
    for i in range(n):  # into the target frame: v_t = R_inv v, w_t = R_inv w
        v0 = Tinv[0, 0] * J[0, i] + Tinv[0, 1] * J[1, i] + Tinv[0, 2] * J[2, i]
        v1 = Tinv[1, 0] * J[0, i] + Tinv[1, 1] * J[1, i] + Tinv[1, 2] * J[2, i]
        v2 = Tinv[2, 0] * J[0, i] + Tinv[2, 1] * J[1, i] + Tinv[2, 2] * J[2, i]
        w0 = Tinv[0, 0] * J[3, i] + Tinv[0, 1] * J[4, i] + Tinv[0, 2] * J[5, i]
        w1 = Tinv[1, 0] * J[3, i] + Tinv[1, 1] * J[4, i] + Tinv[1, 2] * J[5, i]
        w2 = Tinv[2, 0] * J[3, i] + Tinv[2, 1] * J[4, i] + Tinv[2, 2] * J[5, i]
        J[0, i], J[1, i], J[2, i] = v0, v1, v2
        if mode == ROT_FULL:
            J[3, i], J[4, i], J[5, i] = w0, w1, w2
        elif mode == ROT_NONE:
            J[3, i] = J[4, i] = J[5, i] = 0.0
        else:
            k = mode  # d(axis_k x a)/dq_i = axis_k x (w_i x a), a the tool's axis k
            ax, ay, az = E[0, k], E[1, k], E[2, k]
            dx, dy, dz = w1 * az - w2 * ay, w2 * ax - w0 * az, w0 * ay - w1 * ax
            if k == 0:
                J[3, i], J[4, i], J[5, i] = 0.0, -dz, dy
            elif k == 1:
                J[3, i], J[4, i], J[5, i] = dz, 0.0, -dx
            else:
                J[3, i], J[4, i], J[5, i] = -dy, dx, 0.0


@njit(cache=True)
def _pose_errors(q, target_inv, offset, a, alpha, d, base, tool, mode, out, rows):
    """e of the configurations q[b, k] for the b in rows, into out[b, k]."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    n = q.shape[2]
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    E = np.empty((4, 4))
    for b in rows:
        for k in range(q.shape[1]):
            _chain(q[b, k], offset, a, ca, sa, d, base, frames)
            _affine_product(frames[n], tool, T)
            pose_error(target_inv[b], T, mode, E, out[b, k])


@njit(cache=True)
def _ik_errors_serial(q, target_inv, offset, a, alpha, d, base, tool, mode):
    out = np.empty((q.shape[0], q.shape[1], 6))
    _pose_errors(q, target_inv, offset, a, alpha, d, base, tool, mode, out,
                 np.arange(q.shape[0]))  # fmt: skip
    return out


@njit(cache=True, parallel=True)
def _ik_errors_parallel(q, target_inv, offset, a, alpha, d, base, tool, mode, chunks):
    B = q.shape[0]
    out = np.empty((B, q.shape[1], 6))
    for c in prange(chunks):  # contiguous blocks of targets, one scratch set per block
        _pose_errors(q, target_inv, offset, a, alpha, d, base, tool, mode, out,
                     np.arange(c * B // chunks, (c + 1) * B // chunks))  # fmt: skip
    return out


PARALLEL_CONFIGURATIONS = 2048  # from this many configurations the IK error runs threaded
PARALLEL_TARGETS = 8  # from this many targets the LM runs threaded (below: no thread launch)


def ik_errors(q, target_inv, offset, a, alpha, d, base, tool, mode):
    """q (B, K, n), target_inv (B, 4, 4) -> e (B, K, 6): K configurations per target. Serial
    below PARALLEL_CONFIGURATIONS (a thread launch costs more than a swarm of 16 takes),
    threaded over blocks of targets above; the same bits either way."""
    B = q.shape[0]
    if B > 1 and B * q.shape[1] >= PARALLEL_CONFIGURATIONS:
        chunks = min(B, 4 * numba.get_num_threads())
        return _ik_errors_parallel(q, target_inv, offset, a, alpha, d, base, tool, mode, chunks)
    return _ik_errors_serial(q, target_inv, offset, a, alpha, d, base, tool, mode)


@njit(cache=True)
def _weighted_norms(e, weights):
    B, K = e.shape[0], e.shape[1]
    out = np.empty((B, K))
    for b in range(B):
        for k in range(K):
            s = 0.0
            for j in range(6):
                s += weights[j] * e[b, k, j] * e[b, k, j]
            out[b, k] = math.sqrt(s)
    return out


def ik_fitness(q, target_inv, offset, a, alpha, d, base, tool, mode, weights):
    """The Eq. 5 fitness sqrt(sum_k w_k e_k^2): q (B, K, n), target_inv (B, 4, 4) -> (B, K)."""
    return _weighted_norms(ik_errors(q, target_inv, offset, a, alpha, d, base, tool, mode),
                           weights)  # fmt: skip


@njit(cache=True)
def _residual(q, Tinv, offset, a, ca, sa, d, base, tool, mode, sw, frames, T, E, e, J):
    """e and J of one configuration, weighted by sqrt(weights); returns the cost sum w e^2."""
    cost = _cost(q, Tinv, offset, a, ca, sa, d, base, tool, mode, sw, frames, T, E, e)
    _error_jacobian(frames, T, Tinv, E, mode, J)
    return cost


@njit(cache=True)
def _cost(q, Tinv, offset, a, ca, sa, d, base, tool, mode, sw, frames, T, E, e):
    """e of one configuration and its cost sum w e^2; leaves frames, T and E of q behind, from
    which _error_jacobian gives its J."""
    n = q.shape[0]
    _chain(q, offset, a, ca, sa, d, base, frames)
    _affine_product(frames[n], tool, T)
    pose_error(Tinv, T, mode, E, e)
    cost = 0.0
    for j in range(6):
        cost += sw[j] * sw[j] * e[j] * e[j]
    return cost


@njit(cache=True)
def _solve_spd(A, g, x):
    """x = A^-1 g for a symmetric positive definite A (n, n), by Cholesky (A is overwritten)."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        s = math.sqrt(max(s, 1e-300))
        A[j, j] = s
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= A[i, k] * A[j, k]
            A[i, j] = t / s
    for i in range(n):
        t = g[i]
        for k in range(i):
            t -= A[i, k] * x[k]
        x[i] = t / A[i, i]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= A[k, i] * x[k]
        x[i] = t / A[i, i]


@njit(cache=True)
def lm_target(q, Tinv, offset, a, ca, sa, d, base, tool, mode, sw, lower, upper, tol_p2, tol_r2,
              max_iterations, cost, trace, e, stall_from=0, stall_window=0,
              stall_ratio=1.0):  # fmt: skip
    """Projected Levenberg-Marquardt for one target (see lm_refine), in place: q (K, n) its
    starts, tried one after another (each up to max_iterations) until one reaches the
    tolerances; cost (K,) their weighted squared errors and e (K, 6) their error vectors (a
    start not tried keeps its own); trace (max_iterations + 1, 6) the error per iteration of
    the last start tried. With
    stall_window > 0 a start is abandoned at iteration it >= stall_from once its cost is above
    stall_ratio times its cost stall_window iterations before (stalled: a relative-decrease
    test, as Ceres' function_tolerance, over a window).

    Returns (the iterations of all starts tried, the iterations of the last one)."""
    K, n = q.shape
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    E = np.empty((4, 4))
    J = np.empty((K, 6, n))
    e_new = np.empty(6)
    P = np.empty((6, n))  # sw^2 J, row by row
    H = np.empty((n, n))
    M = np.empty((n, n))
    g = np.empty(n)
    rhs = np.empty(n)
    step = np.empty(n)
    q_new = np.empty(n)
    blocked = np.zeros(n, dtype=np.bool_)
    lam = np.empty(K)
    history = np.empty(max_iterations + 1)  # the cost per iteration of the start being tried
    total = 0
    count = 0
    for k in range(K):
        cost[k] = _residual(
            q[k], Tinv, offset, a, ca, sa, d, base, tool, mode, sw, frames, T, E,
            e[k], J[k],
        )
        lam[k] = 1e-3
    for k in range(K):
        count = 0
        done = False
        fresh = True  # H and g are of this start's current J and e
        for it in range(max_iterations + 1):
            trace[it] = e[k]
            ep = e[k, 0] ** 2 + e[k, 1] ** 2 + e[k, 2] ** 2
            er = e[k, 3] ** 2 + e[k, 4] ** 2 + e[k, 5] ** 2
            if ep <= tol_p2 and er <= tol_r2:
                done = True
                break
            if it == max_iterations:
                break
            history[it] = cost[k]
            if (stall_window > 0 and it >= stall_from and it >= stall_window
                    and cost[k] > stall_ratio * history[it - stall_window]):  # fmt: skip
                break
            count += 1
            # H = (W^1/2 J)^T (W^1/2 J), g = (W^1/2 J)^T (W^1/2 e), once per accepted step (a
            # rejected one changes only the damping). Each term is ((sw J_ri) sw) times J_rj or
            # e_r, the left factor computed once: the same bits as multiplying out every term.
            if fresh:
                for i in range(n):
                    for r in range(6):
                        P[r, i] = sw[r] * J[k, r, i] * sw[r]
                for i in range(n):
                    gi = 0.0
                    for r in range(6):
                        gi += P[r, i] * e[k, r]
                    g[i] = gi
                    for j in range(i, n):
                        h = 0.0
                        for r in range(6):
                            h += P[r, i] * J[k, r, j]
                        H[i, j] = h
                        H[j, i] = h
                fresh = False
            for i in range(n):
                for j in range(n):
                    M[i, j] = H[i, j]
                M[i, i] += lam[k] * (H[i, i] + 1e-9)
                rhs[i] = -g[i]
            _solve_spd(M, rhs, step)
            any_blocked = False
            for i in range(n):
                x = q[k, i] + step[i]
                xc = min(max(x, lower[i]), upper[i])
                blocked[i] = xc != x
                any_blocked = any_blocked or blocked[i]
                q_new[i] = xc
            if any_blocked:
                # Fixed joints take their clipped step; the free ones solve
                # A_ff s_f = -(g_f + A_fb s_b) with A the damped matrix.
                for i in range(n):
                    step[i] = q_new[i] - q[k, i] if blocked[i] else 0.0
                for i in range(n):
                    if blocked[i]:
                        rhs[i] = step[i]
                    else:
                        t = g[i]
                        for j in range(n):
                            if blocked[j]:
                                Aij = H[i, j] + (lam[k] * (H[i, i] + 1e-9) if i == j else 0.0)
                                t += Aij * step[j]
                        rhs[i] = -t
                    for j in range(n):
                        if blocked[i] or blocked[j]:
                            M[i, j] = 1.0 if i == j else 0.0
                        else:
                            M[i, j] = H[i, j]
                    if not blocked[i]:
                        M[i, i] += lam[k] * (H[i, i] + 1e-9)
                _solve_spd(M, rhs, step)
                for i in range(n):
                    q_new[i] = min(max(q[k, i] + step[i], lower[i]), upper[i])
            # The Jacobian only for a step taken (a rejected one needs its cost alone).
            c_new = _cost(
                q_new, Tinv, offset, a, ca, sa, d, base, tool, mode, sw, frames, T, E, e_new
            )
            if c_new < cost[k]:
                _error_jacobian(frames, T, Tinv, E, mode, J[k])
                q[k] = q_new
                e[k] = e_new
                cost[k] = c_new
                lam[k] = max(lam[k] / 3.0, 1e-9)
                fresh = True
            else:
                lam[k] = min(lam[k] * 4.0, 1e9)
        for it in range(count + 1, max_iterations + 1):
            trace[it] = np.nan
        total += count
        if done:
            break
    return total, count


@njit(cache=True)
def _lm_outputs(q0, max_iterations):
    """The arrays lm_refine fills: q (a copy of q0), cost, counts, last, trace, errors."""
    B, K, _ = q0.shape
    return (
        q0.copy(), np.empty((B, K)), np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64),
        np.full((B, max_iterations + 1, 6), np.nan), np.empty((B, K, 6)),
    )  # fmt: skip


@njit(cache=True, parallel=True)
def _lm_refine_parallel(q0, target_inv, offset, a, alpha, d, base, tool, mode, weights, lower,
                        upper, tol_p2, tol_r2, max_iterations, stall_from, stall_window,
                        stall_ratio):  # fmt: skip
    """lm_refine on threads over the targets."""
    ca, sa, sw = np.cos(alpha), np.sin(alpha), np.sqrt(weights)
    q, cost, counts, last, trace, errors = _lm_outputs(q0, max_iterations)
    for b in prange(q.shape[0]):
        counts[b], last[b] = lm_target(q[b], target_inv[b], offset, a, ca, sa, d, base, tool,
                                       mode, sw, lower, upper, tol_p2, tol_r2, max_iterations,
                                       cost[b], trace[b], errors[b], stall_from,
                                       stall_window, stall_ratio)  # fmt: skip
    return q, np.sqrt(cost), counts, trace, last, errors


@njit(cache=True)
def _lm_refine_serial(q0, target_inv, offset, a, alpha, d, base, tool, mode, weights, lower,
                      upper, tol_p2, tol_r2, max_iterations, stall_from, stall_window,
                      stall_ratio):  # fmt: skip
    """lm_refine on one thread (the same bits: targets are independent)."""
    ca, sa, sw = np.cos(alpha), np.sin(alpha), np.sqrt(weights)
    q, cost, counts, last, trace, errors = _lm_outputs(q0, max_iterations)
    for b in range(q.shape[0]):
        counts[b], last[b] = lm_target(q[b], target_inv[b], offset, a, ca, sa, d, base, tool,
                                       mode, sw, lower, upper, tol_p2, tol_r2, max_iterations,
                                       cost[b], trace[b], errors[b], stall_from,
                                       stall_window, stall_ratio)  # fmt: skip
    return q, np.sqrt(cost), counts, trace, last, errors


def lm_refine(
    q0, target_inv, offset, a, alpha, d, base, tool, mode, weights, lower, upper, tol_p2, tol_r2,
    max_iterations, stall=(0, 0, 1.0),
):
    """Projected Levenberg-Marquardt on the weighted IK error (planners.ik), targets on
    threads from PARALLEL_TARGETS targets on (each on its own: the same bits whatever the
    batch or the threads).

    q0 (B, K, n): K starts per target, tried in order, target_inv (B, 4, 4). A target stops
    once one of its starts has |e_xyz|^2 <= tol_p2 and |e_r|^2 <= tol_r2. A step that would cross a joint limit
    holds that joint at the limit and re-solves the others with it fixed (an active-set step).
    stall = (from, window, ratio): abandon a start that stalls (lm_target); window 0: never.

    Returns:
        q (B, K, n), fitness (B, K) = sqrt(cost), iterations (B,) of all starts tried, trace
        (B, max_iterations + 1, 6): per iteration the error e of the last start tried (NaN
        once it stopped), that start's iterations (B,), and the error e (B, K, 6) of each
        returned q (the bits ik_errors gives for it).
    """
    fn = _lm_refine_parallel if q0.shape[0] >= PARALLEL_TARGETS else _lm_refine_serial
    return fn(
        q0, target_inv, offset, a, alpha, d, base, tool, mode, weights, lower, upper, tol_p2,
        tol_r2, max_iterations, int(stall[0]), int(stall[1]), float(stall[2]),
    )


# --- quintic peaks (planners.trajectory) -------------------------------------------------------


@njit(cache=True)
def _horner(c, deg, u):
    """sum_k c[k] u^k for k <= deg."""
    v = 0.0
    for k in range(deg, -1, -1):
        v = v * u + c[k]
    return v


@njit(cache=True)
def _max_abs_on_unit(c, deg):
    """max |p(u)| over u in [0, 1] for the polynomial p = c[0] + ... + c[deg] u^deg (deg <= 4):
    at the ends and at every root of p' in (0, 1). p' is monotone between the roots of p''
    (at most two, by the quadratic formula), so each of its roots is bracketed by a sign change
    on one of those pieces and found by bisection to the last bit."""
    d1 = np.zeros(4)  # p'
    for k in range(1, deg + 1):
        d1[k - 1] = k * c[k]
    best = max(abs(_horner(c, deg, 0.0)), abs(_horner(c, deg, 1.0)))
    if deg < 2:
        return best
    # Roots of p'' (degree deg - 2 <= 2) in (0, 1): the breakpoints.
    br = np.empty(4)
    br[0] = 0.0
    m = 1
    if deg >= 3:
        # p'' = c0 + c1 u + c2 u^2 (sum_k k (k - 1) c_k u^(k - 2))
        c0 = 2.0 * c[2]
        c1 = 6.0 * c[3]
        c2 = 12.0 * c[4] if deg >= 4 else 0.0
        scale = max(abs(c0), abs(c1), abs(c2), 1e-300)
        if abs(c2) > 1e-12 * scale:
            disc = c1 * c1 - 4.0 * c2 * c0
            if disc >= 0.0:
                sq = math.sqrt(disc)
                r1 = (-c1 - sq) / (2.0 * c2)
                r2 = (-c1 + sq) / (2.0 * c2)
                lo_r, hi_r = min(r1, r2), max(r1, r2)
                if 0.0 < lo_r < 1.0:
                    br[m] = lo_r
                    m += 1
                if 0.0 < hi_r < 1.0 and hi_r != lo_r:
                    br[m] = hi_r
                    m += 1
        elif abs(c1) > 1e-12 * scale:
            r = -c0 / c1
            if 0.0 < r < 1.0:
                br[m] = r
                m += 1
    br[m] = 1.0
    m += 1
    for i in range(m - 1):
        x0, x1 = br[i], br[i + 1]
        f0, f1 = _horner(d1, deg - 1, x0), _horner(d1, deg - 1, x1)
        if f0 == 0.0:
            best = max(best, abs(_horner(c, deg, x0)))
        if f1 == 0.0:
            best = max(best, abs(_horner(c, deg, x1)))
        if (f0 < 0.0) == (f1 < 0.0):
            continue
        for _ in range(200):
            xm = 0.5 * (x0 + x1)
            if xm <= x0 or xm >= x1:
                break
            fm = _horner(d1, deg - 1, xm)
            if (fm < 0.0) == (f0 < 0.0):
                x0, f0 = xm, fm
            else:
                x1 = xm
        best = max(best, abs(_horner(c, deg, x0)), abs(_horner(c, deg, x1)))
    return best


@njit(cache=True)
def quintic_peaks(b, T, peak_v, peak_a):
    """Exact max |qd| and max |qdd| per joint over [0, T] into peak_v, peak_a (n,), for the
    normalised quintic coefficients b (6, n) (q = sum_k b_k u^k, u = t / T)."""
    n = b.shape[1]
    vel = np.empty(5)
    acc = np.empty(5)
    for j in range(n):
        vel[0], vel[1], vel[2], vel[3], vel[4] = b[1, j], 2 * b[2, j], 3 * b[3, j], 4 * b[4, j], 5 * b[5, j]
        acc[0], acc[1], acc[2], acc[3], acc[4] = 2 * b[2, j], 6 * b[3, j], 12 * b[4, j], 20 * b[5, j], 0.0
        peak_v[j] = _max_abs_on_unit(vel, 4) / T
        peak_a[j] = _max_abs_on_unit(acc, 3) / (T * T)


@njit(cache=True)
def _quintic_into(q0, q1, T, v0, v1, b):
    """quintic_normalised with zero boundary accelerations, into b (6, n)."""
    for j in range(q0.shape[0]):
        dq = q1[j] - q0[j]
        V0, V1 = v0[j] * T, v1[j] * T
        b[0, j], b[1, j], b[2, j] = q0[j], V0, 0.0
        b[3, j] = 10 * dq - 6 * V0 - 4 * V1
        b[4, j] = -15 * dq + 8 * V0 + 7 * V1
        b[5, j] = 6 * dq - 3 * V0 - 3 * V1


@njit(cache=True)
def _quintic_within(q0, q1, T, v0, v1, vmax, amax, b, vel, acc):
    """Whether that quintic keeps every joint within vmax, amax (1e-12 relative); stops at the
    first joint that does not."""
    _quintic_into(q0, q1, T, v0, v1, b)
    for j in range(q0.shape[0]):
        vel[0], vel[1], vel[2], vel[3], vel[4] = b[1, j], 2 * b[2, j], 3 * b[3, j], 4 * b[4, j], 5 * b[5, j]
        if _max_abs_on_unit(vel, 4) / T > vmax[j] * (1 + 1e-12):
            return False
        acc[0], acc[1], acc[2], acc[3], acc[4] = 2 * b[2, j], 6 * b[3, j], 12 * b[4, j], 20 * b[5, j], 0.0
        if _max_abs_on_unit(acc, 3) / (T * T) > amax[j] * (1 + 1e-12):
            return False
    return True


@njit(cache=True)
def tight_duration(q0, q1, v0, v1, vmax, amax, T_start):
    """Smallest T (bisection, 50 halvings after growing T_start by 1.25 until feasible) for
    which the quintic q0 -> q1 with boundary velocities v0, v1 (zero accelerations) is within
    the limits; -1.0 if growing 60 times never got there."""
    b = np.empty((6, q0.shape[0]))
    pv = np.empty(5)
    pa = np.empty(5)
    T_hi = T_start
    ok = False
    for _ in range(60):
        if _quintic_within(q0, q1, T_hi, v0, v1, vmax, amax, b, pv, pa):
            ok = True
            break
        T_hi *= 1.25
    if not ok:
        return -1.0
    T_lo = 0.25 * T_hi
    for _ in range(50):
        mid = 0.5 * (T_lo + T_hi)
        if _quintic_within(q0, q1, mid, v0, v1, vmax, amax, b, pv, pa):
            T_hi = mid
        else:
            T_lo = mid
    return T_hi


# --- distances ------------------------------------------------------------------------------


@njit(cache=True)
def point_segment(px, py, pz, ax, ay, az, bx, by, bz):
    """Distance from the point p to the segment [a, b]."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    t = ((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / max(dx * dx + dy * dy + dz * dz, 1e-300)
    t = min(max(t, 0.0), 1.0)
    ex, ey, ez = ax + t * dx - px, ay + t * dy - py, az + t * dz - pz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True)
def segment_segment(p1, q1, p2, q2):
    """Distance between segments [p1, q1] and [p2, q2] (each (3,)), after Ericson, Real-Time
    Collision Detection 5.1.9; handles parallel and degenerate segments."""
    d1x, d1y, d1z = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    d2x, d2y, d2z = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    rx, ry, rz = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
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
                point_segment(p1[0], p1[1], p1[2], p2[0], p2[1], p2[2], q2[0], q2[1], q2[2]),
                point_segment(q1[0], q1[1], q1[2], p2[0], p2[1], p2[2], q2[0], q2[1], q2[2]),
                point_segment(p2[0], p2[1], p2[2], p1[0], p1[1], p1[2], q1[0], q1[1], q1[2]),
                point_segment(q2[0], q2[1], q2[2], p1[0], p1[1], p1[2], q1[0], q1[1], q1[2]),
            )
            if denom <= 0.0:
                return best
            s = min(max((b * f - c * e) / denom, 0.0), 1.0)
            t = min(max((b * s + f) / e, 0.0), 1.0)
            ex = p1[0] + s * d1x - p2[0] - t * d2x
            ey = p1[1] + s * d1y - p2[1] - t * d2y
            ez = p1[2] + s * d1z - p2[2] - t * d2z
            return min(best, math.sqrt(ex * ex + ey * ey + ez * ez))
        # s on the infinite lines, clamped
        s = min(max((b * f - c * e) / max(denom, tiny), 0.0), 1.0)
        t = (b * s + f) / max(e, tiny)
        if t < 0.0 or t > 1.0:  # clamp t and recompute s for it
            t = min(max(t, 0.0), 1.0)
            s = min(max((t * b - c) / max(a, tiny), 0.0), 1.0)
    ex = p1[0] + s * d1x - p2[0] - t * d2x
    ey = p1[1] + s * d1y - p2[1] - t * d2y
    ez = p1[2] + s * d1z - p2[2] - t * d2z
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True)
def box_sdf(x, y, z, hx, hy, hz):
    """Signed distance of the point (x, y, z), in the box frame, to a box of half extents h."""
    qx, qy, qz = abs(x) - hx, abs(y) - hy, abs(z) - hz
    ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
    return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(max(qx, qy), qz), 0.0)


@njit(cache=True)
def cylinder_sdf(x, y, z, radius, half_length):
    """Signed distance of the point (x, y, z), in the cylinder frame (axis z), to the solid."""
    w0 = math.sqrt(x * x + y * y) - radius
    w1 = abs(z) - half_length
    o0, o1 = max(w0, 0.0), max(w1, 0.0)
    return math.sqrt(o0 * o0 + o1 * o1) + min(max(w0, w1), 0.0)


@njit(cache=True)
def _sdf(shape, x, y, z, size):
    if shape == BOX:
        return box_sdf(x, y, z, size[0], size[1], size[2])
    return cylinder_sdf(x, y, z, size[0], size[1])


@njit(cache=True)
def min_sdf_along_segment(shape, la, lb, size, iterations):
    """min over t in [0, 1] of the convex SDF(la + t (lb - la)) of a box or cylinder (points in
    its frame), by golden-section search (bracket GOLDEN^iterations of the segment)."""
    dx, dy, dz = lb[0] - la[0], lb[1] - la[1], lb[2] - la[2]
    lo, hi = 0.0, 1.0
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1 = _sdf(shape, la[0] + x1 * dx, la[1] + x1 * dy, la[2] + x1 * dz, size)
    f2 = _sdf(shape, la[0] + x2 * dx, la[1] + x2 * dy, la[2] + x2 * dz, size)
    for _ in range(iterations):
        if f1 < f2:  # the minimum lies in [lo, x2]
            hi = x2
            x2 = x1
            x1 = hi - GOLDEN * (hi - lo)
            f2 = f1
            f1 = _sdf(shape, la[0] + x1 * dx, la[1] + x1 * dy, la[2] + x1 * dz, size)
        else:
            lo = x1
            x1 = x2
            x2 = lo + GOLDEN * (hi - lo)
            f1 = f2
            f2 = _sdf(shape, la[0] + x2 * dx, la[1] + x2 * dy, la[2] + x2 * dz, size)
    ends = min(_sdf(shape, la[0], la[1], la[2], size), _sdf(shape, lb[0], lb[1], lb[2], size))
    return min(min(f1, f2), ends)


@njit(cache=True)
def capsule_obstacle(p0, p1, radius, shape, pos, rot, size, iterations, cutoff, la, lb):
    """Signed distance [m] of the capsule [p0, p1] (radius) to one obstacle (shape code, centre
    pos (3,), rotation rot (3, 3), size (3,) as planners.geometry.Obstacle). Boxes and cylinders
    whose bounding-sphere lower bound exceeds ``cutoff`` return that bound. la, lb: scratch (3,)."""
    if shape == SPHERE:
        return (
            point_segment(pos[0], pos[1], pos[2], p0[0], p0[1], p0[2], p1[0], p1[1], p1[2])
            - radius
            - size[0]
        )
    if shape == CAPSULE:
        for j in range(3):
            la[j] = pos[j] - rot[j, 2] * size[1]
            lb[j] = pos[j] + rot[j, 2] * size[1]
        return segment_segment(p0, p1, la, lb) - radius - size[0]
    for j in range(3):  # into the obstacle's frame: x_local = R^T (x - c)
        la[j] = rot[0, j] * (p0[0] - pos[0]) + rot[1, j] * (p0[1] - pos[1]) + rot[2, j] * (p0[2] - pos[2])
        lb[j] = rot[0, j] * (p1[0] - pos[0]) + rot[1, j] * (p1[1] - pos[1]) + rot[2, j] * (p1[2] - pos[2])
    if shape == BOX:
        bound = math.sqrt(size[0] ** 2 + size[1] ** 2 + size[2] ** 2)
    else:
        bound = math.hypot(size[0], size[1])
    mx, my, mz = 0.5 * (la[0] + lb[0]), 0.5 * (la[1] + lb[1]), 0.5 * (la[2] + lb[2])
    half_len = 0.5 * math.sqrt((lb[0] - la[0]) ** 2 + (lb[1] - la[1]) ** 2 + (lb[2] - la[2]) ** 2)
    lower = math.sqrt(mx * mx + my * my + mz * mz) - half_len - bound - radius
    if lower > cutoff:
        return lower
    return min_sdf_along_segment(shape, la, lb, size, iterations) - radius


@njit(cache=True)
def obstacle_distances(p0, p1, radii, shapes, pos, rot, size, iterations, cutoff):
    """Capsules (m, C, 3) endpoints and radii (C,) against obstacles (O,) -> (m, C, O) [m]."""
    m, C = p0.shape[0], p0.shape[1]
    O = shapes.shape[0]
    out = np.empty((m, C, O))
    la = np.empty(3)
    lb = np.empty(3)
    for k in range(m):
        for c in range(C):
            for o in range(O):
                out[k, c, o] = capsule_obstacle(
                    p0[k, c], p1[k, c], radii[c], shapes[o], pos[o], rot[o], size[o], iterations,
                    cutoff, la, lb,
                )
    return out


@njit(cache=True)
def pair_distances(p0, p1, radii, pairs):
    """Signed distances between capsule pairs (P, 2) of capsules (m, C, 3) -> (m, P) [m]."""
    m, P = p0.shape[0], pairs.shape[0]
    out = np.empty((m, P))
    for k in range(m):
        for j in range(P):
            i0, i1 = pairs[j, 0], pairs[j, 1]
            out[k, j] = segment_segment(p0[k, i0], p1[k, i0], p0[k, i1], p1[k, i1]) - (
                radii[i0] + radii[i1]
            )
    return out


@njit(cache=True)
def segment_segment_many(p1, q1, p2, q2):
    """Row-wise segment_segment over (N, 3) arrays -> (N,)."""
    N = p1.shape[0]
    out = np.empty(N)
    for k in range(N):
        out[k] = segment_segment(p1[k], q1[k], p2[k], q2[k])
    return out


@njit(cache=True)
def point_segment_many(p, a, b):
    """Row-wise point_segment over (N, 3) arrays -> (N,)."""
    N = p.shape[0]
    out = np.empty(N)
    for k in range(N):
        out[k] = point_segment(p[k, 0], p[k, 1], p[k, 2], a[k, 0], a[k, 1], a[k, 2], b[k, 0], b[k, 1], b[k, 2])
    return out


@njit(cache=True)
def sdf_many(shape, p, size):
    """Row-wise box or cylinder SDF of points p (N, 3) with sizes (N, 3) -> (N,)."""
    N = p.shape[0]
    out = np.empty(N)
    for k in range(N):
        out[k] = _sdf(shape, p[k, 0], p[k, 1], p[k, 2], size[k])
    return out


@njit(cache=True)
def capsule_endpoints(frames, d, cap_link, cap_is_d, p0, p1):
    """Capsule endpoints p0, p1 (C, 3) from one configuration's DH frames (n + 1, 4, 4), as
    planners.geometry.capsule_segments: link i's ``d`` capsule runs from the origin of frame
    i-1 along its z by d_i, its ``a`` capsule from there to the origin of frame i."""
    for c in range(cap_link.shape[0]):
        i = cap_link[c]  # 1-based link
        for j in range(3):
            mid = frames[i - 1, j, 3] + d[i - 1] * frames[i - 1, j, 2]
            if cap_is_d[c]:
                p0[c, j] = frames[i - 1, j, 3]
                p1[c, j] = mid
            else:
                p0[c, j] = mid
                p1[c, j] = frames[i, j, 3]


@njit(cache=True)
def _sphere_gap(a0, a1, b0, b1):
    """A lower bound of the distance between segments [a0, a1] and [b0, b1]: the distance of
    their midpoints less both half lengths."""
    ha = 0.5 * math.sqrt((a1[0] - a0[0]) ** 2 + (a1[1] - a0[1]) ** 2 + (a1[2] - a0[2]) ** 2)
    hb = 0.5 * math.sqrt((b1[0] - b0[0]) ** 2 + (b1[1] - b0[1]) ** 2 + (b1[2] - b0[2]) ** 2)
    dx = 0.5 * (a0[0] + a1[0] - b0[0] - b1[0])
    dy = 0.5 * (a0[1] + a1[1] - b0[1] - b1[1])
    dz = 0.5 * (a0[2] + a1[2] - b0[2] - b1[2])
    return math.sqrt(dx * dx + dy * dy + dz * dz) - ha - hb


@njit(cache=True)
def _configuration_query(
    qk, offset, a, ca, sa, d, base, tool, cap_link, cap_is_d, radii, shapes, pos, rot, size,
    iterations, floor_caps, floor_height, pairs, margins, cutoff, slack_only, ceiling,
    frames, T, p0, p1, la, lb, out, k, tip,
):  # fmt: skip
    """world_query's pass for one configuration qk (n,) into row k of out (8 arrays: obstacle,
    its obstacle and capsule, floor, its capsule, self, its pair, slack) and tip; returns the
    slack. ``ceiling`` [m] (with slack_only): a slack at or above it need not be exact (a pair
    that cannot take the slack below it is skipped; +inf for none). The rest is scratch."""
    obstacle, obstacle_index, obstacle_cap, floor, floor_cap, self_d, self_pair, slack = out
    n = qk.shape[0]
    C, O, P, F = cap_link.shape[0], shapes.shape[0], pairs.shape[0], floor_caps.shape[0]
    mo, mf, ms = margins[0], margins[1], margins[2]
    obstacle[k] = np.inf
    floor[k] = np.inf
    self_d[k] = np.inf
    obstacle_index[k] = obstacle_cap[k] = floor_cap[k] = self_pair[k] = 0
    _chain(qk, offset, a, ca, sa, d, base, frames)
    _affine_product(frames[n], tool, T)
    tip[k, 0], tip[k, 1], tip[k, 2] = T[0, 3], T[1, 3], T[2, 3]
    capsule_endpoints(frames, d, cap_link, cap_is_d, p0, p1)
    s = ceiling if slack_only else np.inf  # the smallest slack so far (or the ceiling)
    for j in range(F):
        f = floor_caps[j]
        v = min(p0[f, 2], p1[f, 2]) - radii[f] - floor_height
        if v < floor[k]:
            floor[k], floor_cap[k] = v, f
    s = min(s, floor[k] - mf)
    for j in range(P):
        i0, i1 = pairs[j, 0], pairs[j, 1]
        # Bounding spheres first: a pair that cannot beat what is needed is not solved.
        need = min(self_d[k], s + ms) if slack_only else self_d[k]
        r01 = radii[i0] + radii[i1]
        if _sphere_gap(p0[i0], p1[i0], p0[i1], p1[i1]) - r01 >= need:
            continue
        v = segment_segment(p0[i0], p1[i0], p0[i1], p1[i1]) - r01
        if v < self_d[k]:
            self_d[k], self_pair[k] = v, j
    s = min(s, self_d[k] - ms)
    for c in range(C):
        for o in range(O):
            need = min(obstacle[k], s + mo) if slack_only else obstacle[k]
            v = capsule_obstacle(
                p0[c], p1[c], radii[c], shapes[o], pos[o], rot[o], size[o], iterations,
                min(cutoff, need), la, lb,
            )
            if v < obstacle[k]:
                obstacle[k], obstacle_index[k], obstacle_cap[k] = v, o, c
    # The true slack, not the ceiling: min over the kinds' (possibly inexact above it) minima.
    slack[k] = min(floor[k] - mf, self_d[k] - ms, obstacle[k] - mo)
    return slack[k]


@njit(cache=True)
def _query_outputs(m):
    return (
        np.full(m, np.inf), np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64),
        np.full(m, np.inf), np.zeros(m, dtype=np.int64), np.full(m, np.inf),
        np.zeros(m, dtype=np.int64), np.empty(m),
    )  # fmt: skip


@njit(cache=True, parallel=True)
def world_query(
    q, offset, a, alpha, d, base, tool, cap_link, cap_is_d, radii, shapes, pos, rot, size,
    iterations, floor_caps, floor_height, pairs, margins, cutoff, slack_only,
):
    """One pass per configuration q (m, n): forward kinematics, the capsules, and the smallest
    distance of each kind with where it is, the slack and the tool position.

    Args:
        margins: (3,) [m] obstacle, floor and self margins (for the slack).
        cutoff: obstacle distances are exact below it (boxes and cylinders whose bounding-sphere
            lower bound exceeds it return that bound).
        slack_only: only the slack needs to be exact: a pair that cannot lower the smallest
            slack so far is skipped, so the per-kind minima may then be larger than the truth
            (never smaller). Without it every per-kind minimum is exact (a pair whose lower
            bound exceeds its kind's smallest so far is skipped, which changes no minimum).

    Returns:
        obstacle (m,) [m] (+inf without obstacles), its obstacle (m,) and capsule (m,) index;
        floor (m,) [m] and its capsule (m,); self (m,) [m] and its pair (m,) index into pairs;
        slack (m,) [m] = min(obstacle - margins[0], floor - margins[1], self - margins[2]);
        tool positions (m, 3) [m].
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    m, n = q.shape
    C = cap_link.shape[0]
    out = _query_outputs(m)
    tip = np.empty((m, 3))
    chunk = 64
    for block in prange((m + chunk - 1) // chunk):  # independent configurations: threads
        frames = np.empty((n + 1, 4, 4))  # change no bit
        T = np.empty((4, 4))
        p0 = np.empty((C, 3))
        p1 = np.empty((C, 3))
        la = np.empty(3)
        lb = np.empty(3)
        for k in range(block * chunk, min(m, (block + 1) * chunk)):
            _configuration_query(
                q[k], offset, a, ca, sa, d, base, tool, cap_link, cap_is_d, radii, shapes,
                pos, rot, size, iterations, floor_caps, floor_height, pairs, margins, cutoff,
                slack_only, np.inf, frames, T, p0, p1, la, lb, out, k, tip,
            )  # fmt: skip
    return out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], tip


@njit(cache=True, parallel=True)
def bounded_violations(
    q, order, base_value, bound, mean_weight, max_weight, offset, a, alpha, d, base, tool,
    cap_link, cap_is_d, radii, shapes, pos, rot, size, iterations, floor_caps, floor_height,
    pairs, margins, cutoff,
):  # fmt: skip
    """The clearance penalty of the via-point search, stopping early per particle.

    q (L, N, n): N samples of each of L particles' paths. Each particle's violations
    v = max(-slack, 0) (world_query's slack, exact wherever it is negative) are taken at the
    samples in ``order`` (N,) while base_value + mean_weight sum(v) / N + max_weight max(v),
    a lower bound of its fitness, stays below bound (L,) (with a 1e-12 relative guard).

    Returns:
        violation (L, N) at the samples' own positions (0 where not taken), done (L,) whether
        every sample was taken, and lower (L,): the lower bound where a particle stopped
        (>= its bound), else the last one.
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    L, N, n = q.shape
    C = cap_link.shape[0]
    violation = np.zeros((L, N))
    done = np.ones(L, dtype=np.bool_)
    lower = np.empty(L)
    for l in prange(L):
        frames = np.empty((n + 1, 4, 4))
        T = np.empty((4, 4))
        p0 = np.empty((C, 3))
        p1 = np.empty((C, 3))
        la = np.empty(3)
        lb = np.empty(3)
        out = _query_outputs(1)
        tip = np.empty((1, 3))
        total, worst = 0.0, 0.0
        lower[l] = base_value[l]
        for j in order:
            s = _configuration_query(
                q[l, j], offset, a, ca, sa, d, base, tool, cap_link, cap_is_d, radii, shapes,
                pos, rot, size, iterations, floor_caps, floor_height, pairs, margins, cutoff,
                True, 0.0, frames, T, p0, p1, la, lb, out, 0, tip,
            )  # fmt: skip
            v = max(-s, 0.0)
            violation[l, j] = v
            total += v
            worst = max(worst, v)
            lower[l] = base_value[l] + mean_weight * total / N + max_weight * worst
            if lower[l] * (1.0 - 1e-12) >= bound[l]:
                done[l] = False
                break
    return violation, done, lower


@njit(cache=True, parallel=True)
def tool_positions(q, offset, a, alpha, d, base, tool):
    """The tool positions (m, 3) [m] of configurations q (m, n): the same forward kinematics,
    bit for bit, as world_query's, without any distance."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    m, n = q.shape
    tip = np.empty((m, 3))
    chunk = 64
    for block in prange((m + chunk - 1) // chunk):
        frames = np.empty((n + 1, 4, 4))
        T = np.empty((4, 4))
        for k in range(block * chunk, min(m, (block + 1) * chunk)):
            _chain(q[k], offset, a, ca, sa, d, base, frames)
            _affine_product(frames[n], tool, T)
            tip[k, 0], tip[k, 1], tip[k, 2] = T[0, 3], T[1, 3], T[2, 3]
    return tip


# --- straight-line tracking (planners.trajectory.cartesian_segment) ---------------------------


@njit(cache=True)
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


@njit(cache=True)
def line_pose(p0, p1, qa, qb, s, rotation_free, R_fixed, T):
    """world_T_target (4, 4) into T of the straight line's pose at fraction s: position linear
    from p0 to p1, orientation the slerp from qa to qb (or R_fixed where it is free)."""
    if rotation_free:
        T[:3, :3] = R_fixed
    else:
        slerp_matrix(qa, qb, s, T[:3, :3])
    for i in range(3):
        T[i, 3] = p0[i] + s * (p1[i] - p0[i])
    T[3, 0] = T[3, 1] = T[3, 2] = 0.0
    T[3, 3] = 1.0


@njit(cache=True)
def line_poses(p0, p1, qa, qb, s):
    """Poses (N, 4, 4) of the straight line at fractions s (N,) (planners.path.ctraj)."""
    out = np.empty((s.shape[0], 4, 4))
    for k in range(s.shape[0]):
        line_pose(p0, p1, qa, qb, s[k], False, out[k, :3, :3], out[k])
    return out


@njit(cache=True)
def _invert_rigid(T, out):
    """out = T^-1 for a rigid transform T (4, 4)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = T[j, i]
        out[i, 3] = -(T[0, i] * T[0, 3] + T[1, i] * T[1, 3] + T[2, i] * T[2, 3])
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def dls_step_to(q, Tinv, offset, a, ca, sa, d, base, tool, mode, sw, lower, upper, tp2, tr2,
                iterations, mu2):  # fmt: skip
    """Minimum-joint-motion IK from q (n,), in place: damped least-squares steps ``dq = -J^T
    (J J^T + mu2 I)^-1 e`` (weighted rows; the smallest joint motion that removes the error, so
    joints the target leaves free do not move), each clipped to the limits. Returns whether
    |e_xyz|^2 <= tp2 and |e_r|^2 <= tr2 was reached."""
    n = q.shape[0]
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    E = np.empty((4, 4))
    e = np.empty(6)
    J = np.empty((6, n))
    G = np.empty((6, 6))
    rhs = np.empty(6)
    y = np.empty(6)
    for _ in range(iterations + 1):
        _residual(q, Tinv, offset, a, ca, sa, d, base, tool, mode, sw, frames, T, E, e, J)
        if e[0] ** 2 + e[1] ** 2 + e[2] ** 2 <= tp2 and e[3] ** 2 + e[4] ** 2 + e[5] ** 2 <= tr2:
            return True
        for r in range(6):
            rhs[r] = sw[r] * e[r]
            for c in range(r, 6):
                g = 0.0
                for i in range(n):
                    g += sw[r] * J[r, i] * sw[c] * J[c, i]
                G[r, c] = g
                G[c, r] = g
            G[r, r] += mu2
        _solve_spd(G, rhs, y)
        for i in range(n):
            step = 0.0
            for r in range(6):
                step -= sw[r] * J[r, i] * y[r]
            q[i] = min(max(q[i] + step, lower[i]), upper[i])
    return False


@njit(cache=True)
def track_line(
    q_start, p0, p1, qa, qb, rotation_free, R_fixed, offset, a, alpha, d, base, tool, mode,
    weights, lower, upper, ds0, fine_step, max_jump, tol_p, tol_r, lm_margin,
):
    """IK along the straight line from p0 to p1 (orientation slerp qa -> qb), each point started
    from the last extrapolated by its velocity; a step whose joints move more than fine_step is
    halved (down to 1e-6 of the line), a larger move than max_jump is a branch jump.

    Returns:
        s (M,), q (M, n), status (0 ok; 1 out of reach at s_fail; 2 branch jump of ``value`` rad
        between s_prev and s_fail), s_prev, s_fail, value (the jump [rad], or the position
        error [m] for status 1), orientation error [rad] for status 1, and the configuration
        (n,) the tracker ended on (for status 1 its best try at s_fail).
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    n = q_start.shape[0]
    cap = 1024
    s_out = np.empty(cap)
    q_out = np.empty((cap, n))
    s_out[0] = 0.0
    q_out[0] = q_start
    M = 1
    prev = q_start.copy()
    velocity = np.zeros(n)
    guess = np.empty((1, 1, n))
    Tinv = np.empty((1, 4, 4))
    Tline = np.empty((4, 4))
    e = np.empty(6)
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    E = np.empty((4, 4))
    tp2, tr2 = (lm_margin * tol_p) ** 2, (lm_margin * tol_r) ** 2
    sw = np.sqrt(weights)
    cost = np.empty(1)
    trace = np.empty((101, 6))
    e_lm = np.empty((1, 6))  # the LM's error of its start
    q_min = np.empty(n)
    s_now, ds = 0.0, ds0
    while s_now < 1.0 - 1e-12:
        s_next = s_now + ds if s_now + ds < 1.0 - 1e-9 else 1.0
        step_frac = (s_next - s_now) / ds0
        line_pose(p0, p1, qa, qb, s_next, rotation_free, R_fixed, Tline)
        _invert_rigid(Tline, Tinv[0])
        for i in range(n):
            guess[0, 0, i] = min(max(prev[i] + velocity[i] * step_frac, lower[i]), upper[i])
        # First the smallest joint motion from the last point (damped least squares: joints the
        # target leaves free stay put); then LM from the extrapolated guess, then from the last
        # point with more iterations.
        for i in range(n):
            q_min[i] = prev[i]
        pe = oe = 0.0
        ok = dls_step_to(
            q_min, Tinv[0], offset, a, ca, sa, d, base, tool, mode, sw, lower, upper, tp2, tr2,
            30, 1e-8,
        )
        if ok:
            for i in range(n):
                guess[0, 0, i] = q_min[i]
        for attempt in range(0 if ok else 2):
            if attempt == 1:  # from the last point itself, with more iterations
                for i in range(n):
                    guess[0, 0, i] = min(max(prev[i], lower[i]), upper[i])
            its = 30 if attempt == 0 else 100
            lm_target(
                guess[0], Tinv[0], offset, a, ca, sa, d, base, tool, mode, sw, lower, upper,
                tp2, tr2, its, cost, trace[: its + 1], e_lm,
            )
            _chain(guess[0, 0], offset, a, ca, sa, d, base, frames)
            _affine_product(frames[n], tool, T)
            pose_error(Tinv[0], T, mode, E, e)
            pe = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
            oe = math.sqrt(e[3] ** 2 + e[4] ** 2 + e[5] ** 2)
            if pe <= tol_p and oe <= tol_r:
                ok = True
                break
        if not ok:
            return s_out[:M], q_out[:M], 1, s_now, s_next, pe, oe, guess[0, 0].copy()
        q = guess[0, 0]
        jump = 0.0
        for i in range(n):
            jump = max(jump, abs(q[i] - prev[i]))
        if jump > fine_step and s_next - s_now > 1e-6:
            ds = 0.5 * (s_next - s_now)
            continue
        if jump > max_jump:
            return s_out[:M], q_out[:M], 2, s_now, s_next, jump, 0.0, q.copy()
        for i in range(n):
            velocity[i] = (q[i] - prev[i]) / step_frac
            prev[i] = q[i]
        if M == s_out.shape[0]:
            s_big = np.empty(2 * M)
            q_big = np.empty((2 * M, n))
            s_big[:M] = s_out
            q_big[:M] = q_out
            s_out, q_out = s_big, q_big
        s_out[M] = s_next
        q_out[M] = prev
        M += 1
        s_now, ds = s_next, min(ds0, 2.0 * ds)
    return s_out[:M], q_out[:M], 0, s_now, 1.0, 0.0, 0.0, prev.copy()


# --- the swarm's update (planners.pso, Algorithm I steps 4-6) ----------------------------------


@njit(cache=True)
def swarm_move(X, V, pb, social, r1, r2, w, c1, c2, vmax, lo, hi):
    """In place, for X, V, pb, r1, r2 (b, P, D): ``V = w V + c1 r1 (pb - X) + c2 r2 (social -
    X)`` (social (b, 1, D): the global best, or (b, P, D): each particle's neighbourhood best),
    V clamped to +-vmax (b, D), ``X = X + V`` clipped to [lo, hi] (b, D), and V zeroed in every
    clipped component. The same operations in the same order as numpy's, so the same bits."""
    b, P, D = X.shape
    shared = social.shape[1] == 1
    for i in range(b):
        for p in range(P):
            sp = 0 if shared else p
            for j in range(D):
                x = X[i, p, j]
                v = w * V[i, p, j] + c1 * r1[i, p, j] * (pb[i, p, j] - x) + c2 * r2[i, p, j] * (
                    social[i, sp, j] - x
                )
                v = min(max(v, -vmax[i, j]), vmax[i, j])
                x = x + v
                if x < lo[i, j] or x > hi[i, j]:
                    x = min(max(x, lo[i, j]), hi[i, j])
                    v = 0.0
                X[i, p, j] = x
                V[i, p, j] = v


@njit(cache=True)
def swarm_bests(X, F, pb, pbf, gbest, gbest_f):
    """In place: personal bests pb (b, P, D), pbf (b, P) take X, F where F < pbf; the global
    best gbest (b, D), gbest_f (b,) takes the best personal best (the first of equals) where it
    is better."""
    b, P, D = X.shape
    for i in range(b):
        g = 0
        for p in range(P):
            if F[i, p] < pbf[i, p]:
                pbf[i, p] = F[i, p]
                for j in range(D):
                    pb[i, p, j] = X[i, p, j]
            if pbf[i, p] < pbf[i, g]:
                g = p
        if pbf[i, g] < gbest_f[i]:
            gbest_f[i] = pbf[i, g]
            for j in range(D):
                gbest[i, j] = pb[i, g, j]
