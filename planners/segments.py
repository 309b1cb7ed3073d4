"""Trajectory segments: each a geometric path under a time law, evaluated at local times.

Three kinds, behind one protocol (:class:`Segment`: ``duration`` and ``evaluate(tau) -> (q,
qd, qdd)``):

* :class:`QuinticSegment`: one quintic per joint (Eq. 3), whose shape depends on its timing
  when its boundary velocities are not zero (continuous via points), so it stays a
  segment-level construction;
* :class:`TimedLineSegment`: a straight joint line under the time-optimal law;
* :class:`CartesianSegment`: a straight tool line (IK-tracked) under a time law.

Continuous via points (the ``continuous`` rule): the via velocity of joint j at an interior
waypoint is the mean of the adjacent segments' average slopes dq/T (rest-to-rest times), or 0
where the two slopes differ in sign or one is zero (Craig's heuristic, as in the toolbox's
``mstraj``), clipped to v_max; accelerations at vias are 0 (:func:`via_velocities`). A
segment's duration is then the smallest that keeps its **exact** peaks (roots of qdd and
jerk) within the limits (:func:`tight_duration`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planners.errors import TrajectoryError
from planners.kernels import as_input
from planners.kernels import quintic as kquintic
from planners.limits import Limits
from planners.path import CartesianPath, JointLine, track_cartesian_line
from planners.quintic import evaluate, polyval, quintic_normalised, rest_to_rest_duration, round_up
from planners.robots import Robot
from planners.timing import BETWEEN_CHECKS, path_time_law, time_optimal_law

# [s] the shortest segment, one control step: a segment between two equal nodes (a repeated
# waypoint) is a rest this long, and no time law makes a segment shorter.
REST = 1e-3


class Segment(Protocol):
    duration: float

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@dataclass(frozen=True, eq=False)
class QuinticSegment:
    """One quintic per joint over [0, duration]; ``normalised`` (6, n) coefficients in u = t/T;
    ``note``: what was done differently from what was asked for this segment, if anything."""

    normalised: np.ndarray
    duration: float
    note: str = ""

    @property
    def coeffs(self) -> np.ndarray:
        """The paper's Eq. 3 coefficients a0..a5 (6, n): q(t) = sum_k a_k t^k."""
        return self.normalised / (self.duration ** np.arange(6))[:, None]

    @staticmethod
    def make(q0, q1, T, v0=0.0, v1=0.0, a0=0.0, a1=0.0, note: str = "") -> QuinticSegment:
        return QuinticSegment(quintic_normalised(q0, q1, T, v0, v1, a0, a1), float(T), note)

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Local times tau (N,) [s] -> q [rad], qd [rad/s], qdd [rad/s^2], each (N, n)."""
        return evaluate(self.normalised, self.duration, np.asarray(tau, float))

    def jerk(self, tau: np.ndarray) -> np.ndarray:
        return polyval(self.normalised, self.duration, np.asarray(tau, float))[3]

    def position_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact min and max of q per joint over [0, T] (n,), from the roots of qd (a quartic
        in u, solved per joint by companion eigenvalues)."""
        b = self.normalised
        u = [np.zeros(b.shape[1]), np.ones(b.shape[1])]
        vel = np.stack([b[1], 2 * b[2], 3 * b[3], 4 * b[4], 5 * b[5]], axis=1)  # (n, 5)
        extra = np.full((b.shape[1], 4), np.nan)
        for j, c in enumerate(vel):  # n <= 7 joints, a few segments per trajectory
            nz = np.flatnonzero(np.abs(c) > 1e-14 * max(np.abs(c).max(), 1e-300))
            if nz.size and nz[-1] > 0:
                r = np.roots(c[: nz[-1] + 1][::-1])
                r = r.real[np.abs(r.imag) <= 1e-9]
                r = r[(r >= 0.0) & (r <= 1.0)]
                extra[j, : r.size] = r
        uu = np.concatenate([np.stack(u, axis=1), np.nan_to_num(extra, nan=0.0)], axis=1)
        q = np.zeros_like(uu)
        for k in range(5, -1, -1):
            q = q * uu + b[k][:, None]
        return q.min(axis=1), q.max(axis=1)

    def peaks(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact max |qd| and max |qdd| per joint over [0, T] (n,), from the derivative roots
        (vectorised over joints)."""
        # In u = t / T: qd T = b1 + 2 b2 u + 3 b3 u^2 + 4 b4 u^3 + 5 b5 u^4, whose extrema are
        # the roots of qdd T^2 = 2 b2 + 6 b3 u + 12 b4 u^2 + 20 b5 u^3; likewise qdd and jerk
        # (compiled: :func:`planners.kernels.quintic.quintic_peaks`).
        n = self.normalised.shape[1]
        peak_v, peak_a = np.empty(n), np.empty(n)
        kquintic.quintic_peaks(
            np.ascontiguousarray(self.normalised), self.duration, peak_v, peak_a
        )
        return peak_v, peak_a


@dataclass(frozen=True, eq=False)
class TimedLineSegment:
    """A straight joint line q0 -> q1 under a time-optimal law (:mod:`planners.timing`), at
    rest at both ends."""

    q0: np.ndarray
    q1: np.ndarray
    law: object  # planners.timing.OptimalTimeLaw
    note: str = ""

    @property
    def duration(self) -> float:
        return self.law.duration

    @staticmethod
    def make(q0, q1, limits: Limits, note: str = "") -> TimedLineSegment:
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        # A straight line's velocity and acceleration peaks are at checked samples: exact, no
        # margin beyond the check; its torque, nonlinear in q, is not (the usual margin).
        margin = 0.0 if limits.torque is None else BETWEEN_CHECKS
        law = time_optimal_law(JointLine(q0, q1), limits, margin=margin)
        return TimedLineSegment(q0, q1, law, note)

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, sd, sdd = self.law(np.asarray(tau, float))
        dq = self.q1 - self.q0
        return self.q0 + s[:, None] * dq, sd[:, None] * dq, sdd[:, None] * dq


def tight_duration(q0, q1, v0, v1, limits: Limits, step) -> float:
    """Smallest T (bisection, compiled: :func:`planners.kernels.quintic.tight_duration`) whose
    quintic with fixed boundary velocities is within the limits."""
    T_hi = kquintic.tight_duration(
        as_input(q0), as_input(q1), as_input(v0), as_input(v1), as_input(limits.velocity),
        as_input(limits.acceleration), max(rest_to_rest_duration(q1 - q0, limits), REST),
    )  # fmt: skip
    if T_hi < 0:
        raise TrajectoryError("no duration keeps this segment within the limits")
    T = round_up(T_hi, step)
    while not limits.within(*QuinticSegment.make(q0, q1, T, v0, v1).peaks()):
        T = round_up(T * 1.001, step)  # rounding can, rarely, cross a non-monotone peak
    return T


def via_velocities(waypoints: np.ndarray, durations: np.ndarray, limits: Limits) -> np.ndarray:
    """The ``continuous`` rule (module docstring): (K+1, n) velocities, zero at both ends."""
    slopes = np.diff(waypoints, axis=0) / durations[:, None]  # (K, n)
    v = np.zeros_like(waypoints)
    if len(slopes) >= 2:
        a, b = slopes[:-1], slopes[1:]
        same = (np.sign(a) == np.sign(b)) & (a != 0) & (b != 0)
        v[1:-1] = np.where(same, 0.5 * (a + b), 0.0)
    return np.clip(v, -limits.velocity, limits.velocity)


# ---------------------------------------------------------------------------------------------
# Cartesian segments


@dataclass(frozen=True, eq=False)
class CartesianSegment:
    """A straight end-effector line: a geometric path (:class:`planners.path.CartesianPath`)
    under a time law (:mod:`planners.timing`), composed: at local time tau the law gives s,
    s_dot, s_ddot and the path q(s) (IK on the exact line), so ``qd = Q'(s) s_dot`` and ``qdd =
    Q''(s) s_dot^2 + Q'(s) s_ddot`` (the chain rule of Eq. 7 in joint space)."""

    path: CartesianPath
    law: object  # planners.timing.QuinticPathLaw, QuinticOptimalLaw or OptimalTimeLaw

    @property
    def duration(self) -> float:
        return float(self.law.duration)

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, sd, sdd = self.law(np.asarray(tau, float))
        q, dQ, ddQ = self.path.at(s)
        return q, dQ * sd[:, None], ddQ * (sd * sd)[:, None] + dQ * sdd[:, None]


def rest_segment(q, step: float | None = None, note: str = "") -> QuinticSegment:
    """A rest at ``q`` (n,) of :data:`REST` seconds (rounded up to ``step``): what a segment
    between two equal nodes is, in every mode (no line to track, no path to time)."""
    q = np.asarray(q, float)
    return QuinticSegment.make(q, q, round_up(REST, step), note=note)


def cartesian_segment(
    robot: Robot,
    q_start: np.ndarray,
    T_end: np.ndarray,
    *,
    weights: np.ndarray,
    limits: Limits,
    spacing: float = 0.002,
    max_joint_step: float = 0.2,
    step: float | None = None,
    label: str = "segment",
    timing: str = "quintic",
) -> CartesianSegment:
    """A straight line from fkine(q_start) to T_end (:func:`planners.path.track_cartesian_line`)
    under the time law of ``timing`` (:func:`planners.timing.path_time_law`)."""
    path = track_cartesian_line(
        robot, q_start, T_end, weights=weights, spacing=spacing, max_joint_step=max_joint_step,
        label=label,
    )  # fmt: skip
    return CartesianSegment(path, path_time_law(path, limits, timing, step))
