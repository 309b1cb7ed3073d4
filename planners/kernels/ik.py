"""The IK error (the paper's Eq. 5, made precise in :mod:`planners.ik`), its Jacobian and the
projected Levenberg-Marquardt that polishes a swarm's answer, in compiled code."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from planners.kernels import kernel
from planners.kernels.chain import frames_of, jacobian_from_frames, tool_frame
from planners.kernels.rotation import affine_product, rotation_log

# Rotation-error modes (see planners.ik): a full rotation log, none, or a free axis k = 0, 1, 2.
ROT_FULL = -1
ROT_NONE = -2


@kernel(refcounts=False, entry=False)
def pose_error(Tinv, T, mode, E, e):
    """e (6,) of the tool pose T against the target (Tinv = target_T_world): E = Tinv @ T;
    e[:3] its translation, e[3:] the rotation error of ``mode`` (planners.ik's docstring)."""
    affine_product(Tinv, T, E)
    e[0], e[1], e[2] = E[0, 3], E[1, 3], E[2, 3]
    if mode == ROT_FULL:
        rotation_log(E, e[3:])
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


@kernel(refcounts=False, entry=False)
def error_jacobian(chain, frames, T, Tinv, E, mode, J):
    """J (6, n): d e / d q at the configuration of ``frames``, in the target frame (e as in
    pose_error, whose E = Tinv @ T is given). The position rows are exact; the rotation rows are
    the Gauss-Newton ones, exact at the solution (e_r -> 0): the angular velocity for the full
    log, axis_k x (w x a) for a free axis."""
    n = frames.shape[0] - 1
    jacobian_from_frames(chain, frames, T[0, 3], T[1, 3], T[2, 3], J)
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


@kernel(nogil=True)
def ik_errors(chain, q, target_inv, mode):
    """q (B, K, n), target_inv (B, 4, 4) -> e (B, K, 6): K configurations per target."""
    B, K, n = q.shape
    out = np.empty((B, K, 6))
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    E = np.empty((4, 4))
    for b in range(B):
        qb = q[b]
        for k in range(K):
            frames_of(chain, qb, k, frames)
            tool_frame(chain, frames, T)
            pose_error(target_inv[b], T, mode, E, out[b, k])
    return out


@kernel(refcounts=False, entry=False)
def cost(chain, q, k, Tinv, mode, sw, frames, T, E, e):
    """e of configuration q[k] (q (K, n)) and its cost sum w e^2; leaves frames, T and E of it
    behind, from which error_jacobian gives its J."""
    frames_of(chain, q, k, frames)
    tool_frame(chain, frames, T)
    pose_error(Tinv, T, mode, E, e)
    total = 0.0
    for j in range(6):
        total += sw[j] * sw[j] * e[j] * e[j]
    return total


@kernel(refcounts=False, entry=False)
def solve_spd(A, g, x):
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


class LMScratch(NamedTuple):
    """Working arrays of :func:`lm_target` (:func:`lm_scratch`), reused from one target to the
    next: for n joints, K starts and up to ``max_iterations``."""

    frames: np.ndarray  # (n + 1, 4, 4)
    T: np.ndarray  # (4, 4)
    E: np.ndarray  # (4, 4)
    J: np.ndarray  # (K, 6, n) each start's Jacobian
    e_new: np.ndarray  # (6,)
    q_new: np.ndarray  # (1, n)
    P: np.ndarray  # (6, n) sw^2 J, row by row
    H: np.ndarray  # (n, n)
    M: np.ndarray  # (n, n)
    g: np.ndarray  # (n,)
    rhs: np.ndarray  # (n,)
    step: np.ndarray  # (n,)
    blocked: np.ndarray  # (n,) bool
    lam: np.ndarray  # (K,) each start's damping
    history: np.ndarray  # (max_iterations + 1,) the cost per iteration of the start tried


@kernel(entry=False)
def lm_scratch(n, K, max_iterations):
    """An :class:`LMScratch` for n joints, K starts and up to max_iterations."""
    return LMScratch(np.empty((n + 1, 4, 4)), np.empty((4, 4)), np.empty((4, 4)),
                     np.empty((K, 6, n)), np.empty(6), np.empty((1, n)), np.empty((6, n)),
                     np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n),
                     np.zeros(n, dtype=np.bool_), np.empty(K), np.empty(max_iterations + 1))  # fmt: skip


@kernel(refcounts=False, entry=False)
def lm_target(chain, q, Tinv, mode, sw, lower, upper, tol_p2, tol_r2, max_iterations, cost_k,
              trace, e, stall_from, stall_window, stall_ratio, work):  # fmt: skip
    """Projected Levenberg-Marquardt for one target (see lm_refine), in place: q (K, n) its
    starts, tried one after another (each up to max_iterations) until one reaches the
    tolerances; cost_k (K,) their weighted squared errors and e (K, 6) their error vectors (a
    start not tried keeps its own); trace (max_iterations + 1, 6) the error per iteration of
    the last start tried. With stall_window > 0 a start is abandoned at iteration it >=
    stall_from once its cost is above stall_ratio times its cost stall_window iterations before
    (stalled: a relative-decrease test, as Ceres' function_tolerance, over a window).

    ``work``: an :class:`LMScratch` for at least K starts and max_iterations.

    Returns (the iterations of all starts tried, the iterations of the last one)."""
    K, n = q.shape
    frames, T, E, J, e_new, q_new = work.frames, work.T, work.E, work.J, work.e_new, work.q_new
    P, H, M, g, rhs, step = work.P, work.H, work.M, work.g, work.rhs, work.step
    blocked, lam, history = work.blocked, work.lam, work.history
    new = K - K  # row 0 of q_new (a variable: a literal 0 would compile cost() again)
    for i in range(n):
        blocked[i] = False
    total = 0
    count = 0
    # Every start's cost first (a start not tried keeps it); its Jacobian only once it is to
    # take a step (most of a dense line's starts, from its spline, are already within the
    # tolerances): from the frames still held where they are its own, else from them again.
    for k in range(K):
        cost_k[k] = cost(chain, q, k, Tinv, mode, sw, frames, T, E, e[k])
        lam[k] = 1e-3
    held = K - 1  # whose configuration frames, T and E hold (-1: a trial step's)
    for k in range(K):
        count = 0
        done = False
        fresh = True  # H and g are of this start's current J and e
        for it in range(max_iterations + 1):
            for j in range(6):
                trace[it, j] = e[k, j]
            ep = e[k, 0] ** 2 + e[k, 1] ** 2 + e[k, 2] ** 2
            er = e[k, 3] ** 2 + e[k, 4] ** 2 + e[k, 5] ** 2
            if ep <= tol_p2 and er <= tol_r2:
                done = True
                break
            if it == max_iterations:
                break
            history[it] = cost_k[k]
            if (stall_window > 0 and it >= stall_from and it >= stall_window
                    and cost_k[k] > stall_ratio * history[it - stall_window]):  # fmt: skip
                break
            count += 1
            # H = (W^1/2 J)^T (W^1/2 J), g = (W^1/2 J)^T (W^1/2 e), once per accepted step (a
            # rejected one changes only the damping). Each term is ((sw J_ri) sw) times J_rj or
            # e_r, the left factor computed once: the same bits as multiplying out every term.
            if fresh:
                if it == 0:  # this start's first step: its Jacobian
                    if held != k:
                        cost(chain, q, k, Tinv, mode, sw, frames, T, E, e_new)
                    error_jacobian(chain, frames, T, Tinv, E, mode, J[k])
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
            solve_spd(M, rhs, step)
            any_blocked = False
            for i in range(n):
                x = q[k, i] + step[i]
                xc = min(max(x, lower[i]), upper[i])
                blocked[i] = xc != x
                any_blocked = any_blocked or blocked[i]
                q_new[new, i] = xc
            if any_blocked:
                # Fixed joints take their clipped step; the free ones solve
                # A_ff s_f = -(g_f + A_fb s_b) with A the damped matrix.
                for i in range(n):
                    step[i] = q_new[new, i] - q[k, i] if blocked[i] else 0.0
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
                solve_spd(M, rhs, step)
                for i in range(n):
                    q_new[new, i] = min(max(q[k, i] + step[i], lower[i]), upper[i])
            # The Jacobian only for a step taken (a rejected one needs its cost alone).
            c_new = cost(chain, q_new, new, Tinv, mode, sw, frames, T, E, e_new)
            held = -1
            if c_new < cost_k[k]:
                error_jacobian(chain, frames, T, Tinv, E, mode, J[k])
                for i in range(n):
                    q[k, i] = q_new[new, i]
                for j in range(6):
                    e[k, j] = e_new[j]
                cost_k[k] = c_new
                lam[k] = max(lam[k] / 3.0, 1e-9)
                fresh = True
            else:
                lam[k] = min(lam[k] * 4.0, 1e9)
        for it in range(count + 1, max_iterations + 1):
            for j in range(6):
                trace[it, j] = np.nan
        total += count
        if done:
            break
    return total, count


@kernel(nogil=True)
def _lm_refine(chain, q0, target_inv, mode, sw, lower, upper, tol_p2, tol_r2, max_iterations,
               stall_from, stall_window, stall_ratio):  # fmt: skip
    B, K, _ = q0.shape
    q = q0.copy()
    cost_b = np.empty((B, K))
    counts = np.zeros(B, dtype=np.int64)
    last = np.zeros(B, dtype=np.int64)
    trace = np.full((B, max_iterations + 1, 6), np.nan)
    errors = np.empty((B, K, 6))
    work = lm_scratch(q0.shape[2], K, max_iterations)
    for b in range(B):
        counts[b], last[b] = lm_target(chain, q[b], target_inv[b], mode, sw, lower, upper,
                                       tol_p2, tol_r2, max_iterations, cost_b[b], trace[b],
                                       errors[b], stall_from, stall_window, stall_ratio,
                                       work)  # fmt: skip
    return q, np.sqrt(cost_b), counts, trace, last, errors


def lm_refine(chain, q0, target_inv, mode, weights, lower, upper, tol_p2, tol_r2,
              max_iterations, stall=(0, 0, 1.0)):  # fmt: skip
    """Projected Levenberg-Marquardt on the weighted IK error (planners.ik), target by target
    (each on its own: the same bits whatever the batch).

    q0 (B, K, n): K starts per target, tried in order, target_inv (B, 4, 4). A target stops
    once one of its starts has |e_xyz|^2 <= tol_p2 and |e_r|^2 <= tol_r2. A step that would
    cross a joint limit holds that joint at the limit and re-solves the others with it fixed (an
    active-set step). stall = (from, window, ratio): abandon a start that stalls (lm_target);
    window 0: never.

    Returns:
        q (B, K, n), fitness (B, K) = sqrt(cost), iterations (B,) of all starts tried, trace
        (B, max_iterations + 1, 6): per iteration the error e of the last start tried (NaN
        once it stopped), that start's iterations (B,), and the error e (B, K, 6) of each
        returned q (the bits ik_errors gives for it).
    """
    return _lm_refine(
        chain, q0, target_inv, mode, np.sqrt(weights), lower, upper, float(tol_p2),
        float(tol_r2), int(max_iterations), int(stall[0]), int(stall[1]), float(stall[2]),
    )  # fmt: skip


@kernel
def weighted_norms(e, weights):
    """The Eq. 5 fitness sqrt(sum_j w_j e_j^2) of errors e (B, K, 6) -> (B, K)."""
    B, K = e.shape[0], e.shape[1]
    out = np.empty((B, K))
    for b in range(B):
        for k in range(K):
            s = 0.0
            for j in range(6):
                s += weights[j] * e[b, k, j] * e[b, k, j]
            out[b, k] = math.sqrt(s)
    return out
