"""Trajectories: segments (:mod:`planners.segments`) laid end to end in time, and the two
builders the paths use: quintics through joint nodes, and straight Cartesian lines.

``Trajectory.at`` is the one truth; its dense samples (``t``, ``q``, ``qd``, ``qdd`` at ``dt``,
which planning, simulation, plots and renders consume) are a cache of it. A trajectory's
**nodes** are the configurations at its segments' ends: the waypoints, and on an avoiding path
its via points between them (``node_times``; which nodes are waypoints is the path's business,
:class:`planners.plan.PlannedPath`).

Timing of a joint segment: the rest-to-rest quintic (:mod:`planners.quintic`); via points:

* ``stop``: zero velocity and acceleration at every node (the paper's choice);
* ``continuous``: via velocities by the mean-slope rule (:func:`planners.segments.
  via_velocities`), each segment as short as its exact peaks allow; where no duration can,
  the via velocities at its ends are halved (down to a stop) and the neighbours re-timed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from planners.errors import TrajectoryError
from planners.limits import Limits
from planners.quintic import rest_to_rest_duration, round_up
from planners.robots import Robot
from planners.segments import (
    REST,
    QuinticSegment,
    TimedLineSegment,
    cartesian_segment,
    rest_segment,
    tight_duration,
    via_velocities,
)


@dataclass(frozen=True, eq=False)
class Samples:
    """Dense samples: ``t`` (N,) [s]; ``q`` [rad], ``qd`` [rad/s], ``qdd`` [rad/s^2], (N, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Segments end to end in time, with dense samples at ``dt``.

    Attributes:
        segments: the segments (quintic or Cartesian).
        nodes: (K+1, n) joint configurations at the segments' ends [rad] (module docstring).
        node_times: (K+1,) arrival times at the nodes [s] (0 first).
        segment_durations: (K,) [s] between consecutive nodes.
        dt: sample spacing [s].
        t, q, qd, qdd: dense samples (see :class:`Samples`).
        kind: ``"joint"``, ``"cartesian"`` or ``"mixed"``; ``via``: ``"stop"`` or ``"continuous"``.
        notes: anything done differently from what was asked: the segments' own notes (a
            Cartesian line that became a joint quintic, vias that fell back to a stop), in order.
    """

    segments: tuple
    nodes: np.ndarray
    node_times: np.ndarray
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
        return float(self.node_times[-1])

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd at times t (N,) [s] (clamped to [0, duration]) -> each (N, n)."""
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        seg = segment_index(self.node_times, t)
        n = self.nodes.shape[1]
        q, qd, qdd = (np.empty((len(t), n)) for _ in range(3))
        if np.all(seg[1:] >= seg[:-1]):  # times in order (every dense sampling): each segment's
            # samples are one run of them, written through slices instead of boolean masks
            # (the masks' gathers and scatters were 2.5 % of planning)
            edges = np.searchsorted(seg, np.arange(len(self.segments) + 1))
            picks = [(k, slice(edges[k], edges[k + 1])) for k in range(len(self.segments))
                     if edges[k + 1] > edges[k]]  # fmt: skip
        else:
            picks = [(k, mask) for k in range(len(self.segments)) if np.any(mask := seg == k)]
        for k, rows in picks:  # a handful of segments
            q[rows], qd[rows], qdd[rows] = self.segments[k].evaluate(t[rows] - self.node_times[k])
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

    def peaks(self) -> tuple[np.ndarray, np.ndarray]:
        """Peak |qd| [rad/s] and |qdd| [rad/s^2] per joint over the dense samples, each (n,);
        ``limits.within(*trajectory.peaks())`` says whether the samples keep the limits."""
        return np.abs(self.qd).max(axis=0), np.abs(self.qdd).max(axis=0)

    def angular_displacement(self) -> np.ndarray:
        """(K, n) theta_current - theta_previous between consecutive nodes [rad]."""
        return np.diff(self.nodes, axis=0)


def segment_index(boundaries: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Which of the len(boundaries) - 1 segments between sorted times ``boundaries`` each time
    t (N,) falls in (a boundary belongs to the segment it starts; the ends clamp)."""
    return np.clip(np.searchsorted(boundaries, t, side="right") - 1, 0, len(boundaries) - 2)


def path_length(points: np.ndarray) -> float:
    """Length [m] of a polyline (N, 3)."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def unsampled(
    segments, nodes, dt: float = 0.001, kind: str = "joint", via: str = "stop"
) -> Trajectory:
    """:func:`assemble`'s trajectory without its samples (``t`` empty): a piece for
    :func:`concatenate`, which samples the whole once. Sampled first only to be joined, a
    piece's samples were computed twice (a Cartesian line's IK at every millisecond of it)."""
    durations = np.array([s.duration for s in segments])
    times = np.concatenate([[0.0], np.cumsum(durations)])
    return Trajectory(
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


def assemble(
    segments, nodes, dt: float = 0.001, kind: str = "joint", via: str = "stop"
) -> Trajectory:
    """A :class:`Trajectory` from segments laid end to end, sampled every dt [s]."""
    stub = unsampled(segments, nodes, dt, kind, via)
    times, durations = stub.node_times, stub.segment_durations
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
    segments, nodes = [], [trajectories[0].nodes[0]]
    for tr in trajectories:
        if not np.allclose(tr.nodes[0], nodes[-1], atol=1e-9):
            raise TrajectoryError("trajectories do not join: each must start where the last ended")
        segments.extend(tr.segments)
        nodes.extend(tr.nodes[1:])
    kinds = {tr.kind for tr in trajectories}
    return assemble(
        segments,
        np.stack(nodes),
        trajectories[0].dt,
        kinds.pop() if len(kinds) == 1 else "mixed",
        via or trajectories[0].via,
    )


# A continuous via velocity halved below this fraction of its joint's velocity limit becomes a
# stop. It used to be halved down to 1e-9 rad/s, about 30 halvings, each re-timing the segments
# that share it: a detour whose via points sit against a joint's limit (the quintic between
# them overshoots the range whatever the velocity) took 55-112 re-timings (39-78 ms, on 3 of
# seed 5151's 120 scenes). 1 % of the limit is at most 7 halvings.
VIA_STOP = 0.01


def _check_nodes(q_nodes, limits: Limits) -> np.ndarray:
    W = np.asarray(q_nodes, dtype=float)
    if W.ndim != 2 or W.shape[0] < 2:
        raise TrajectoryError(f"nodes: expected (K+1 >= 2, n) joint vectors, got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise TrajectoryError("nodes: every value must be finite")
    if W.shape[1] != limits.n:
        raise TrajectoryError(f"nodes have {W.shape[1]} joints, the limits {limits.n}")
    return W


def joint_trajectory(
    q_nodes: np.ndarray,
    limits: Limits,
    *,
    via: str = "stop",
    dt: float = 0.001,
    round_to: float | None = None,
    joint_limits: np.ndarray | None = None,
    timing: str = "quintic",
) -> Trajectory:
    """Quintic segments through joint nodes (K+1, n), each as short as the limits allow.

    Args:
        via: ``"stop"`` or ``"continuous"`` (see the module docstring).
        dt: sample spacing of the dense samples [s].
        round_to: if given, round every duration up to a multiple of it [s] (a control step).
        joint_limits: (n, 2) joint range [rad]; with it, a continuous segment whose exact
            position extremes would leave the range (a quintic overshooting between nodes) has
            its via velocities halved, down to a stop, until it stays inside. Rest-to-rest
            segments are monotone, so a trajectory through in-range nodes always fits.
        timing: ``"quintic"`` (the paper's) or ``"time_optimal"`` (each segment a time-optimal
            straight line, at rest at every node: ``via`` is then ``stop``).
    """
    W = _check_nodes(q_nodes, limits)
    if joint_limits is not None:
        lim = np.asarray(joint_limits, float)
        if np.any(W < lim[:, 0] - 1e-12) or np.any(W > lim[:, 1] + 1e-12):
            raise TrajectoryError("nodes: a joint node lies outside the joint range")
    if via not in ("stop", "continuous"):
        raise TrajectoryError(f"via: expected 'stop' or 'continuous', got {via!r}")
    K = W.shape[0] - 1
    if timing == "time_optimal":
        note = "time_optimal rests at every node" if via == "continuous" else ""
        segments = [
            rest_segment(W[k])
            if np.array_equal(W[k], W[k + 1])
            else TimedLineSegment.make(W[k], W[k + 1], limits, note=note if k == 0 else "")
            for k in range(K)
        ]
        return assemble(segments, W, dt, "joint", "stop")
    rest = np.array([max(rest_to_rest_duration(W[k + 1] - W[k], limits), REST) for k in range(K)])
    if via == "stop":
        segments = [
            QuinticSegment.make(W[k], W[k + 1], round_up(rest[k], round_to)) for k in range(K)
        ]
    else:
        V = via_velocities(W, rest, limits)
        segments = []
        k = 0
        while k < K:
            try:
                T = tight_duration(W[k], W[k + 1], V[k], V[k + 1], limits, round_to)
                segment = QuinticSegment.make(W[k], W[k + 1], T, V[k], V[k + 1])
                if joint_limits is not None and np.any(V[k : k + 2] != 0.0):
                    # (a rest-to-rest segment is monotone: inside whenever its ends are)
                    lo, hi = segment.position_range()
                    if np.any(lo < lim[:, 0] - 1e-12) or np.any(hi > lim[:, 1] + 1e-12):
                        raise TrajectoryError("the segment overshoots the joint range")
            except TrajectoryError:
                # No duration fits these boundary velocities: halve the via velocities at the
                # segment's ends (to zero, a stop, once below VIA_STOP of the joint's limit)
                # and redo from the first segment that shares them.
                halved = 0.5 * V[k : k + 2]
                V[k : k + 2] = np.where(np.abs(halved) > VIA_STOP * limits.velocity, halved, 0.0)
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


SAME_POSE = 1e-9  # [m] and [rad]: a line shorter than this is no line


def same_pose(robot: Robot, q: np.ndarray, T: np.ndarray, weights: np.ndarray) -> bool:
    """Whether the tool at ``q`` already holds pose ``T`` (4, 4) within :data:`SAME_POSE`: in
    position, and in orientation where ``weights`` constrain it (a position-only waypoint
    repeated is the same waypoint whatever the tool's roll)."""
    from planners.kinematics import fkine
    from planners.transforms import rotation_angle

    A = fkine(robot, q)
    T = np.asarray(T, float)
    if np.linalg.norm(A[:3, 3] - T[:3, 3]) > SAME_POSE:
        return False
    if not np.any(np.asarray(weights)[3:]):
        return True
    return bool(rotation_angle(A[:3, :3].T @ T[:3, :3]) <= SAME_POSE)


def cartesian_trajectory(
    robot: Robot,
    q_start: np.ndarray,
    poses: Sequence[np.ndarray],
    limits: Limits,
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
    :class:`planners.segments.CartesianSegment`).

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
    segments, nodes, notes = [], [np.asarray(q_start, float)], []
    for k, T_end in enumerate(poses):
        if same_pose(robot, nodes[-1], T_end, w):
            # A repeated waypoint: a zero-length line, i.e. a rest (no line to track or time)
            segments.append(
                rest_segment(
                    nodes[-1], round_to, f"segment {k + 1}: the same pose again: a rest of 1 ms"
                )
            )
            nodes.append(nodes[-1])
            continue
        try:
            seg = cartesian_segment(
                robot,
                nodes[-1],
                np.asarray(T_end, float),
                weights=w,
                limits=limits,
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
            T = max(rest_to_rest_duration(end - nodes[-1], limits), REST)
            note = f"{exc}; joint interpolation used for segment {k + 1}"
            if timing == "time_optimal":
                seg = TimedLineSegment.make(nodes[-1], end, limits, note=note)
            else:
                seg = QuinticSegment.make(nodes[-1], end, round_up(T, round_to), note=note)
            notes.append(note)
        segments.append(seg)
        nodes.append(end)
    kind = "cartesian" if not notes else "mixed"
    return assemble(segments, np.stack(nodes), dt, kind, "stop")  # samples = at(), polished
