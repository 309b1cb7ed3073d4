"""The one definition of "free" (OMPL's StateValidityChecker): a configuration is valid when it
lies in the joint range (within JOINT_RANGE_TOL) and keeps every margin (the clearance from
every obstacle, the floor margin, the self margin between link capsules that MuJoCo
collides); a trajectory is free when every dense sample is.

:class:`Validity` answers it for one world; the waypoint IK, every via-point search
(:mod:`planners.search`), the generator and the simulator's verdict (the ``planned-range``
fault) ask it, and the MuJoCo distance test checks the distances it is made of.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from planners.collision import CollisionModel, Margins, WorldDistances
from planners.geometry import Obstacle
from planners.robots import Robot
from planners.trajectory import segment_index

JOINT_RANGE_TOL = 1e-9  # [rad] a planned sample may lie this far outside the joint range
DENSE_DT = 0.001  # [s] a trajectory is checked at least every millisecond ...
DENSE_EE_STEP = 0.005  # [m] ... and wherever the tool moves more than this between samples


def range_excess(q: np.ndarray, qlim: np.ndarray) -> np.ndarray:
    """How far each joint of q (..., n) lies beyond the joint range qlim (n, 2) [rad]: > 0
    outside, <= 0 inside -> (..., n). The one rule the planner, the verdict and the simulator's
    divergence check use."""
    q = np.asarray(q, dtype=float)
    return np.maximum(qlim[:, 0] - q, q - qlim[:, 1])


def range_violation(q: np.ndarray, qlim: np.ndarray) -> np.ndarray:
    """How far each configuration q (..., n) lies outside the joint range, its worst joint, 0
    inside [rad] -> (...,). Joint by joint (NumPy reduces a short last axis element by element:
    the same values, a maximum is exact, 3-4x faster on a trajectory's samples)."""
    q = np.asarray(q, dtype=float)
    out = np.zeros(q.shape[:-1])
    for j in range(q.shape[-1]):
        np.maximum(qlim[j, 0] - q[..., j], out, out=out)  # (a tie keeps out's +0.0)
        np.maximum(q[..., j] - qlim[j, 1], out, out=out)
    return out


@dataclass(frozen=True, eq=False)
class DenseCheck:
    """Dense samples of a trajectory and the smallest distances over them: ``t`` (N,), ``q``
    (N, n), ``ee`` (N, 3); ``segment`` (N,) which segment each sample lies in (between the
    times :meth:`Validity.dense` was given); per segment (K,) the smallest ``obstacle``,
    ``floor`` and ``self`` distance [m] over its samples (+inf where there is nothing of a
    kind), exact: the same as measuring every sample (:meth:`CollisionModel.minima`);
    ``range_violation`` (N,) how far each sample lies outside the joint range [rad] (0 inside);
    ``margins`` the margins the slack is taken against; ``measured``: at how many samples the
    minima needed the obstacles solved."""

    t: np.ndarray
    q: np.ndarray
    ee: np.ndarray
    segment: np.ndarray
    obstacle: np.ndarray
    floor: np.ndarray
    self: np.ndarray
    range_violation: np.ndarray
    margins: Margins
    measured: int = 0

    @property
    def segment_slack(self) -> np.ndarray:
        """(K,) per segment the smallest distance - margin over every kind [m] (>= 0 free)."""
        return self.margins.slack(self.obstacle, self.floor, self.self)

    @property
    def segment_range_violation(self) -> np.ndarray:
        """(K,) per segment how far its worst sample lies outside the joint range [rad]."""
        out = np.zeros(len(self.obstacle))
        np.maximum.at(out, self.segment, self.range_violation)
        return out

    @property
    def min_clearance(self) -> float:
        """Smallest obstacle distance [m] (+inf without obstacles)."""
        return float(self.obstacle.min()) if self.obstacle.size else float("inf")

    @property
    def min_slack(self) -> float:
        return float(self.segment_slack.min()) if self.obstacle.size else float("inf")

    @property
    def free(self) -> bool:
        """Every sample keeps every margin and lies in the joint range."""
        return self.min_slack >= 0.0 and float(self.range_violation.max()) <= JOINT_RANGE_TOL


@dataclass(frozen=True, eq=False)
class FreeCheck:
    """:meth:`Validity.free`'s answer: ``free`` (as DenseCheck.free), the smallest slack [m]
    and the sample it is at (q (n,))."""

    free: bool
    min_slack: float
    worst: np.ndarray


@dataclass(frozen=True, eq=False)
class Validity:
    """Validity in one world: ``robot`` (whose joint range is the valid range, narrowed by a
    planner's joint margin where it plans), its ``world`` (the distances) and the ``margins``.

    Build with :meth:`make`; :meth:`coarse` is the same checker with fewer golden-section
    iterations for boxes and cylinders (a search's fitness), :meth:`widened` keeps more."""

    robot: Robot
    world: CollisionModel
    margins: Margins = field(default_factory=Margins)

    @staticmethod
    def make(robot: Robot, obstacles: Sequence[Obstacle] = (), margins: Margins | None = None,
             iterations: int = 60, floor: bool = True) -> Validity:  # fmt: skip
        world = CollisionModel.make(robot, obstacles, iterations, floor)
        return Validity(robot, world, Margins() if margins is None else margins)

    def coarse(self, iterations: int = 20) -> Validity:
        w = self.world
        return replace(self, world=CollisionModel.make(w.robot, w.obstacles, iterations, w.floor))

    def widened(self, extra: float) -> Validity:
        """The same world, every margin ``extra`` [m] larger."""
        return replace(self, margins=self.margins.widened(extra))

    @property
    def margin_array(self) -> np.ndarray:
        """(3,) [m] the obstacle, floor and self margins, as the kernels take them."""
        m = self.margins
        return np.array([m.obstacle, m.floor, m.self], dtype=float)

    # --- configurations -------------------------------------------------------------------

    def slack(self, q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
        """(m,) min over every kind of distance - margin [m] for q (m, n): >= 0 keeps every
        margin (the joint range aside)."""
        return self.world.slack(q, self.margins, cutoff)

    def range_violation(self, q: np.ndarray) -> np.ndarray:
        """(m,) how far q (m, n) lies outside the joint range [rad] (0 inside)."""
        return range_violation(q, self.robot.qlim)

    def valid(self, q: np.ndarray, cutoff: float | None = None) -> np.ndarray:
        """(m,) bool: q (m, n) keeps every margin and lies in the joint range."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        return (self.slack(q, cutoff) >= 0.0) & (self.range_violation(q) <= JOINT_RANGE_TOL)

    def distances(self, q: np.ndarray, cutoff: float | None = None) -> WorldDistances:
        """The smallest distance of every kind, and where it is, for q (m, n)."""
        return self.world.world(q, cutoff)

    def describe(self, q: np.ndarray) -> str:
        """What the configuration q (n,) is too close to (or outside of), in words."""
        q = np.asarray(q, dtype=float)
        names = [o.name for o in self.world.obstacles]
        parts = []
        what = self.world.world(q[None]).describe(0, self.margins, names)
        if what != "nothing":
            parts.append(what)
        excess = range_excess(q, self.robot.qlim)
        j = int(np.argmax(excess))
        if excess[j] > JOINT_RANGE_TOL:
            parts.append(f"{self.robot.joint_names[j]} {excess[j]:.3g} rad outside its range")
        return "; ".join(parts) or "nothing"

    # --- trajectories ---------------------------------------------------------------------

    def dense(self, traj, times: np.ndarray | None = None, dt: float = DENSE_DT,
              ee_step: float = DENSE_EE_STEP) -> DenseCheck:  # fmt: skip
        """Sample every dt, subdivide where the end effector moves more than ee_step, and find
        the smallest distance of every kind over the samples of each segment between the
        sorted ``times`` [s] (None: the whole trajectory is one segment)."""
        t, q, ee = self._samples(traj, dt, ee_step)
        if times is None or len(times) < 2:
            segment, K = np.zeros(len(t), dtype=np.int64), 1
        else:
            segment, K = segment_index(np.asarray(times, dtype=float), t), len(times) - 1
        best, _, measured, _ = self.world.minima(q, segment, K)
        return DenseCheck(t, q, ee, segment, best[:, 0].copy(), best[:, 1].copy(),
                          best[:, 2].copy(), self.range_violation(q), self.margins,
                          measured)  # fmt: skip

    def free(self, traj) -> FreeCheck:
        """Whether a trajectory is free on :meth:`dense`'s samples, from the slack alone (its
        exact minimum, with the sample that holds it): a search's test of a candidate, where
        the per-kind distances are not needed."""
        _, q, _ = self._samples(traj, DENSE_DT, DENSE_EE_STEP, tool=False)
        best, at, _, _ = self.world.minima(q, margins=self.margins)
        k = max(int(at[0, 0]), 0)
        slack = float(best[0, 0])
        free = slack >= 0.0 and float(self.range_violation(q).max()) <= JOINT_RANGE_TOL
        return FreeCheck(free, slack, q[k])

    def _samples(self, traj, dt: float, ee_step: float, tool: bool = True):
        """Samples (t, q, tool positions) of a trajectory every dt, subdivided where the tool
        moves more than ee_step. Without ``tool`` (None for the positions), the tool is placed
        only at the ends of the steps it could move more than ee_step in (its motion bound
        from the joints', :attr:`CollisionModel.tool_lever`): the same samples."""
        samples = traj.sample(dt)
        t, q = samples.t, samples.q
        if tool:
            ee = self.world.tool_positions(q)
            steps = np.linalg.norm(np.diff(ee, axis=0), axis=1)
        else:
            ee = None
            bound = np.abs(np.diff(q, axis=0)) @ self.world.tool_lever
            steps = np.zeros(len(bound))
            far = np.flatnonzero(bound > ee_step * (1.0 - 1e-6))  # the rest cannot split
            if far.size:
                ends = self.world.tool_positions(np.concatenate([q[far], q[far + 1]]))
                steps[far] = np.linalg.norm(ends[far.size :] - ends[: far.size], axis=1)
        splits = np.maximum(np.ceil(steps / ee_step).astype(int), 1)
        split = np.flatnonzero(splits > 1)
        if split.size:
            # Only the inserted times are evaluated (at() is pointwise: the samples kept are
            # the same bits), merged in order: interval i holds t[i] then its splits[i] - 1.
            start = np.concatenate([[0], np.cumsum(splits)])
            kept = np.append(start[:-1], start[-1])  # where t[0..N-1] land
            new = np.ones(start[-1] + 1, dtype=bool)
            new[kept] = False
            t_new = np.concatenate(
                [np.linspace(t[i], t[i + 1], splits[i] + 1)[1:-1] for i in split]
            )
            q_new = traj.at(t_new)[0]
            t_all = np.empty(new.size)
            q_all = np.empty((new.size, q.shape[1]))
            t_all[kept], q_all[kept] = t, q
            t_all[new], q_all[new] = t_new, q_new
            if tool:
                ee_all = np.empty((new.size, 3))
                ee_all[kept], ee_all[new] = ee, self.world.tool_positions(q_new)
                ee = ee_all
            t, q = t_all, q_all
        return t, q, ee
