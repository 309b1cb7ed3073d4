"""Inverse kinematics by PSO (the paper's "trajectory inverse kinematics minimisation", Eq. 5).

Objective (Eq. 5, made precise). For a target pose ``world_T_target`` and a configuration q, let
``E = target_T_tool(q) = world_T_target^-1 @ fkine(q)`` (identity when solved). The error vector
``e(q) = [e_x, e_y, e_z, e_rx, e_ry, e_rz]`` has

* ``e_x, e_y, e_z``: the translation of E [m] (tool position error in the target frame);
* ``e_r``: the rotation error [rad], a rotation vector in the target frame:
  - all three rotation weights > 0: ``e_r = log(R_E)``, so ``|e_r|`` is the geodesic angle;
  - exactly one rotation weight zero, axis k (free rotation about target axis k; e.g. a 5-DOF
    arm's approach axis z): ``e_r`` is the smallest rotation taking target axis k onto the tool's
    axis k, so ``|e_r|`` is the angle between the two axes;
  - all rotation weights zero: ``e_r = 0`` (position-only IK).

The fitness is the weighted norm ``f(q) = sqrt(sum_k w_k e_k^2)`` (the gain matrix omega of
Eq. 5 is diag(w)). The reported ``position_error`` [m] is ``|e_xyz|`` and ``orientation_error``
[rad] is ``|e_r|``; success means both are within tolerance (defaults 1e-6 m, 1e-6 rad).

Solver: PSO over the joint box (limits always respected), with q0 as one particle; then, unless
``refine=False``, a damped least-squares (Levenberg-Marquardt) polish of the same weighted error,
projected onto the limits, from the best few distinct particles; of the solutions that succeed,
the one closest to q0 wins (else the lowest fitness).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planners.errors import IKError
from planners.kinematics import fkine, fkine_all
from planners.pso import PSOOptions, pso_batch
from planners.robots import Robot
from planners.transforms import invert_transform


def default_weights(robot: Robot) -> np.ndarray:
    """Full pose for n >= 6; free rotation about the approach axis for n = 5; else position."""
    if robot.n >= 6:
        return np.ones(6)
    if robot.n == 5:
        return np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.0])
    return POSITION_ONLY.copy()


def weights_for(robot: Robot, has_orientation: bool) -> np.ndarray:
    """The gains for a target with an orientation (:func:`default_weights`) or without one
    (position only: the rotation gains zero)."""
    return default_weights(robot) if has_orientation else POSITION_ONLY.copy()


POSITION_ONLY = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])


def _rotation_mode(weights: np.ndarray) -> int | str:
    rot = weights[3:]
    zero = np.flatnonzero(rot == 0)
    if zero.size == 0:
        return "full"
    if zero.size == 3:
        return "none"
    if zero.size == 1:
        return int(zero[0])
    raise IKError(
        f"weights: the rotation gains (rx, ry, rz) = {rot.tolist()} must be all > 0, exactly one "
        "zero (free rotation about that axis), or all zero (position only)"
    )


def _check_weights(weights, robot: Robot) -> np.ndarray:
    w = default_weights(robot) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w[:3] > 0):
        raise IKError(
            f"weights: expected 6 finite gains >= 0 (x, y, z, rx, ry, rz), got {w.tolist()}"
        )
    return w


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (broadcasting); several times faster than np.cross."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _rotvec(R: np.ndarray) -> np.ndarray:
    """log map of rotations (..., 3, 3) -> rotation vectors (..., 3) [rad], robust at 0 and pi."""
    vx = 0.5 * (R[..., 2, 1] - R[..., 1, 2])
    vy = 0.5 * (R[..., 0, 2] - R[..., 2, 0])
    vz = 0.5 * (R[..., 1, 0] - R[..., 0, 1])
    s = np.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    scale = np.arctan2(s, c) / np.maximum(s, 1e-300)
    out = np.stack([vx * scale, vy * scale, vz * scale], axis=-1)
    if c.size == 0 or c.min() >= -0.99:
        return out
    v = np.stack([vx, vy, vz], axis=-1)
    theta = np.arctan2(s, c)
    near_pi = c < -0.99
    if np.any(near_pi):
        # sin(theta) is small there, so the skew part loses the axis; the symmetric part
        # (R + R^T)/2 - c I = (1 - c) u u^T keeps it.
        Rn, cn, vn, tn = R[near_pi], c[near_pi], v[near_pi], theta[near_pi]
        Bm = 0.5 * (Rn + np.swapaxes(Rn, -1, -2)) - cn[:, None, None] * np.eye(3)
        diag = np.einsum("kii->ki", Bm)
        col = np.argmax(diag, axis=-1)
        u = (
            Bm[np.arange(col.size), :, col]
            / np.sqrt(np.maximum(diag[np.arange(col.size), col], 1e-300))[:, None]
        )
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        sign = np.where(np.einsum("ki,ki->k", u, vn) < 0, -1.0, 1.0)
        out[near_pi] = (sign * tn)[:, None] * u
    return out


@dataclass(frozen=True)
class _Problem:
    robot: Robot
    target_inv: np.ndarray  # (B, 4, 4) target_T_world
    weights: np.ndarray  # (6,)
    mode: int | str

    identity_tool: bool = False

    def tool(self, q: np.ndarray, idx: np.ndarray):
        """q (b, K, n) -> E (b, K, 4, 4), frames (b*K, n+1, 4, 4)."""
        b, K, n = q.shape
        frames = fkine_all(self.robot, q.reshape(-1, n))
        T = frames[:, -1] if self.identity_tool else frames[:, -1] @ self.robot.tool
        E = self.target_inv[idx][:, None] @ T.reshape(b, K, 4, 4)
        return E, frames

    def error(self, E: np.ndarray) -> np.ndarray:
        """E (..., 4, 4) -> e (..., 6) as in the module docstring."""
        e = np.zeros(E.shape[:-2] + (6,))
        e[..., :3] = E[..., :3, 3]
        R = E[..., :3, :3]
        if self.mode == "full":
            e[..., 3:] = _rotvec(R)
        elif self.mode != "none":
            k = self.mode
            axis = np.zeros(3)
            axis[k] = 1.0
            a = R[..., :, k]  # tool axis k in the target frame
            c = _cross(axis, a)
            s = np.linalg.norm(c, axis=-1, keepdims=True)
            ang = np.arctan2(s, a[..., k : k + 1])
            safe = np.where(s > 1e-300, s, 1.0)
            e[..., 3:] = np.where(s > 1e-300, c / safe * ang, 0.0)
            # Axes exactly opposed (angle pi, c = 0): any perpendicular direction.
            opposed = (s[..., 0] <= 1e-300) & (a[..., k] < 0)
            perp = np.zeros(3)
            perp[(k + 1) % 3] = np.pi
            e[opposed, 3:] = perp
        return e

    def fitness(self, e: np.ndarray) -> np.ndarray:
        return np.sqrt(np.einsum("...k,k->...", e * e, self.weights))

    def fitness_of(self, E: np.ndarray) -> np.ndarray:
        """Fitness straight from E (..., 4, 4); with equal full-rotation gains only the angle is
        needed, which skips the rotation axis (the swarm's hot path)."""
        w = self.weights
        if self.mode == "full" and w[3] == w[4] == w[5]:
            p = E[..., :3, 3]
            R = E[..., :3, :3]
            sx = R[..., 2, 1] - R[..., 1, 2]
            sy = R[..., 0, 2] - R[..., 2, 0]
            sz = R[..., 1, 0] - R[..., 0, 1]
            theta = np.arctan2(
                0.5 * np.sqrt(sx * sx + sy * sy + sz * sz),
                0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0),
            )
            return np.sqrt(np.einsum("...k,k->...", p * p, w[:3]) + w[3] * theta * theta)
        return self.fitness(self.error(E))


@dataclass(frozen=True, eq=False)
class IKResult:
    """Inverse-kinematics outcome for one target.

    Attributes:
        q: (n,) joint angles [rad], always within the limits.
        success: position_error <= tol_position and orientation_error <= tol_orientation.
        position_error: [m], from forward kinematics of q.
        orientation_error: [rad], as defined in the module docstring.
        fitness: the Eq. 5 fitness of q.
        iterations: PSO iterations run.
        refine_iterations: Levenberg-Marquardt iterations run (0 with ``refine=False``).
        reason: why PSO stopped (``tolerance``, ``stalled``, ``max_iterations``).
        history: per PSO iteration (index 0 = initial swarm): ``fitness`` and
            ``position_error`` [m] of the global best (the paper's Table 1 curves).
    """

    q: np.ndarray
    success: bool
    position_error: float
    orientation_error: float
    fitness: float
    iterations: int
    refine_iterations: int
    reason: str
    history: dict[str, np.ndarray] = field(default_factory=dict)


LM_MARGIN = 0.01  # LM stops a target once its errors are this fraction of the tolerances


def _lm_refine(
    problem: _Problem,
    q: np.ndarray,
    idx: np.ndarray,
    lower,
    upper,
    tol_p,
    tol_r,
    max_iterations: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Projected Levenberg-Marquardt on the weighted error.

    q (b, K, n): K starts per target -> refined q (b, K, n), fitness (b, K), iterations (b,).
    A target stops once one of its starts is within 1 % of both tolerances.
    """
    b, K, n = q.shape
    sw = np.sqrt(problem.weights)
    R_inv = problem.target_inv[idx][:, None, :3, :3]  # (b, 1, 3, 3)

    R_inv_T = np.swapaxes(R_inv, -1, -2)  # (b, 1, 3, 3)
    t_inv = problem.target_inv[idx][:, None, None, :3, 3]  # (b, 1, 1, 3)
    mode = problem.mode
    if mode not in ("full", "none"):
        axis = np.zeros(3)
        axis[mode] = 1.0

    def residual_and_jac(qq):
        E, frames = problem.tool(qq, idx)
        frames = frames.reshape(b, K, n + 1, 4, 4)
        e = problem.error(E)
        p_tool = E[..., :3, 3]  # tool position in the target frame
        z = frames[:, :, :-1, :3, 2] @ R_inv_T  # joint axes in the target frame (b, K, n, 3)
        o = frames[:, :, :-1, :3, 3] @ R_inv_T + t_inv
        J = np.zeros((b, K, 6, n))
        J[..., :3, :] = np.swapaxes(_cross(z, p_tool[:, :, None, :] - o), -1, -2)
        if mode == "full":
            J[..., 3:, :] = np.swapaxes(z, -1, -2)
        elif mode != "none":
            a = E[..., :3, mode]  # tool axis in the target frame (b, K, 3)
            wxa = _cross(z, a[:, :, None, :])  # (b, K, n, 3)
            J[..., 3:, :] = np.swapaxes(_cross(axis, wxa), -1, -2)
        return e, J

    lam = np.full((b, K), 1e-3)
    e, J = residual_and_jac(q)
    cost = np.einsum("...k,k->...", e * e, problem.weights)
    counts = np.zeros(b, dtype=int)
    eye = np.eye(n)
    tol_p2, tol_r2 = (LM_MARGIN * tol_p) ** 2, (LM_MARGIN * tol_r) ** 2
    for _ in range(max_iterations):
        e2 = e * e
        done = (e2[..., :3].sum(axis=-1) <= tol_p2) & (e2[..., 3:].sum(axis=-1) <= tol_r2)
        target_done = done.any(axis=1)
        if target_done.all():
            break
        counts += ~target_done
        Jw_ = J * sw[:, None]
        H = np.swapaxes(Jw_, -1, -2) @ Jw_
        g = np.einsum("...kn,...k->...n", Jw_, e * sw)
        diag = np.einsum("...ii->...i", H)
        A = H + (lam[..., None] * (diag + 1e-9))[..., None] * eye
        step = -np.linalg.solve(A, g[..., None])[..., 0]
        q_try = q + step
        q_new = np.clip(q_try, lower, upper)
        blocked = q_new != q_try
        if blocked.any():
            # Joints that hit a limit stay there; the others re-solve with them fixed
            # (an active-set step, so a limit does not stall the free joints).
            fixed_step = np.where(blocked, q_new - q, 0.0)
            free = ~blocked
            A2 = (
                np.where(free[..., :, None] & free[..., None, :], A, 0.0) + blocked[..., None] * eye
            )
            rhs = np.where(blocked, fixed_step, -(g + np.einsum("...ij,...j->...i", A, fixed_step)))
            q_new = np.clip(q + np.linalg.solve(A2, rhs[..., None])[..., 0], lower, upper)
        e_new, J_new = residual_and_jac(q_new)
        cost_new = np.einsum("...k,k->...", e_new * e_new, problem.weights)
        accept = (cost_new < cost) & ~done
        q = np.where(accept[..., None], q_new, q)
        e = np.where(accept[..., None], e_new, e)
        J = np.where(accept[..., None, None], J_new, J)
        cost = np.where(accept, cost_new, cost)
        lam = np.where(accept, np.maximum(lam / 3.0, 1e-9), np.minimum(lam * 4.0, 1e9))
    return q, np.sqrt(cost), counts


@dataclass(frozen=True)
class IKOptions:
    """Solver settings. PSO defaults favour speed when refinement follows; with
    ``refine=False`` use the paper's ranges (e.g. 50 particles, 500+ iterations)."""

    particles: int = 16
    max_iterations: int = 3
    w_max: float = 0.9
    w_min: float = 0.4
    c1: float = 2.0
    c2: float = 2.0
    pso_tol: float | None = 0.02  # stop PSO once the fitness is this good (refinement polishes)
    stall_iterations: int | None = 15
    refine: bool = True
    refine_starts: int = 4  # LM starts in the first round (the best personal bests)
    refine_rounds: int = 8  # rounds (growing, see solve_ik_batch) until one start succeeds
    refine_iterations: int = 25  # LM iterations per round
    tol_position: float = 1e-6  # [m]
    tol_orientation: float = 1e-6  # [rad]


def solve_ik_batch(
    robot: Robot,
    targets: np.ndarray,
    *,
    q0: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    seed: int | np.random.Generator | None = 0,
    options: IKOptions = IKOptions(),
) -> list[IKResult]:
    """Solve many targets in one vectorised call (all swarms evaluated together).

    Args:
        robot: the arm.
        targets: (B, 4, 4) world_T_target poses.
        q0: (n,) or (B, n) warm starts [rad] (each is one particle), or None.
        weights: (6,) gains (x, y, z, rx, ry, rz); default :func:`default_weights`.
        seed: int or Generator (the same seed gives the same bits).
        options: :class:`IKOptions`.
    """
    targets = np.asarray(targets, dtype=float)
    if targets.ndim != 3 or targets.shape[1:] != (4, 4) or not np.all(np.isfinite(targets)):
        raise IKError(f"targets: expected finite (B, 4, 4) poses, got shape {targets.shape}")
    w = _check_weights(weights, robot)
    B, n = targets.shape[0], robot.n
    problem = _Problem(
        robot,
        invert_transform(targets),
        w,
        _rotation_mode(w),
        bool(np.array_equal(robot.tool, np.eye(4))),
    )
    lower, upper = robot.qlim[:, 0], robot.qlim[:, 1]
    init = None
    if q0 is not None:
        q0 = np.broadcast_to(np.asarray(q0, dtype=float), (B, n))
        if not np.all(np.isfinite(q0)):
            raise IKError("q0: must be finite")
        q0 = np.clip(q0, lower, upper)
        init = q0[:, None, :]

    def fitness(X, idx):
        return problem.fitness_of(problem.tool(X, idx)[0])

    pso_options = PSOOptions(
        particles=options.particles,
        max_iterations=options.max_iterations,
        w_max=options.w_max,
        w_min=options.w_min,
        c1=options.c1,
        c2=options.c2,
        tol=options.pso_tol if options.refine else None,
        stall_iterations=options.stall_iterations,
    )
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    runs = pso_batch(fitness, lower, upper, B, pso_options, seed=rng, init=init)
    rows = np.arange(B)
    ref = q0

    def evaluate(cand, idx):
        E, _ = problem.tool(cand, idx)
        e = problem.error(E)
        fit = problem.fitness(e)
        pos_err = np.linalg.norm(e[..., :3], axis=-1)
        rot_err = np.linalg.norm(e[..., 3:], axis=-1)
        ok = (pos_err <= options.tol_position) & (rot_err <= options.tol_orientation)
        # Among the starts that succeed, the one closest to q0 wins (without q0: lowest fitness).
        closeness = fit if ref is None else np.linalg.norm(cand - ref[idx][:, None], axis=-1)
        score = np.where(ok, closeness, np.inf)
        pick = np.where(ok.any(axis=1), np.argmin(score, axis=1), np.argmin(fit, axis=1))
        r = np.arange(len(idx))
        return cand[r, pick], ok[r, pick], fit[r, pick], pos_err[r, pick], rot_err[r, pick]

    q_best = np.stack([run.position for run in runs])
    lm_its = np.zeros(B, dtype=int)
    refine = options.refine and options.refine_rounds > 0
    if refine:
        # The first LM round starts from the swarm's best (it can only improve on it) and
        # fills every target's result, so the swarm's best need not be evaluated here.
        ok_best = np.zeros(B, dtype=bool)
        fit_best = np.full(B, np.inf)
        pe_best = np.full(B, np.nan)
        re_best = np.full(B, np.nan)
    else:
        q_best, ok_best, fit_best, pe_best, re_best = evaluate(q_best[:, None, :], rows)
    if refine:
        K0 = max(1, options.refine_starts)
        pools = np.stack(
            [run.swarm_best[np.argsort(run.swarm_fitness, kind="stable")] for run in runs]
        )
        pending = rows[~ok_best]
        used = 0
        for r in range(options.refine_rounds):
            if pending.size == 0:
                break
            # Rounds grow (K0, K0, 4 K0, 16 K0, then 64 at most): most targets converge from
            # the swarm's best few; the few whose in-limits basin is small get many restarts.
            K = min(K0 * 4 ** max(0, r - 1), max(K0, 64))
            if r == 0 and q0 is not None:
                # q0 itself always starts the first round: its own basin (the branch the path
                # is on) is explored whatever the swarm found, so continuity does not hang on
                # the seed.
                starts = np.concatenate([q0[pending, None], pools[pending, : K - 1]], axis=1)
                used += K - 1
            elif used + K <= pools.shape[1]:
                starts = pools[pending, used : used + K]
                used += K
            else:  # personal bests used up: random restarts, as a random-restart LM would
                starts = lower + rng.random((pending.size, K, n)) * (upper - lower)
            cand, _, its = _lm_refine(
                problem,
                starts,
                pending,
                lower,
                upper,
                options.tol_position,
                options.tol_orientation,
                options.refine_iterations,
            )
            lm_its[pending] += its
            qc, okc, fitc, pec, rec = evaluate(cand, pending)
            better = okc | (~ok_best[pending] & (fitc < fit_best[pending]))
            upd = pending[better]
            q_best[upd], ok_best[upd], fit_best[upd] = qc[better], okc[better], fitc[better]
            pe_best[upd], re_best[upd] = pec[better], rec[better]
            pending = pending[~okc]
    # The Table 1 curve: position error of the global best at every PSO iteration, computed
    # once afterwards from the recorded global bests (one vectorised fkine call).
    steps = [run.history["best_position"] for run in runs]
    flat = np.concatenate(steps)
    owner = np.repeat(rows, [len(x) for x in steps])
    p_err = np.linalg.norm((problem.target_inv[owner] @ fkine(robot, flat))[:, :3, 3], axis=-1)
    pso_position_error = np.split(p_err, np.cumsum([len(x) for x in steps])[:-1])
    return [
        IKResult(
            q=q_best[b].copy(),
            success=bool(ok_best[b]),
            position_error=float(pe_best[b]),
            orientation_error=float(re_best[b]),
            fitness=float(fit_best[b]),
            iterations=runs[b].iterations,
            refine_iterations=int(lm_its[b]),
            reason=runs[b].reason,
            history={
                "fitness": runs[b].history["best_fitness"],
                "position_error": pso_position_error[b],
            },
        )
        for b in rows
    ]


def solve_ik(
    robot: Robot,
    target: np.ndarray,
    *,
    q0: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    seed: int | np.random.Generator | None = 0,
    options: IKOptions = IKOptions(),
    **overrides,
) -> IKResult:
    """Solve one target pose (4, 4); keyword ``overrides`` set :class:`IKOptions` fields.

    Example: ``solve_ik(robot, T, q0=q_prev, refine=False, particles=50, max_iterations=500)``.
    """
    if overrides:
        from dataclasses import replace

        unknown = set(overrides) - set(IKOptions.__dataclass_fields__)
        if unknown:
            raise IKError(
                f"unknown IK options {sorted(unknown)}; allowed: {sorted(IKOptions.__dataclass_fields__)}"
            )
        options = replace(options, **overrides)
    target = np.asarray(target, dtype=float)
    if target.shape != (4, 4):
        raise IKError(f"target: expected a (4, 4) pose, got shape {target.shape}")
    return solve_ik_batch(robot, target[None], q0=q0, weights=weights, seed=seed, options=options)[
        0
    ]


def track_ik(
    robot: Robot,
    targets: np.ndarray,
    q_start: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    iterations: int = 30,
    tol_position: float = 1e-6,
    tol_orientation: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local IK only (no swarm): Levenberg-Marquardt from given starts, for dense paths.

    Args:
        targets: (B, 4, 4) poses; q_start: (B, n) starts [rad] (e.g. the previous path point).

    Returns:
        q (B, n) [rad], position_error (B,) [m], orientation_error (B,) [rad].
    """
    targets = np.asarray(targets, dtype=float)
    w = _check_weights(weights, robot)
    problem = _Problem(
        robot,
        invert_transform(targets),
        w,
        _rotation_mode(w),
        bool(np.array_equal(robot.tool, np.eye(4))),
    )
    lower, upper = robot.qlim[:, 0], robot.qlim[:, 1]
    B = targets.shape[0]
    q = np.clip(np.asarray(q_start, dtype=float).reshape(B, 1, robot.n), lower, upper)
    q, _, _ = _lm_refine(
        problem, q, np.arange(B), lower, upper, tol_position, tol_orientation, iterations
    )
    E, _ = problem.tool(q, np.arange(B))
    e = problem.error(E)[:, 0]
    return q[:, 0], np.linalg.norm(e[:, :3], axis=-1), np.linalg.norm(e[:, 3:], axis=-1)
