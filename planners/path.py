"""Geometric paths: which configurations, in order, before any timing (a time law, in
:mod:`planners.timing`, says when; a :class:`planners.trajectory.Trajectory` composes the two).

Every path is a :class:`GeometricPath` (toppra's ``AbstractGeometricPath``): ``path(s, order)``
gives Q(s), Q'(s) or Q''(s) (N, n) at path fractions s (N,) in [0, 1], and ``knots`` the path
fractions where it is defined from data (None for a closed form).

A joint line is its two ends (:class:`JointLine`). A Cartesian straight line is a :class:`CartesianPath`: the tool's
poses along the line (position linear, orientation slerp: :func:`ctraj`), tracked to joints by
IK at an adaptive grid of path fractions (:func:`track_cartesian_line`), with a cubic spline
Q(s) through the grid for its derivatives and, at any s, the IK polish of Q(s) onto the exact
line (:meth:`CartesianPath.at`): what is sampled is what is simulated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from planners.errors import TrajectoryError
from planners.ik import LM_MARGIN, PARALLEL_TARGETS, IKProblem, check_weights, rotation_mode
from planners.kernels import as_input, map_blocks
from planners.kernels import ik as kik
from planners.kernels import line as kline
from planners.kinematics import fkine
from planners.robots import Robot
from planners.spline import CubicSpline
from planners.transforms import matrix_to_quat

FINE_JOINT_STEP = 0.02  # [rad] most any joint moves between two grid points of a line
# [rad] most the exact-line IK may differ from the grid's spline between grid points (see
# track_cartesian_line), and how many rounds of midpoints may be added to get there.
SPLINE_TOL = 1e-6
SPLINE_ROUNDS = 12


class GeometricPath(Protocol):
    """Q(s) on s in [0, 1] (module docstring)."""

    knots: np.ndarray | None

    def __call__(self, s: np.ndarray, order: int = 0) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class JointLine:
    """The straight joint line from q0 to q1 (n,): Q(s) = q0 + s (q1 - q0)."""

    q0: np.ndarray
    q1: np.ndarray
    knots = None

    def __call__(self, s: np.ndarray, order: int = 0) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, float))
        dq = self.q1 - self.q0
        if order == 0:
            return self.q0 + s[:, None] * dq
        if order == 1:
            return np.broadcast_to(dq, (len(s), len(dq)))
        return np.zeros((len(s), len(dq)))


def line_quaternions(T0: np.ndarray, T1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The end orientations of a straight line as unit quaternions [w, x, y, z], the second on
    the first's side (the slerp between them takes the short way round)."""
    qa, qb = matrix_to_quat(T0[:3, :3]), matrix_to_quat(T1[:3, :3])
    return qa, (-qb if qa @ qb < 0.0 else qb)


def ctraj(T0: np.ndarray, T1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Poses along the straight line from T0 to T1 (position linear, orientation slerp) at path
    fractions s (N,) in [0, 1] -> (N, 4, 4), like the toolbox's ``ctraj``
    (:func:`planners.kernels.line.line_poses`, the rule the line tracker follows)."""
    s = np.ascontiguousarray(np.atleast_1d(np.asarray(s, float)))
    T0, T1 = np.asarray(T0, float), np.asarray(T1, float)
    qa, qb = line_quaternions(T0, T1)
    return kline.line_poses(T0[:3, 3].copy(), T1[:3, 3].copy(), qa, qb, np.asarray(s, float),
                            False, np.eye(3))  # fmt: skip


@dataclass(frozen=True, eq=False)
class CartesianPath:
    """A straight tool line from ``start`` to ``end`` (4, 4) tracked to joints.

    Attributes:
        s_grid: (M,) path fractions of the IK grid; q_grid: (M, n) its IK solutions [rad].
        spline: the cubic spline Q(s) through the grid (its derivatives Q', Q'').
        weights: (6,) the IK gains (position only, a free axis, or the full pose).
        label: how errors name the line (e.g. ``segment 2``).
    """

    robot: Robot
    start: np.ndarray
    end: np.ndarray
    s_grid: np.ndarray
    q_grid: np.ndarray
    spline: CubicSpline
    weights: np.ndarray
    label: str = "segment"

    @property
    def knots(self) -> np.ndarray:
        """The IK grid's path fractions (the spline's knots)."""
        return self.s_grid

    def __call__(self, s: np.ndarray, order: int = 0) -> np.ndarray:
        """The spline's Q(s), Q'(s) or Q''(s) (:class:`GeometricPath`; the time laws use its
        derivatives, :meth:`at` the exact-line configurations)."""
        return self.spline(np.atleast_1d(np.asarray(s, float)), order)

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The path at fractions s (N,): q (N, n), IK on the exact line from Q(s); and the
        spline's Q'(s), Q''(s) (N, n) (the polish moves q by far less than the spline's own
        interpolation error)."""
        s = np.asarray(s, float)
        return self.on_line(s, self.spline(s)), self.spline(s, 1), self.spline(s, 2)

    def on_line(self, s: np.ndarray, q_guess: np.ndarray) -> np.ndarray:
        """IK on the line at path fractions s (N,), from guesses (N, n) -> q (N, n) [rad].

        Raises TrajectoryError if a point cannot be solved to 1e-6 m / 1e-6 rad."""
        q, pe, oe = line_ik(self.robot, self.start, self.end, s, q_guess, self.weights)
        bad = (pe > 1e-6) | (oe > 1e-6)
        if np.any(bad):
            k = int(np.argmax(pe + oe))
            raise TrajectoryError(
                f"{self.label}: IK on the line failed at s = {s[k]:.4f} ({pe[k]:.2e} m, "
                f"{oe[k]:.2e} rad)"
            )
        return q


def line_ik(robot: Robot, T0: np.ndarray, T1: np.ndarray, s: np.ndarray, q_guess: np.ndarray,
            weights: np.ndarray, iterations: int = 10, tol: float = 1e-6):
    """IK on the straight line from T0 to T1 (4, 4) at fractions s (N,) from guesses (N, n):
    :func:`planners.ik.track_ik` (``iterations`` Levenberg-Marquardt steps at most, to ``tol``
    m and rad) of the line's poses (:func:`ctraj`; where ``weights`` leave the rotation free,
    with each guess's own tool rotation), the same bits, without its (N, 4, 4) poses: the
    targets and the starts' errors in one compiled pass
    (:func:`planners.kernels.line.line_starts`), the LM only for the starts not within
    tolerance already (most of a line's, from its spline, are).

    Returns q (N, n) [rad], position error (N,) [m], orientation error (N,) [rad]."""
    s = as_input(np.atleast_1d(np.asarray(s, float)))
    q_guess = as_input(q_guess)
    w = check_weights(weights, robot)
    mode = rotation_mode(w)
    T0, T1 = np.asarray(T0, float), np.asarray(T1, float)
    qa, qb = line_quaternions(T0, T1)
    tol2 = (LM_MARGIN * tol) ** 2
    free = not np.any(w[3:])
    lower, upper = robot.lower, robot.upper

    def block(a, b):
        return kline.line_starts(robot.chain, T0[:3, 3].copy(), T1[:3, 3].copy(), qa, qb, s[a:b],
                                 free, q_guess[a:b], mode, w, lower, upper, tol2, tol2)  # fmt: skip

    parts = map_blocks(block, len(s), minimum=PARALLEL_TARGETS)
    q, e, target_inv, done = (parts[0] if len(parts) == 1
                              else (np.concatenate(p) for p in zip(*parts, strict=True)))  # fmt: skip
    todo = np.flatnonzero(~done)
    if todo.size:
        q_lm, *_, e_lm = kik.lm_refine(robot.chain, as_input(q[todo][:, None, :]),
                                       target_inv[todo], mode, w, lower, upper, tol2, tol2,
                                       int(iterations))  # fmt: skip
        q[todo], e[todo] = q_lm[:, 0], e_lm[:, 0]
    return q, np.linalg.norm(e[:, :3], axis=-1), np.linalg.norm(e[:, 3:], axis=-1)


def track_cartesian_line(
    robot: Robot,
    q_start: np.ndarray,
    T_end: np.ndarray,
    *,
    weights: np.ndarray,
    spacing: float = 0.002,
    max_joint_step: float = 0.2,
    label: str = "segment",
) -> CartesianPath:
    """The straight line from fkine(q_start) to T_end, IK at points about ``spacing`` [m] apart
    (finer where the joints turn fast: a step whose joints move more than FINE_JOINT_STEP is
    halved, down to 1e-6 of the line, so the spline follows the joint path near a singularity
    instead of cutting the corner).

    Raises TrajectoryError if IK fails along the line or two consecutive grid solutions differ
    by more than ``max_joint_step`` [rad] in any joint (an IK branch jump).
    """
    T_start = fkine(robot, q_start)
    T_end = np.asarray(T_end, float)
    length = float(np.linalg.norm(T_end[:3, 3] - T_start[:3, 3]))
    angle = float(np.linalg.norm(matrix_to_quat(T_start[:3, :3]) - matrix_to_quat(T_end[:3, :3])))
    M = max(8, int(math.ceil(max(length / spacing, angle / 0.01))) + 1)
    rotation_free = not np.any(weights[3:])
    qa, qb = line_quaternions(T_start, T_end)
    problem = IKProblem.make(robot, T_end[None], weights)
    # Compiled, sequential by nature: each point starts from the last.
    s_grid, q_grid, status, s_prev, s_fail, value, value2, q_end = kline.track_line(
        robot.chain, np.clip(np.asarray(q_start, float), robot.qlim[:, 0], robot.qlim[:, 1]),
        np.ascontiguousarray(T_start[:3, 3]), T_end[:3, 3].copy(), qa, qb,
        rotation_free, np.ascontiguousarray(T_start[:3, :3]), problem.mode, problem.weights,
        robot.lower, robot.upper, 1.0 / (M - 1), FINE_JOINT_STEP, max_joint_step, 1e-6, 1e-6,
        LM_MARGIN, 0, 0, 1.0,
    )  # fmt: skip
    if status == 1:
        lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
        held = np.flatnonzero(np.minimum(q_end - lo, hi - q_end) <= 1e-9)
        why = (
            f"runs into the limit{'s' * (held.size > 1)} of joint{'s' * (held.size > 1)} "
            + ", ".join(str(j + 1) for j in held)
            if held.size
            else "leaves the arm's reach"
        )
        raise TrajectoryError(
            f"{label}: the straight line {why} at s = {s_fail:.3f} "
            f"(IK error {value:.2e} m, {value2:.2e} rad)"
        )
    if status == 2:
        raise TrajectoryError(
            f"{label}: IK branch jump of {value:.3f} rad between s = {s_prev:.3f} and "
            f"{s_fail:.3f} (limit {max_joint_step} rad); the line passes a singularity"
        )
    path = CartesianPath(
        robot, T_start, T_end, s_grid, q_grid, CubicSpline(s_grid, q_grid),
        np.asarray(weights, float), label,
    )  # fmt: skip
    return _follow_the_line(path)


def _follow_the_line(path: CartesianPath) -> CartesianPath:
    """The grid refined until its spline follows the exact-line IK between grid points within
    SPLINE_TOL: at() gives the IK configurations and the spline's derivatives, which must be
    the derivatives of those configurations. Where the joint path turns sharply between two
    grid points (a joint that reaches its limit part-way and stays on it while the others take
    over, with redundant joints), the spline rounds the corner and its Q' was up to 10 % off
    the configurations' own for a millisecond of motion; each round adds the midpoints that
    miss, with their IK solutions."""
    s_grid, q_grid = path.s_grid, path.q_grid
    for _ in range(SPLINE_ROUNDS):
        # Every interval again, not only the split ones: a new knot moves the whole spline a
        # little (not-a-knot conditions), so an interval that passed may not pass any more.
        mid = (0.5 * (s_grid[1:] + s_grid[:-1]))[np.diff(s_grid) > 1e-7]
        guess = path.spline(mid)
        q_mid = path.on_line(mid, guess)
        miss = np.abs(q_mid - guess).max(axis=1) > SPLINE_TOL
        if not np.any(miss):
            break
        s_grid = np.concatenate([s_grid, mid[miss]])
        q_grid = np.concatenate([q_grid, q_mid[miss]])
        order = np.argsort(s_grid, kind="stable")
        s_grid, q_grid = s_grid[order], q_grid[order]
        path = replace(path, s_grid=s_grid, q_grid=q_grid,
                       spline=CubicSpline(s_grid, q_grid))  # fmt: skip
    return path
