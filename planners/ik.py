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
projected onto the limits, from q0, the swarm's best and random restarts, each start abandoned
once it stalls (:class:`LMOptions`); of the solutions that succeed, the one closest to q0 wins
(else the lowest fitness).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from planners.errors import IKError
from planners.kernels import as_input, map_blocks
from planners.kernels import ik as kik
from planners.pso import PSOOptions, swarm_batch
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


def rotation_mode(weights: np.ndarray) -> int:
    """The rotation error the gains ask for (module docstring), as a kernel code:
    :data:`planners.kik.ROT_FULL`, :data:`~planners.kik.ROT_NONE` or the free axis k."""
    rot = weights[3:]
    zero = np.flatnonzero(rot == 0)
    if zero.size == 0:
        return kik.ROT_FULL
    if zero.size == 3:
        return kik.ROT_NONE
    if zero.size == 1:
        return int(zero[0])
    raise IKError(
        f"weights: the rotation gains (rx, ry, rz) = {rot.tolist()} must be all > 0, exactly one "
        "zero (free rotation about that axis), or all zero (position only)"
    )


def check_weights(weights, robot: Robot) -> np.ndarray:
    """The IK gains (6,) (x, y, z, rx, ry, rz) of ``weights`` (None: :func:`default_weights`),
    or IKError naming what is wrong with them."""
    w = default_weights(robot) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w[:3] > 0):
        raise IKError(
            f"weights: expected 6 finite gains >= 0 (x, y, z, rx, ry, rz), got {w.tolist()}"
        )
    return w


@dataclass(frozen=True, eq=False)
class IKProblem:
    """The Eq. 5 objective for B targets, evaluated by the compiled kernels.

    Attributes:
        robot: the arm.
        target_inv: (B, 4, 4) target_T_world, the inverse of each target pose.
        weights: (6,) gains (x, y, z, rx, ry, rz).
        mode: the rotation error (:func:`rotation_mode`).
    """

    robot: Robot
    target_inv: np.ndarray
    weights: np.ndarray
    mode: int

    @staticmethod
    def make(robot: Robot, targets: np.ndarray, weights: np.ndarray | None = None) -> IKProblem:
        """From world_T_target poses (B, 4, 4); weights None -> :func:`default_weights`."""
        targets = np.asarray(targets, dtype=float)
        if targets.ndim != 3 or targets.shape[1:] != (4, 4) or not np.all(np.isfinite(targets)):
            raise IKError(f"targets: expected finite (B, 4, 4) poses, got shape {targets.shape}")
        w = check_weights(weights, robot)
        target_inv = np.ascontiguousarray(invert_transform(targets))
        return IKProblem(robot, target_inv, w, rotation_mode(w))

    def errors(self, q: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """q (b, K, n) for the targets idx (b,) -> e (b, K, 6) as in the module docstring
        (blocks of targets in threads for a large batch: :func:`planners.kernels.map_blocks`)."""
        q = as_input(q)
        target_inv, chain = self.target_inv[idx], self.robot.chain
        blocks = map_blocks(
            lambda a, b: kik.ik_errors(chain, q[a:b], target_inv[a:b], self.mode),
            q.shape[0], minimum=PARALLEL_CONFIGURATIONS // max(1, q.shape[1]),
        )  # fmt: skip
        return blocks[0] if len(blocks) == 1 else np.concatenate(blocks)

    def fitness(self, q: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """q (b, K, n) for the targets idx (b,) -> the Eq. 5 fitness (b, K)."""
        return kik.weighted_norms(self.errors(q, idx), self.weights)

    def refine(self, q, idx, tol_p: float, tol_r: float, max_iterations: int,
               stall: tuple[int, int, float] = (0, 0, 1.0)):  # fmt: skip
        """Projected Levenberg-Marquardt (:func:`planners.kernels.ik.lm_refine`) from q (b, K,
        n) within the robot's joint range: each target's starts are tried in order, and it
        stops once one is within LM_MARGIN of both tolerances. ``stall`` = (from, window,
        ratio) abandons a start whose cost, from iteration ``from`` on, is above ``ratio``
        times its cost ``window`` iterations earlier (window 0: never; see :class:`LMOptions`).
        Targets are independent: blocks of a large batch run in threads, with the same bits.

        Returns:
            q (b, K, n), fitness (b, K), iterations (b,) of all starts tried, trace (b,
            max_iterations + 1, 6): the error per iteration of the last start tried (NaN after
            it stopped), that start's iterations (b,), and the error e (b, K, 6) of each q (as
            :meth:`errors` gives it).
        """
        q = as_input(q)
        target_inv, chain = self.target_inv[idx], self.robot.chain
        lower, upper = self.robot.lower, self.robot.upper
        tol = ((LM_MARGIN * tol_p) ** 2, (LM_MARGIN * tol_r) ** 2)

        def block(a, b):
            return kik.lm_refine(chain, q[a:b], target_inv[a:b], self.mode, self.weights, lower,
                                 upper, tol[0], tol[1], max_iterations, stall)  # fmt: skip

        blocks = map_blocks(block, q.shape[0], minimum=PARALLEL_TARGETS)
        if len(blocks) == 1:
            return blocks[0]
        return tuple(np.concatenate(parts) for parts in zip(*blocks, strict=True))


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
        reason: why the solver stopped: with refinement ``lm_converged`` or ``lm_exhausted``
            (every LM round used without success); without it PSO's ``pso_reason``.
        pso_reason: why the swarm stopped (``tolerance``, ``stalled``, ``max_iterations``).
        history: per PSO iteration (index 0 = initial swarm) of the global best: ``fitness``,
            ``position_error`` [m] and ``axis_error`` (iterations, 3) [m], the x, y, z error in
            the target frame (the paper's Table 1 curves); ``lm_error`` (steps, 6): the error
            vector (x, y, z [m], rotation [rad]) of the best LM start at each LM iteration,
            round after round (empty without refinement).
    """

    q: np.ndarray
    success: bool
    position_error: float
    orientation_error: float
    fitness: float
    iterations: int
    refine_iterations: int
    reason: str
    pso_reason: str = ""
    history: dict[str, np.ndarray] = field(default_factory=dict)


LM_MARGIN = 0.01  # LM stops a target once its errors are this fraction of the tolerances
# Batches from these sizes are split across threads (a suite's or a benchmark's thousand
# targets); planning's own calls are far smaller and stay on the caller's thread.
PARALLEL_CONFIGURATIONS = 8192
PARALLEL_TARGETS = 512


@dataclass(frozen=True)
class LMOptions:
    """The Levenberg-Marquardt polish after the swarm (``IKOptions.refine``)."""

    starts: int = 4  # LM starts in the first round (q0, the swarm's best, random restarts)
    rounds: int = 8  # rounds (growing, see solve_ik_batch) until one start succeeds
    iterations: int = 25  # LM iterations per start at most
    # A start is abandoned as stalled when, from iteration stall_from on, its cost is above
    # stall_ratio times its cost stall_window iterations before (stall_window 0: never). A start
    # that converges does so superlinearly; one that ends at a joint limit short of the target
    # (how nearly every failing start ends) creeps. Measured on the LM traces of 2,000 random
    # targets per arm (one swarm start and 16 random restarts each): LM iterations -34 % (Puma)
    # / -40 % (ViperX), with 0.5 % of the targets solved by a later start than without the rule
    # (none left unsolved).
    stall_from: int = 12
    stall_window: int = 6
    stall_ratio: float = 0.9

    @property
    def stall(self) -> tuple[int, int, float]:
        return (self.stall_from, self.stall_window, self.stall_ratio)


# The swarm before LM only needs to land in a basin: few particles and iterations, and it stops
# once the fitness is 0.02 (LM polishes the rest). Without refinement use the paper's ranges
# (e.g. 50 particles x 100-500 iterations).
REFINE_SWARM = PSOOptions(particles=16, max_iterations=3, tol=0.02, stall_iterations=15)


@dataclass(frozen=True)
class IKOptions:
    """Solver settings: a swarm (:class:`planners.pso.PSOOptions`), then, with ``refine``, an LM
    polish (:class:`LMOptions`); success is judged at ``tol_position`` [m] and
    ``tol_orientation`` [rad]. ``pso.tol`` applies only when refinement follows: without it the
    swarm runs to its stall rule or its iteration budget.

    :meth:`with_` sets fields by name, routing PSO and LM names into their parts:
    ``IKOptions().with_(refine=False, particles=50, max_iterations=100)``.
    """

    pso: PSOOptions = REFINE_SWARM
    lm: LMOptions = LMOptions()
    refine: bool = True
    tol_position: float = 1e-6
    tol_orientation: float = 1e-6

    def with_(self, **changes) -> IKOptions:
        own = {k: v for k, v in changes.items() if k in _IK_FIELDS}
        swarm = {k: v for k, v in changes.items() if k in _PSO_FIELDS}
        lm = {k: v for k, v in changes.items() if k in _LM_FIELDS}
        unknown = set(changes) - set(own) - set(swarm) - set(lm)
        if unknown:
            allowed = sorted(_IK_FIELDS | _PSO_FIELDS | _LM_FIELDS)
            raise IKError(f"unknown IK options {sorted(unknown)}; allowed: {allowed}")
        return replace(self, **own, pso=replace(self.pso, **swarm), lm=replace(self.lm, **lm))


_IK_FIELDS = set(IKOptions.__dataclass_fields__) - {"pso", "lm"}
_PSO_FIELDS = set(PSOOptions.__dataclass_fields__)
_LM_FIELDS = set(LMOptions.__dataclass_fields__)


def solve_ik_batch(
    robot: Robot,
    targets: np.ndarray,
    *,
    q0: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    seed: int | np.random.Generator | None = 0,
    options: IKOptions = IKOptions(),
) -> list[IKResult]:
    """Solve many targets in one vectorised call (all swarms evaluated together; each target's
    answer is the same whatever else is in the batch, given its random stream).

    Args:
        robot: the arm.
        targets: (B, 4, 4) world_T_target poses.
        q0: (n,) or (B, n) warm starts [rad] (each is one particle), or None.
        weights: (6,) gains (x, y, z, rx, ry, rz); default :func:`default_weights`.
        seed: int or Generator (the same seed gives the same bits).
        options: :class:`IKOptions`.
    """
    problem = IKProblem.make(robot, targets, weights)
    B, n = problem.target_inv.shape[0], robot.n
    lower, upper = robot.qlim[:, 0], robot.qlim[:, 1]
    init = None
    if q0 is not None:
        q0 = np.broadcast_to(np.asarray(q0, dtype=float), (B, n))
        if not np.all(np.isfinite(q0)):
            raise IKError("q0: must be finite")
        q0 = np.clip(q0, lower, upper)
        init = q0[:, None, :]

    pso_options = options.pso if options.refine else replace(options.pso, tol=None)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    swarm = swarm_batch(problem.fitness, lower, upper, B, pso_options, seed=rng, init=init)
    rows = np.arange(B)
    ref = q0

    def evaluate(cand, idx, e=None):
        e = problem.errors(cand, idx) if e is None else e
        fit = np.sqrt(np.einsum("...k,k->...", e * e, problem.weights))
        pos_err = np.linalg.norm(e[..., :3], axis=-1)
        rot_err = np.linalg.norm(e[..., 3:], axis=-1)
        ok = (pos_err <= options.tol_position) & (rot_err <= options.tol_orientation)
        # Among the starts that succeed, the one closest to q0 wins (without q0: lowest fitness).
        closeness = fit if ref is None else np.linalg.norm(cand - ref[idx][:, None], axis=-1)
        score = np.where(ok, closeness, np.inf)
        pick = np.where(ok.any(axis=1), np.argmin(score, axis=1), np.argmin(fit, axis=1))
        r = np.arange(len(idx))
        return cand[r, pick], ok[r, pick], fit[r, pick], pos_err[r, pick], rot_err[r, pick]

    q_best = swarm.position.copy()
    lm_its = np.zeros(B, dtype=int)
    lm_trace: list[list[np.ndarray]] = [[] for _ in range(B)]
    refine = options.refine and options.lm.rounds > 0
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
        K0 = max(1, options.lm.starts)
        pending = rows[~ok_best]
        for r in range(options.lm.rounds):
            if pending.size == 0:
                break
            # Rounds grow (K0, K0, 4 K0, 16 K0, then 64 at most): most targets converge from
            # the first few starts; the few whose in-limits basin is small get many restarts.
            K = min(K0 * 4 ** max(0, r - 1), max(K0, 64))
            # Random restarts, as a random-restart LM would; the first round leads with q0 and
            # the swarm's best. Not the swarm's other personal bests: after a few iterations
            # they crowd the best's basin, and where that basin's solution lies beyond a joint
            # limit they all stall at that limit together (random targets, 16 starts each: some
            # start succeeded for 94 % (Puma) / 86 % (vx300) of the targets from the personal
            # bests, 99 % from random starts).
            starts = lower + rng.random((pending.size, K, n)) * (upper - lower)
            if r == 0:
                # q0 always starts: its own basin (the branch the path is on) is explored
                # whatever the swarm found, so continuity does not hang on the seed.
                best = q_best[pending]  # the swarm's (no round has written q_best yet)
                lead = best[:, None] if q0 is None else np.stack([q0[pending], best], 1)
                starts[:, : lead.shape[1]] = lead[:, :K]
            cand, _, its, trace, last, e_cand = problem.refine(
                starts,
                pending,
                options.tol_position,
                options.tol_orientation,
                options.lm.iterations,
                options.lm.stall,
            )
            lm_its[pending] += its
            for row, b in enumerate(pending):  # the LM's own convergence curve, round by round
                lm_trace[b].append(trace[row, : last[row] + 1])
            qc, okc, fitc, pec, rec = evaluate(cand, pending, e_cand)
            better = okc | (~ok_best[pending] & (fitc < fit_best[pending]))
            upd = pending[better]
            q_best[upd], ok_best[upd], fit_best[upd] = qc[better], okc[better], fitc[better]
            pe_best[upd], re_best[upd] = pec[better], rec[better]
            pending = pending[~okc]
    # The Table 1 curves: the error of the global best at every PSO iteration, computed once
    # afterwards from the recorded global bests (one compiled call; a target's entries after it
    # stopped repeat its last and are cut off below).
    e_hist = problem.errors(swarm.history["best_position"], rows)[..., :3]  # (B, steps, 3)
    e_norm = np.linalg.norm(e_hist, axis=-1)
    steps = (swarm.iterations + 1).tolist()
    if not refine:
        reasons = swarm.reason
    else:
        reasons = ["lm_converged" if ok else "lm_exhausted" for ok in ok_best]
    ok, pe, re, fit, its = (x.tolist() for x in (ok_best, pe_best, re_best, fit_best, lm_its))
    no_lm = np.empty((0, 6))
    return [
        IKResult(
            q=q_best[b],  # rows of a fresh array (views: nothing else writes it)
            success=ok[b],
            position_error=pe[b],
            orientation_error=re[b],
            fitness=fit[b],
            iterations=steps[b] - 1,
            refine_iterations=its[b],
            reason=reasons[b],
            pso_reason=swarm.reason[b],
            history={
                "fitness": swarm.history["best_fitness"][b, : steps[b]],
                "position_error": e_norm[b, : steps[b]],
                "axis_error": e_hist[b, : steps[b]],
                "lm_error": (lm_trace[b][0] if len(lm_trace[b]) == 1
                             else np.concatenate(lm_trace[b]) if lm_trace[b] else no_lm),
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
    """Solve one target pose (4, 4); keyword ``overrides`` go to :meth:`IKOptions.with_`.

    Example: ``solve_ik(robot, T, q0=q_prev, refine=False, particles=50, max_iterations=500)``.
    """
    if overrides:
        options = options.with_(**overrides)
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
    problem = IKProblem.make(robot, targets, weights)
    lower, upper = robot.qlim[:, 0], robot.qlim[:, 1]
    B = problem.target_inv.shape[0]
    q = np.clip(np.asarray(q_start, dtype=float).reshape(B, 1, robot.n), lower, upper)
    rows = np.arange(B)
    q, *_, e = problem.refine(q, rows, tol_position, tol_orientation, iterations)
    e = e[:, 0]  # the refine's own errors of q: the bits problem.errors(q) would give
    return q[:, 0], np.linalg.norm(e[:, :3], axis=-1), np.linalg.norm(e[:, 3:], axis=-1)
