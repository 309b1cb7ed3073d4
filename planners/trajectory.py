"""Trajectories: segments laid end to end in time, each a geometric path under a time law.

The geometry is :mod:`planners.path` (joint lines; Cartesian lines tracked by IK), the time
laws :mod:`planners.timing` (the paper's quintic, quintics in a path coordinate, time-optimal);
here they are composed: quintic joint-space segments (Eq. 3, whose shape depends on their
timing when via velocities are continuous, so they stay a trajectory-level construction),
time-optimal joint lines, and Cartesian segments. ``Trajectory.at`` is the one truth; its dense
samples are a cache of it.

Every trajectory is a :class:`Trajectory`: segments laid end to end in time, plus dense samples
(``t``, ``q``, ``qd``, ``qdd``) at ``dt`` that planning, simulation, plots and renders consume.

Timing (paper 3.1.3.1, "using maximum velocities in joints, the total time is assigned"): a
rest-to-rest quintic over duration T moving joint j by dq_j peaks at |qd| = 15|dq|/(8T) and
|qdd| = 10|dq|/(sqrt(3) T^2), so the shortest T that respects v_max and a_max is
``T = max_j max(15|dq_j|/(8 v_j), sqrt(10|dq_j|/(sqrt(3) a_j)))``.

Via points:

* ``stop``: zero velocity and acceleration at every waypoint (the paper's choice);
* ``continuous``: the via velocity of joint j at an interior waypoint is the mean of the
  adjacent segments' average slopes dq/T (rest-to-rest times), or 0 where the two slopes differ
  in sign or one is zero (Craig's heuristic, as in the toolbox's ``mstraj``); it is clipped to
  v_max; accelerations at vias are 0. Each segment's duration is then the smallest that keeps
  the segment's **exact** peaks (roots of qdd and jerk) within the limits; where no duration
  can, the via velocities at its ends are halved (down to a stop) and the neighbours re-timed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np

from planners.errors import TrajectoryError
from planners.kernels import quintic as kquintic
from planners.kinematics import fkine
from planners.path import CartesianPath, track_cartesian_line
from planners.robots import Robot
from planners.timing import path_time_law, rest_to_rest_duration, round_up, time_optimal_law

# ---------------------------------------------------------------------------------------------
# Quintic segments


def quintic_normalised(q0, q1, T: float, v0=0.0, v1=0.0, a0=0.0, a1=0.0) -> np.ndarray:
    """Coefficients b0..b5 of q = sum_k b_k u^k in normalised time u = t / T -> (6, n).

    Boundary conditions q(0)=q0, q(T)=q1, qd(0)=v0, qd(T)=v1, qdd(0)=a0, qdd(T)=a1.
    """
    q0, q1 = np.atleast_1d(np.asarray(q0, float)), np.atleast_1d(np.asarray(q1, float))
    v0, v1, a0, a1 = (np.broadcast_to(np.asarray(x, float), q0.shape) for x in (v0, v1, a0, a1))
    if not T > 0:
        raise TrajectoryError(f"segment duration must be > 0, got {T}")
    d = q1 - q0
    V0, V1, A0, A1 = v0 * T, v1 * T, a0 * T * T, a1 * T * T
    b3 = 10 * d - 6 * V0 - 4 * V1 - 1.5 * A0 + 0.5 * A1
    b4 = -15 * d + 8 * V0 + 7 * V1 + 1.5 * A0 - A1
    b5 = 6 * d - 3 * V0 - 3 * V1 - 0.5 * A0 + 0.5 * A1
    return np.stack([q0, V0, 0.5 * A0, b3, b4, b5])


def quintic_coefficients(q0, q1, T: float, v0=0.0, v1=0.0, a0=0.0, a1=0.0) -> np.ndarray:
    """Coefficients a0..a5 (Eq. 3) of q(t) = sum_k a_k t^k on [0, T] -> (6, n)."""
    b = quintic_normalised(q0, q1, T, v0, v1, a0, a1)
    return b / (T ** np.arange(6))[:, None]


def _polyval(b: np.ndarray, T: float, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """Normalised coefficients b (6, n), local times tau (N,) -> q, qd, qdd, jerk (N, n).

    Horner's rule in u = tau / T, so the boundary values are exact to rounding of O(|q|)
    however long the segment."""
    u = (tau / T)[:, None]
    q = ((((b[5] * u + b[4]) * u + b[3]) * u + b[2]) * u + b[1]) * u + b[0]
    qd = ((((5 * b[5] * u + 4 * b[4]) * u + 3 * b[3]) * u + 2 * b[2]) * u + b[1]) / T
    qdd = (((20 * b[5] * u + 12 * b[4]) * u + 6 * b[3]) * u + 2 * b[2]) / T**2
    jerk = ((60 * b[5] * u + 24 * b[4]) * u + 6 * b[3]) / T**3
    return q, qd, qdd, jerk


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
        q, qd, qdd, _ = _polyval(self.normalised, self.duration, np.asarray(tau, float))
        return q, qd, qdd

    def jerk(self, tau: np.ndarray) -> np.ndarray:
        return _polyval(self.normalised, self.duration, np.asarray(tau, float))[3]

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
    def make(q0, q1, max_velocity, max_acceleration, note: str = "") -> TimedLineSegment:
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        dq = q1 - q0
        N = lambda s: np.zeros((len(s), len(dq)))  # noqa: E731
        law = time_optimal_law(
            lambda s: np.broadcast_to(dq, (len(s), len(dq))),
            N,
            np.asarray(max_velocity, float),
            np.asarray(max_acceleration, float),
            spline=lambda s, nu=0: q0 + np.asarray(s)[:, None] * dq,
            margin=0.0,  # a straight line's peaks are at checked samples: exact
        )
        return TimedLineSegment(q0, q1, law, note)

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, sd, sdd = self.law(np.asarray(tau, float))
        dq = self.q1 - self.q0
        return self.q0 + s[:, None] * dq, sd[:, None] * dq, sdd[:, None] * dq


def segment_index(boundaries: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Which of the len(boundaries) - 1 segments between sorted times ``boundaries`` each time
    t (N,) falls in (a boundary belongs to the segment it starts; the ends clamp)."""
    return np.clip(np.searchsorted(boundaries, t, side="right") - 1, 0, len(boundaries) - 2)


def _within(peak_v, peak_a, vmax, amax, rel=1e-12) -> bool:
    return bool(np.all(peak_v <= vmax * (1 + rel)) and np.all(peak_a <= amax * (1 + rel)))


def _tight_duration(q0, q1, v0, v1, vmax, amax, step) -> float:
    """Smallest T (bisection, compiled: :func:`planners.kernels.quintic.tight_duration`) whose segment
    with fixed boundary velocities is within limits."""
    f = lambda x: np.ascontiguousarray(x, dtype=float)  # noqa: E731
    T_hi = kquintic.tight_duration(
        f(q0), f(q1), f(v0), f(v1), f(vmax), f(amax),
        max(rest_to_rest_duration(q1 - q0, vmax, amax), 1e-3),
    )  # fmt: skip
    if T_hi < 0:
        raise TrajectoryError("no duration keeps this segment within the limits")
    T = round_up(T_hi, step)
    while not _within(*QuinticSegment.make(q0, q1, T, v0, v1).peaks(), vmax, amax):
        T = round_up(T * 1.001, step)  # rounding can, rarely, cross a non-monotone peak
    return T


def via_velocities(
    waypoints: np.ndarray, durations: np.ndarray, max_velocity: np.ndarray
) -> np.ndarray:
    """The ``continuous`` rule (module docstring): (K+1, n) velocities, zero at both ends."""
    slopes = np.diff(waypoints, axis=0) / durations[:, None]  # (K, n)
    v = np.zeros_like(waypoints)
    if len(slopes) >= 2:
        a, b = slopes[:-1], slopes[1:]
        same = (np.sign(a) == np.sign(b)) & (a != 0) & (b != 0)
        v[1:-1] = np.where(same, 0.5 * (a + b), 0.0)
    return np.clip(v, -max_velocity, max_velocity)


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

    def poses(self, tau: np.ndarray) -> np.ndarray:
        return self.path.poses(self.law(np.asarray(tau, float))[0])

    def ee_velocity_acceleration(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (7): p_dot = dp/ds s_dot, p_ddot = dp/ds s_ddot (+ d2p/ds2 s_dot^2 = 0 on a line)."""
        _, sd, sdd = self.law(np.asarray(tau, float))
        dp = self.path.end[:3, 3] - self.path.start[:3, 3]
        return sd[:, None] * dp, sdd[:, None] * dp


def cartesian_segment(
    robot: Robot,
    q_start: np.ndarray,
    T_end: np.ndarray,
    *,
    weights: np.ndarray,
    max_velocity: np.ndarray,
    max_acceleration: np.ndarray,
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
    law = path_time_law(path.spline, path.s_grid, max_velocity, max_acceleration, timing, step)
    return CartesianSegment(path, law)


# ---------------------------------------------------------------------------------------------
# Trajectories


@dataclass(frozen=True, eq=False)
class Samples:
    """Dense samples: ``t`` (N,) [s]; ``q`` [rad], ``qd`` [rad/s], ``qdd`` [rad/s^2], (N, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True, eq=False)
class LimitsReport:
    """Peak |qd| and |qdd| per joint against the limits (all (n,))."""

    peak_velocity: np.ndarray
    peak_acceleration: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray

    @property
    def velocity_ok(self) -> np.ndarray:
        return self.peak_velocity <= self.max_velocity * (1 + 1e-9)

    @property
    def acceleration_ok(self) -> np.ndarray:
        return self.peak_acceleration <= self.max_acceleration * (1 + 1e-9)

    @property
    def ok(self) -> bool:
        return bool(np.all(self.velocity_ok) and np.all(self.acceleration_ok))


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Segments end to end in time, with dense samples at ``dt``.

    Attributes:
        segments: the segments (quintic or Cartesian).
        nodes: (K+1, n) joint configurations at the segments' ends [rad]: the waypoints, and
            on an avoiding path its via points between them.
        waypoint_times: (K+1,) arrival times [s] (0 first).
        segment_durations: (K,) [s] (the paper's Table 2 "Path 1..4").
        dt: sample spacing [s].
        t, q, qd, qdd: dense samples (see :class:`Samples`).
        kind: ``"joint"``, ``"cartesian"`` or ``"mixed"``; ``via``: ``"stop"`` or ``"continuous"``.
        notes: anything done differently from what was asked: the segments' own notes (a
            Cartesian line that became a joint quintic, vias that fell back to a stop), in order.
    """

    segments: tuple
    nodes: np.ndarray
    waypoint_times: np.ndarray
    segment_durations: np.ndarray
    dt: float
    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    qd: np.ndarray = field(repr=False)
    qdd: np.ndarray = field(repr=False)
    kind: str = "joint"
    via: str = "stop"
    notes: tuple[str, ...] = ()

    @property
    def duration(self) -> float:
        return float(self.waypoint_times[-1])

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd at times t (N,) [s] (clamped to [0, duration]) -> each (N, n)."""
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        seg = segment_index(self.waypoint_times, t)
        n = self.nodes.shape[1]
        q, qd, qdd = (np.empty((len(t), n)) for _ in range(3))
        for k, segment in enumerate(self.segments):  # a handful of segments
            mask = seg == k
            if np.any(mask):
                q[mask], qd[mask], qdd[mask] = segment.evaluate(t[mask] - self.waypoint_times[k])
        return q, qd, qdd

    def sample(self, dt: float) -> Samples:
        """Samples every dt [s] from 0, the final time included (at the trajectory's own dt:
        its stored samples, which are this, computed once)."""
        if not dt > 0:
            raise TrajectoryError(f"dt must be > 0, got {dt}")
        if dt == self.dt and self.t.size:
            return Samples(self.t, self.q, self.qd, self.qdd)
        N = int(math.floor(self.duration / dt + 1e-9)) + 1
        t = np.arange(N) * dt
        if t[-1] < self.duration - 1e-12:
            t = np.append(t, self.duration)
        return Samples(t, *self.at(t))

    def angular_displacement(self) -> np.ndarray:
        """(K, n) theta_current - theta_previous per segment [rad] (the paper's bar charts)."""
        return np.diff(self.nodes, axis=0)

    def ee_path(self, robot: Robot) -> np.ndarray:
        """(N, 3) end-effector positions at the dense samples [m]."""
        return fkine(robot, self.q)[:, :3, 3]

    def limits_report(self, max_velocity, max_acceleration) -> LimitsReport:
        return LimitsReport(
            np.abs(self.qd).max(axis=0),
            np.abs(self.qdd).max(axis=0),
            np.asarray(max_velocity, float),
            np.asarray(max_acceleration, float),
        )


def path_length(points: np.ndarray) -> float:
    """Length [m] of a polyline (N, 3)."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def assemble(
    segments, nodes, dt: float = 0.001, kind: str = "joint", via: str = "stop"
) -> Trajectory:
    """A :class:`Trajectory` from segments laid end to end, sampled every dt [s]."""
    durations = np.array([s.duration for s in segments])
    times = np.concatenate([[0.0], np.cumsum(durations)])
    stub = Trajectory(
        tuple(segments),
        np.asarray(nodes, float),
        times,
        durations,
        dt,
        np.empty(0),
        np.empty((0, 0)),
        np.empty((0, 0)),
        np.empty((0, 0)),
        kind,
        via,
    )
    samples = stub.sample(dt)
    notes = tuple(dict.fromkeys(n for seg in segments if (n := getattr(seg, "note", ""))))
    return Trajectory(
        stub.segments,
        stub.nodes,
        times,
        durations,
        dt,
        samples.t,
        samples.q,
        samples.qd,
        samples.qdd,
        kind,
        via,
        notes,
    )


def concatenate(trajectories: Sequence[Trajectory], via: str | None = None) -> Trajectory:
    """Trajectories one after another (each must start where the previous ended)."""
    segments, waypoints = [], [trajectories[0].nodes[0]]
    for tr in trajectories:
        if not np.allclose(tr.nodes[0], waypoints[-1], atol=1e-9):
            raise TrajectoryError("trajectories do not join: each must start where the last ended")
        segments.extend(tr.segments)
        waypoints.extend(tr.nodes[1:])
    kinds = {tr.kind for tr in trajectories}
    return assemble(
        segments,
        np.stack(waypoints),
        trajectories[0].dt,
        kinds.pop() if len(kinds) == 1 else "mixed",
        via or trajectories[0].via,
    )


def _check_waypoints(q_waypoints, max_velocity, max_acceleration) -> tuple[np.ndarray, ...]:
    W = np.asarray(q_waypoints, dtype=float)
    if W.ndim != 2 or W.shape[0] < 2:
        raise TrajectoryError(
            f"waypoints: expected (K+1 >= 2, n) joint vectors, got shape {W.shape}"
        )
    if not np.all(np.isfinite(W)):
        raise TrajectoryError("waypoints: every value must be finite")
    vmax = np.broadcast_to(np.asarray(max_velocity, float), W.shape[1:])
    amax = np.broadcast_to(np.asarray(max_acceleration, float), W.shape[1:])
    if (
        np.any(~np.isfinite(vmax))
        or np.any(vmax <= 0)
        or np.any(~np.isfinite(amax))
        or np.any(amax <= 0)
    ):
        raise TrajectoryError("limits: max velocity and acceleration must be finite and > 0")
    return W, vmax, amax


def joint_trajectory(
    q_waypoints: np.ndarray,
    max_velocity: np.ndarray,
    max_acceleration: np.ndarray,
    *,
    via: str = "stop",
    dt: float = 0.001,
    round_to: float | None = None,
    joint_limits: np.ndarray | None = None,
    timing: str = "quintic",
) -> Trajectory:
    """Quintic segments through joint waypoints (K+1, n), each as short as the limits allow.

    Args:
        via: ``"stop"`` or ``"continuous"`` (see the module docstring).
        dt: sample spacing of the dense samples [s].
        round_to: if given, round every duration up to a multiple of it [s] (a control step).
        joint_limits: (n, 2) joint range [rad]; with it, a continuous segment whose exact
            position extremes would leave the range (a quintic overshooting between nodes) has
            its via velocities halved, down to a stop, until it stays inside. Rest-to-rest
            segments are monotone, so a trajectory through in-range waypoints always fits.
        timing: ``"quintic"`` (the paper's) or ``"time_optimal"`` (each segment a time-optimal
            straight line, at rest at every waypoint: ``via`` is then ``stop``).
    """
    W, vmax, amax = _check_waypoints(q_waypoints, max_velocity, max_acceleration)
    if joint_limits is not None:
        lim = np.asarray(joint_limits, float)
        if np.any(W < lim[:, 0] - 1e-12) or np.any(W > lim[:, 1] + 1e-12):
            raise TrajectoryError("waypoints: a joint waypoint lies outside the joint range")
    if via not in ("stop", "continuous"):
        raise TrajectoryError(f"via: expected 'stop' or 'continuous', got {via!r}")
    K = W.shape[0] - 1
    if timing == "time_optimal":
        note = "time_optimal rests at every node" if via == "continuous" else ""
        segments = [
            TimedLineSegment.make(W[k], W[k + 1], vmax, amax, note=note if k == 0 else "")
            for k in range(K)
        ]
        return assemble(segments, W, dt, "joint", "stop")
    rest = np.array(
        [max(rest_to_rest_duration(W[k + 1] - W[k], vmax, amax), 1e-3) for k in range(K)]
    )
    if via == "stop":
        segments = [
            QuinticSegment.make(W[k], W[k + 1], round_up(rest[k], round_to)) for k in range(K)
        ]
    else:
        V = via_velocities(W, rest, vmax)
        segments = []
        k = 0
        while k < K:
            try:
                T = _tight_duration(W[k], W[k + 1], V[k], V[k + 1], vmax, amax, round_to)
                segment = QuinticSegment.make(W[k], W[k + 1], T, V[k], V[k + 1])
                if joint_limits is not None and np.any(V[k : k + 2] != 0.0):
                    # (a rest-to-rest segment is monotone: inside whenever its ends are)
                    lo, hi = segment.position_range()
                    if np.any(lo < lim[:, 0] - 1e-12) or np.any(hi > lim[:, 1] + 1e-12):
                        raise TrajectoryError("the segment overshoots the joint range")
            except TrajectoryError:
                # No duration fits these boundary velocities: halve the via velocities at the
                # segment's ends (to zero, a stop, in the end) and redo from the first segment
                # that shares them.
                V[k : k + 2] = np.where(np.abs(V[k : k + 2]) > 1e-9, 0.5 * V[k : k + 2], 0.0)
                k = max(k - 1, 0)
                segments = segments[:k]
                continue
            segments.append(segment)
            k += 1
    return assemble(segments, W, dt, "joint", via)


def jtraj(q0, q1, t: np.ndarray) -> Samples:
    """Rest-to-rest quintic from q0 to q1 sampled at times t (N,) from 0 to t[-1], like the
    toolbox's ``jtraj`` (which uses the same polynomial)."""
    t = np.asarray(t, float)
    seg = QuinticSegment.make(q0, q1, float(t[-1] - t[0]))
    q, qd, qdd = seg.evaluate(t - t[0])
    return Samples(t, q, qd, qdd)


def cartesian_trajectory(
    robot: Robot,
    q_start: np.ndarray,
    poses: Sequence[np.ndarray],
    max_velocity: np.ndarray,
    max_acceleration: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    dt: float = 0.001,
    spacing: float = 0.002,
    round_to: float | None = None,
    fallback_q: Sequence[np.ndarray] | None = None,
    end_check=None,
    timing: str = "quintic",
) -> Trajectory:
    """Straight end-effector lines from fkine(q_start) through ``poses`` (each (4, 4)), stopping
    at each; every evaluated sample is solved exactly by IK on its line (see
    :class:`CartesianSegment`).

    Args:
        fallback_q: optional joint solutions (one per pose). A line that cannot be followed from
            the arm's current branch (it leaves the reach, hits a joint limit or needs a branch
            jump) then becomes a joint quintic to ``fallback_q[k]``, and the trajectory's
            ``notes`` say so; without it such a line raises TrajectoryError.
        end_check: optional ``f(q) -> str | None``: where the line's tracked end configuration
            q (a redundant arm may end the line in another configuration than fallback_q[k])
            gets a reason back (e.g. it is in collision), the line is replaced the same way.
    """
    from planners.ik import default_weights

    w = default_weights(robot) if weights is None else np.asarray(weights, float)
    vmax = np.broadcast_to(np.asarray(max_velocity, float), (robot.n,))
    amax = np.broadcast_to(np.asarray(max_acceleration, float), (robot.n,))
    segments, waypoints, notes = [], [np.asarray(q_start, float)], []
    for k, T_end in enumerate(poses):
        try:
            seg = cartesian_segment(
                robot,
                waypoints[-1],
                np.asarray(T_end, float),
                weights=w,
                max_velocity=vmax,
                max_acceleration=amax,
                spacing=spacing,
                step=round_to,
                label=f"segment {k + 1}",
                timing=timing,
            )
            end = seg.path.q_grid[-1]
            why = None if end_check is None else end_check(end)
            if why is not None and fallback_q is not None:
                raise TrajectoryError(
                    f"segment {k + 1}: the line ends in a configuration that {why}"
                )
        except TrajectoryError as exc:
            if fallback_q is None:
                raise
            end = np.asarray(fallback_q[k], float)
            T = max(rest_to_rest_duration(end - waypoints[-1], vmax, amax), 1e-3)
            note = f"{exc}; joint interpolation used for segment {k + 1}"
            if timing == "time_optimal":
                seg = TimedLineSegment.make(waypoints[-1], end, vmax, amax, note=note)
            else:
                seg = QuinticSegment.make(waypoints[-1], end, round_up(T, round_to), note=note)
            notes.append(note)
        segments.append(seg)
        waypoints.append(end)
    kind = "cartesian" if not notes else "mixed"
    return assemble(segments, np.stack(waypoints), dt, kind, "stop")  # samples = at(), polished


__all__ = [
    "CartesianSegment",
    "LimitsReport",
    "QuinticSegment",
    "Samples",
    "Trajectory",
    "cartesian_segment",
    "cartesian_trajectory",
    "concatenate",
    "joint_trajectory",
    "jtraj",
    "path_length",
    "quintic_coefficients",
    "segment_index",
    "via_velocities",
]
