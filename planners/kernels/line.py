"""Straight Cartesian lines in compiled code: the line's poses, the minimum-joint-motion IK step
and the tracker that follows a line point by point (planners.path)."""

from __future__ import annotations

import math

import numpy as np

from planners.kernels import kernel
from planners.kernels.chain import frames_of, tool_frame
from planners.kernels.ik import cost, error_jacobian, lm_scratch, lm_target, pose_error, solve_spd
from planners.kernels.rotation import invert_rigid, slerp_matrix


@kernel(refcounts=False, entry=False)
def line_pose(p0, p1, qa, qb, s, rotation_free, R_fixed, T):
    """world_T_target (4, 4) into T of the straight line's pose at fraction s: position linear
    from p0 to p1, orientation the slerp from qa to qb (or R_fixed where it is free)."""
    if rotation_free:
        for i in range(3):
            for j in range(3):
                T[i, j] = R_fixed[i, j]
    else:
        slerp_matrix(qa, qb, s, T[:3, :3])
    for i in range(3):
        T[i, 3] = p0[i] + s * (p1[i] - p0[i])
    T[3, 0] = T[3, 1] = T[3, 2] = 0.0
    T[3, 3] = 1.0


@kernel
def line_poses(p0, p1, qa, qb, s, rotation_free, R_fixed):
    """Poses (N, 4, 4) of the straight line at fractions s (N,) (planners.path.ctraj)."""
    out = np.empty((s.shape[0], 4, 4))
    for k in range(s.shape[0]):
        line_pose(p0, p1, qa, qb, s[k], rotation_free, R_fixed, out[k])
    return out


@kernel(entry=False)
def dls_step_to(chain, q, k, Tinv, mode, sw, lower, upper, tp2, tr2, iterations, mu2):
    """Minimum-joint-motion IK from q[k] (q (m, n)), in place: damped least-squares steps ``dq = -J^T
    (J J^T + mu2 I)^-1 e`` (weighted rows; the smallest joint motion that removes the error, so
    joints the target leaves free do not move), each clipped to the limits. Returns whether
    |e_xyz|^2 <= tp2 and |e_r|^2 <= tr2 was reached."""
    n = q.shape[1]
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    E = np.empty((4, 4))
    e = np.empty(6)
    J = np.empty((6, n))
    G = np.empty((6, 6))
    rhs = np.empty(6)
    y = np.empty(6)
    for _ in range(iterations + 1):
        cost(chain, q, k, Tinv, mode, sw, frames, T, E, e)
        if e[0] ** 2 + e[1] ** 2 + e[2] ** 2 <= tp2 and e[3] ** 2 + e[4] ** 2 + e[5] ** 2 <= tr2:
            return True
        error_jacobian(chain, frames, T, Tinv, E, mode, J)  # (not needed at the solution)
        for r in range(6):
            rhs[r] = sw[r] * e[r]
            for c in range(r, 6):
                g = 0.0
                for i in range(n):
                    g += sw[r] * J[r, i] * sw[c] * J[c, i]
                G[r, c] = g
                G[c, r] = g
            G[r, r] += mu2
        solve_spd(G, rhs, y)
        for i in range(n):
            step = 0.0
            for r in range(6):
                step -= sw[r] * J[r, i] * y[r]
            q[k, i] = min(max(q[k, i] + step, lower[i]), upper[i])
    return False


@kernel
def track_line(chain, q_start, p0, p1, qa, qb, rotation_free, R_fixed, mode, weights, lower,
               upper, ds0, fine_step, max_jump, tol_p, tol_r, lm_margin, stall_from,
               stall_window, stall_ratio):  # fmt: skip
    """IK along the straight line from p0 to p1 (orientation slerp qa -> qb), each point started
    from the last extrapolated by its velocity; a step whose joints move more than fine_step is
    halved (down to 1e-6 of the line), a larger move than max_jump is a branch jump. The LM
    fallback runs with the stall rule (stall_from, stall_window, stall_ratio) (window 0: none).

    Returns:
        s (M,), q (M, n), status (0 ok; 1 out of reach at s_fail; 2 branch jump of ``value`` rad
        between s_prev and s_fail), s_prev, s_fail, value (the jump [rad], or the position
        error [m] for status 1), orientation error [rad] for status 1, and the configuration
        (n,) the tracker ended on (for status 1 its best try at s_fail).
    """
    n = q_start.shape[0]
    cap = 1024
    s_out = np.empty(cap)
    q_out = np.empty((cap, n))
    s_out[0] = 0.0
    for i in range(n):
        q_out[0, i] = q_start[i]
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
    start_cost = np.empty(1)
    trace = np.empty((101, 6))
    row = n - n  # row 0 of q_min and guess[0] (a variable: a literal 0 compiles callees again)
    lm_work = lm_scratch(n, row + 1, row + 100)  # (variables, as row: lm_scratch's one signature)
    e_lm = np.empty((1, 6))  # the LM's error of its start
    q_min = np.empty((1, n))
    dls_iterations = 30 + row
    s_now, ds = 0.0, ds0
    while s_now < 1.0 - 1e-12:
        s_next = s_now + ds if s_now + ds < 1.0 - 1e-9 else 1.0
        step_frac = (s_next - s_now) / ds0
        line_pose(p0, p1, qa, qb, s_next, rotation_free, R_fixed, Tline)
        invert_rigid(Tline, Tinv[0])
        for i in range(n):
            guess[0, 0, i] = min(max(prev[i] + velocity[i] * step_frac, lower[i]), upper[i])
        # First the smallest joint motion from the last point (damped least squares: joints the
        # target leaves free stay put); then LM from the extrapolated guess, then from the last
        # point with more iterations.
        for i in range(n):
            q_min[row, i] = prev[i]
        pe = oe = 0.0
        ok = dls_step_to(chain, q_min, row, Tinv[0], mode, sw, lower, upper, tp2, tr2,
                         dls_iterations, 1e-8)  # fmt: skip
        if ok:
            for i in range(n):
                guess[0, 0, i] = q_min[row, i]
        for attempt in range(0 if ok else 2):
            if attempt == 1:  # from the last point itself, with more iterations
                for i in range(n):
                    guess[0, 0, i] = min(max(prev[i], lower[i]), upper[i])
            its = 30 if attempt == 0 else 100
            lm_target(chain, guess[0], Tinv[0], mode, sw, lower, upper, tp2, tr2, its, start_cost,
                      trace[: its + 1], e_lm, stall_from, stall_window, stall_ratio,
                      lm_work)  # fmt: skip
            frames_of(chain, guess[0], row, frames)
            tool_frame(chain, frames, T)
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
            for r in range(M):
                s_big[r] = s_out[r]
                for i in range(n):
                    q_big[r, i] = q_out[r, i]
            s_out, q_out = s_big, q_big
        s_out[M] = s_next
        for i in range(n):
            q_out[M, i] = prev[i]
        M += 1
        s_now, ds = s_next, min(ds0, 2.0 * ds)
    return s_out[:M], q_out[:M], 0, s_now, 1.0, 0.0, 0.0, prev.copy()


@kernel(nogil=True)
def line_starts(chain, p0, p1, qa, qb, s, rotation_free, q_guess, mode, weights, lower, upper,
                tp2, tr2):  # fmt: skip
    """The starts of the IK on the straight line at fractions s (N,) from guesses q_guess (N, n)
    (planners.path.line_ik): each point's target, the line's pose (ctraj's; with the guess's own
    tool rotation where the line leaves it free), inverted; its start, the guess clipped to
    [lower, upper]; the start's error, and whether it is within the tolerances (|e_xyz|^2 <=
    tp2, |e_r|^2 <= tr2) already, as :func:`planners.kernels.ik.lm_target` finds before its
    first step (most of a line's points, from its spline, are).

    Returns q (N, n), e (N, 6), target_inv (N, 4, 4), done (N,) bool."""
    N, n = q_guess.shape
    q = np.empty((N, n))
    e = np.empty((N, 6))
    target_inv = np.empty((N, 4, 4))
    done = np.empty(N, dtype=np.bool_)
    Tline = np.empty((4, 4))
    frames = np.empty((n + 1, 4, 4))
    T = np.empty((4, 4))
    E = np.empty((4, 4))
    sw = np.sqrt(weights)
    for k in range(N):
        clipped = False
        for i in range(n):
            q[k, i] = min(max(q_guess[k, i], lower[i]), upper[i])
            clipped = clipped or q[k, i] != q_guess[k, i]
        if rotation_free:  # the target turns with the tool: its rotation is the guess's own
            frames_of(chain, q_guess, k, frames)
            tool_frame(chain, frames, T)
        line_pose(p0, p1, qa, qb, s[k], rotation_free, T, Tline)  # (T[:3, :3] read if free)
        invert_rigid(Tline, target_inv[k])
        if rotation_free and not clipped:  # T is the start's own tool pose already
            pose_error(target_inv[k], T, mode, E, e[k])
        else:
            cost(chain, q, k, target_inv[k], mode, sw, frames, T, E, e[k])
        done[k] = (e[k, 0] ** 2 + e[k, 1] ** 2 + e[k, 2] ** 2 <= tp2
                   and e[k, 3] ** 2 + e[k, 4] ** 2 + e[k, 5] ** 2 <= tr2)  # fmt: skip
    return q, e, target_inv, done
