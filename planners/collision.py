"""Whole-arm signed distances in the simulator's world, vectorised over configurations.

The arm is the capsules of :func:`planners.geometry.arm_capsules` (the same ones the MJCF uses);
what collides with what (the floor, which link pairs, the obstacles) is
:mod:`planners.geometry`'s one description, which the MJCF is written from too. Distances are
signed: > 0 separated (the gap), < 0 overlapping.

* obstacles: every capsule against every obstacle, (m, C, O);
* floor: every capsule whose bits collide with the floor's, against the plane
  z = FLOOR_HEIGHT: ``min(z_0, z_1) - r - FLOOR_HEIGHT``, exact (MuJoCo's planes are infinite);
* self: every capsule pair MuJoCo collides (not excluded, different links), segment-segment
  distance minus both radii, exact.

Exactness by obstacle shape:

* sphere, capsule: closed form (point-segment, segment-segment), exact;
* box, cylinder: ``min over the capsule's axis of SDF(point) - r``. The signed distance field of
  a convex solid is convex, so its restriction to a segment is a convex function of the segment
  parameter, minimised by golden-section search. With the default 60 iterations the bracket is
  ~1e-12 of the segment: exact for separated shapes up to ~1e-12 m. When shapes overlap this is
  the deepest point of the axis inside the solid, which is how deep the capsule's axis reaches,
  not MuJoCo's penetration depth (a minimum translation); its sign is exact.

A configuration is free when every obstacle distance >= the clearance, every floor distance >=
the floor margin and every self distance >= the self margin (:class:`Margins`); the smallest of
those differences is its ``slack`` (>= 0 free).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np

from planners import levers
from planners.geometry import (
    FLOOR_HEIGHT,
    Obstacle,
    arm_capsules,
    floor_capsules,
    self_collision_pairs,
)
from planners.kernels import as_input
from planners.kernels import chain as kchain
from planners.kernels import distance as kdistance
from planners.kernels import minima as kminima
from planners.kernels import polyline as kpolyline
from planners.kernels import world as kworld
from planners.robots import Robot

# [m] the via-point search's penalties measure the arm's own pairs exactly up to this much, so
# that a free sample certifies its neighbours (kernels.world.reach) without their query:
# 5-15 % of a cluttered plan, the same bits (measured on seed 31's families).
SKIP_CEILING = 0.1


def _rows(*arrays) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Broadcast (..., 3) arrays together -> the leading shape and each as contiguous (N, 3)."""
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in arrays))
    lead = arrays[0].shape[:-1]
    return lead, [np.ascontiguousarray(x.reshape(-1, 3)) for x in arrays]


def point_segment_distance(p, a, b) -> np.ndarray:
    """Distance from points p to segments [a, b] (broadcast over leading axes, last axis 3)."""
    lead, (p, a, b) = _rows(p, a, b)
    return kdistance.point_segment_many(p, a, b).reshape(lead)


def segment_segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision Detection
    5.1.9), broadcast over leading axes; handles parallel and degenerate segments."""
    lead, rows = _rows(p1, q1, p2, q2)
    return kdistance.segment_segment_many(*rows).reshape(lead)


def box_sdf(p: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance of points p (..., 3) in the box frame to a box of half extents (..., 3)."""
    lead, (p, half) = _rows(p, half)
    return kdistance.sdf_many(kdistance.BOX, p, half).reshape(lead)


def cylinder_sdf(p: np.ndarray, radius: np.ndarray, half_length: np.ndarray) -> np.ndarray:
    """Signed distance of points (..., 3) in the cylinder frame (axis z) to a finite cylinder."""
    size = np.stack(np.broadcast_arrays(radius, half_length, 0.0), axis=-1)
    lead, (p, size) = _rows(p, size)
    return kdistance.sdf_many(kdistance.CYLINDER, p, size).reshape(lead)


@dataclass(frozen=True)
class Margins:
    """How far the arm keeps from each kind of thing [m]: ``obstacle`` (the scenario's
    ``planner.clearance``), ``floor`` (``planner.floor_margin``), ``self`` (between link
    capsules that can collide, ``planner.self_margin``)."""

    obstacle: float = 0.02
    floor: float = 0.01
    self: float = 0.01

    def widened(self, extra: float) -> Margins:
        return Margins(self.obstacle + extra, self.floor + extra, self.self + extra)

    def slack(self, obstacle, floor, self_distance) -> np.ndarray:
        """Min over the kinds of distance - margin [m] (>= 0 keeps every margin), elementwise
        over arrays of each kind's smallest distance [m]."""
        return np.minimum(
            np.minimum(obstacle - self.obstacle, floor - self.floor), self_distance - self.self
        )


@dataclass(frozen=True, eq=False)
class WorldDistances:
    """Smallest signed distance per configuration and kind, each (m,) [m] (+inf where there is
    nothing of that kind), and where the smallest is: ``obstacle_index`` (m,) obstacle and
    ``obstacle_link`` (m,) the 1-based link nearest it, ``floor_link`` (m,) link nearest the
    floor, ``self_links`` (m, 2) the link pair."""

    obstacle: np.ndarray
    floor: np.ndarray
    self: np.ndarray
    obstacle_index: np.ndarray
    obstacle_link: np.ndarray
    floor_link: np.ndarray
    self_links: np.ndarray

    def slack(self, margins: Margins) -> np.ndarray:
        """(m,) min over kinds of distance - margin [m]: >= 0 means free."""
        return margins.slack(self.obstacle, self.floor, self.self)

    def describe(self, i: int, margins: Margins, obstacle_names=()) -> str:
        """What configuration i comes too close to, in words (the tightest kind first), e.g.
        ``link4 0.0031 m from obstacle_0 (clearance 0.02 m)``."""
        parts = []
        if self.obstacle[i] < margins.obstacle:
            k = int(self.obstacle_index[i])
            name = obstacle_names[k] if k < len(obstacle_names) else f"obstacle_{k}"
            parts.append(
                (
                    self.obstacle[i] - margins.obstacle,
                    f"link{int(self.obstacle_link[i])} {self.obstacle[i]:.4f} m from {name} "
                    f"(clearance {margins.obstacle} m)",
                )
            )
        if self.floor[i] < margins.floor:
            parts.append(
                (
                    self.floor[i] - margins.floor,
                    f"link{int(self.floor_link[i])} "
                    f"{self.floor[i]:.4f} m above the floor (floor_margin {margins.floor} m)",
                )
            )
        if self.self[i] < margins.self:
            a, b = self.self_links[i]
            parts.append(
                (
                    self.self[i] - margins.self,
                    f"link{int(a)} {self.self[i]:.4f} m from "
                    f"link{int(b)} (self_margin {margins.self} m)",
                )
            )
        return "; ".join(text for _, text in sorted(parts)) or "nothing"


@dataclass(frozen=True, eq=False)
class CollisionModel:
    """The arm's world (obstacles packed by shape, the floor, the self-collision pairs) for
    vectorised distance queries, all from one compiled pass per configuration
    (:func:`planners.kernels.world.query`).

    Use :meth:`world` for the smallest distance of every kind, :meth:`slack` for the free test.

    Attributes:
        floor: whether the floor plane z = FLOOR_HEIGHT is part of the world (scenes have one).
        kernel_world: the :class:`planners.kernels.world.World` the kernels take.
        cap_links: (C,) 1-based link of each capsule.
    """

    robot: Robot
    obstacles: tuple[Obstacle, ...]
    iterations: int = 60
    floor: bool = True
    kernel_world: kworld.World = field(init=False, repr=False)
    cap_links: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        caps = arm_capsules(self.robot)
        object.__setattr__(self, "cap_links", np.array([c.link for c in caps], dtype=np.int64))
        O = len(self.obstacles)
        size = np.zeros((O, 3))
        for k, o in enumerate(self.obstacles):
            size[k, : len(o.size)] = o.size
        floor_caps = floor_capsules(self.robot) if self.floor else np.empty(0, dtype=int)
        world = kworld.World(
            cap_frame=np.array([c.frames for c in caps], dtype=np.int64).reshape(-1, 2),
            cap_point=np.array([c.points for c in caps], dtype=float).reshape(-1, 2, 3),
            radius=np.array([c.radius for c in caps], dtype=float),
            shape=np.array([kdistance.SHAPE_CODES[o.shape] for o in self.obstacles],
                           dtype=np.int64),  # fmt: skip
            position=np.array([o.position for o in self.obstacles], dtype=float).reshape(O, 3),
            rotation=np.array([o.rotation for o in self.obstacles], dtype=float).reshape(O, 3, 3),
            size=size,
            extent=np.array([o.extent for o in self.obstacles], dtype=float),
            iterations=int(self.iterations),
            floor_caps=np.array(floor_caps, dtype=np.int64),
            floor_height=float(FLOOR_HEIGHT),
            pairs=np.array(self_collision_pairs(self.robot), dtype=np.int64).reshape(-1, 2),
        )
        object.__setattr__(self, "kernel_world", world)  # packed once, not per query

    @staticmethod
    def make(
        robot: Robot, obstacles: Sequence[Obstacle], iterations: int = 60, floor: bool = True
    ) -> CollisionModel:
        return CollisionModel(robot, tuple(obstacles), iterations, floor)

    @property
    def self_pairs(self) -> np.ndarray:
        """(P, 2) indices into the capsules of the pairs that can collide."""
        return self.kernel_world.pairs

    def _query(self, q, margins: Margins, cutoff: float | None, slack_only: bool):
        q = as_input(np.atleast_2d(np.asarray(q, dtype=float)))
        return kworld.query(
            self.robot.chain, self.kernel_world, q, _margin_array(margins),
            np.inf if cutoff is None else float(cutoff), bool(slack_only),
        )  # fmt: skip

    def world(self, q: np.ndarray, cutoff: float | None = None) -> WorldDistances:
        """Smallest distance per kind for q (m, n); obstacle distances exact below ``cutoff``
        (one compiled pass, :func:`planners.kernels.world.query`)."""
        obstacle, o_idx, o_cap, floor, f_cap, self_d, pair, _, _ = self._query(
            q, Margins(), cutoff, False
        )
        pairs = self.self_pairs
        self_links = (
            self.cap_links[pairs[pair]]
            if pairs.size
            else np.zeros((obstacle.shape[0], 2), dtype=int)
        )
        none = np.zeros(obstacle.shape[0], dtype=int)  # no obstacle / floor: link 0
        obstacle_link = self.cap_links[o_cap] if self.obstacles else none
        floor_link = self.cap_links[f_cap] if self.kernel_world.floor_caps.size else none
        return WorldDistances(
            obstacle, floor, self_d, o_idx, obstacle_link, floor_link, self_links
        )

    def slack(self, q: np.ndarray, margins: Margins, cutoff: float | None = None) -> np.ndarray:
        """(m,) min over every kind of distance - margin [m] for q (m, n): >= 0 means free
        (equal to ``world(q).slack(margins)``, computed in one compiled pass)."""
        return self.slack_and_tool(q, margins, cutoff)[0]

    def slack_and_tool(
        self, q: np.ndarray, margins: Margins, cutoff: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`slack` (m,) [m] and the tool positions (m, 3) [m] of q (m, n), from one
        forward-kinematics pass in which only the slack is solved exactly (pairs that cannot
        lower it are skipped)."""
        out = self._query(q, margins, cutoff, True)
        return out[7], out[8]

    def minima(
        self,
        q: np.ndarray,
        segment: np.ndarray | None = None,
        segments: int = 1,
        margins: Margins | None = None,
        stride: int = 64,
    ) -> tuple[np.ndarray, np.ndarray, int, int]:
        """Exact per-segment minima of the world query over samples q (m, n) of one motion,
        posing the arm and solving the obstacles only at the samples that could hold a minimum
        (:func:`planners.kernels.minima.trajectory_minima`).

        Args:
            segment: (m,) nondecreasing segment of each sample (None: all in segment 0).
            segments: how many segments there are (K).
            margins: None for the obstacle, floor and self distances; else the slack against
                these margins alone (column 0).
            stride: every stride-th sample is measured first, to bound the minima.

        Returns:
            best (K, 3) [m] and at (K, 3) (the first sample holding each, -1 where a kind has
            nothing), as the kernel returns them; at how many samples the obstacles were
            solved, and at how many the arm was posed (its forward kinematics).
        """
        q = as_input(np.atleast_2d(np.asarray(q, dtype=float)))
        if segment is None:
            segment = np.zeros(len(q), dtype=np.int64)
        segment = as_input(segment, dtype=np.int64)
        # The golden-section search's bracket bounds the query's error below Lipschitz: 2 m of
        # capsule axis at most, times the bracket's fraction.
        tol = 1e-9 + 2.0 * kdistance.GOLDEN ** self.iterations
        slack_only = margins is not None
        return kminima.trajectory_minima(
            self.robot.chain, self.kernel_world, q, segment, int(segments), self.capsule_lever,
            self.floor_lever, self.pair_lever, _margin_array(margins if slack_only else Margins()),
            slack_only, int(stride), tol,
        )  # fmt: skip

    def bounded_violations(
        self,
        q: np.ndarray,
        order: np.ndarray,
        base: np.ndarray,
        bound: np.ndarray,
        weights: tuple[float, float],
        margins: Margins,
        cutoff: float | None = None,
        ceiling: float = SKIP_CEILING,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Violations max(-slack, 0) (L, N) of L paths sampled at q (L, N, n), each path's
        samples taken in ``order`` (N,) only while base + weights[0] mean + weights[1] max of
        its violations so far stays below its bound (L,): -> (violation (L, N), done (L,),
        lower bound (L,), samples measured (L,)); see
        :func:`planners.kernels.world.bounded_violations`. Where a path is done its violations
        are those of :meth:`slack`, bit for bit. A sample whose neighbour's reach (the arm's
        own pairs measured up to ``ceiling`` [m]) covers the motion between them is free
        without being measured."""
        q = as_input(q)
        return kworld.bounded_violations(
            self.robot.chain, self.kernel_world, q, as_input(order, np.int64), as_input(base), as_input(bound),
            float(weights[0]), float(weights[1]), _margin_array(margins),
            np.inf if cutoff is None else float(cutoff), True, self.lever, float(ceiling),
        )  # fmt: skip

    def polyline_fitness(
        self,
        q_a: np.ndarray,
        q_b: np.ndarray,
        X: np.ndarray,
        fractions: np.ndarray,
        time_cost: np.ndarray,
        bound: np.ndarray,
        order: np.ndarray,
        weights: tuple[float, float],
        margins: Margins,
        cutoff: float | None = None,
        ceiling: float = SKIP_CEILING,
    ) -> np.ndarray:
        """The via-point search's fitness (P,) of the joint polylines q_a, X[p] (V via points,
        flattened), q_b [rad], each segment sampled at ``fractions`` (S,): tool path length
        [m] + time_cost (P,) + weights[0] x the mean and weights[1] x the largest violation of
        :meth:`bounded_violations` (its ``order``, ``margins``, ``cutoff`` and ``ceiling``);
        where a stage's lower bound (the chord, the sampled length, the penalty so far)
        reaches a particle's bound (P,), that bound's stage value instead
        (:func:`planners.kernels.polyline.polyline_fitness`)."""
        return kpolyline.polyline_fitness(
            self.robot.chain, self.kernel_world, as_input(q_a), as_input(q_b), as_input(X),
            as_input(fractions), as_input(time_cost), as_input(bound), as_input(order, np.int64),
            float(weights[0]), float(weights[1]), _margin_array(margins),
            np.inf if cutoff is None else float(cutoff), self.lever, float(ceiling),
        )  # fmt: skip

    def capsule_segments(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The capsules' world endpoints p0, p1 (m, C, 3) [m] and radii (C,) [m] for q (m, n),
        by the rule every distance here is measured with (for plots and tests)."""
        q = as_input(np.atleast_2d(np.asarray(q, dtype=float)))
        p0, p1 = kworld.capsule_segments(self.robot.chain, self.kernel_world, q)
        return p0, p1, self.kernel_world.radius.copy()

    @cached_property
    def _levers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.kernel_world
        return levers.chain_levers(self.robot.chain, self.robot.qlim, w.cap_frame, w.cap_point)

    @cached_property
    def capsule_lever(self) -> np.ndarray:
        """(C, n) [m/rad, or m/m for a prismatic joint] per capsule, a bound of how far any of
        its points moves per unit of joint i's motion (certified motion, planners.kernels.rrt):
        the largest :func:`planners.levers.moving` of its two endpoints (a point between them
        moves by no more than the farther end). A capsule fixed in X_0 has a row of zeros."""
        return self._levers[0]

    @cached_property
    def _still_lever(self) -> np.ndarray:
        """(C, n) per capsule, the largest :func:`planners.levers.still` of its endpoints: how
        fast the endpoints joint i does not move would move if they turned about its axis."""
        return self._levers[1]

    @cached_property
    def tool_lever(self) -> np.ndarray:
        """(n,) [m/rad, or m/m for a prismatic joint] a bound of how far the tool point moves
        per unit of joint i's motion: :func:`planners.levers.moving` of the tool's origin, fixed
        in X_n."""
        return self._levers[2]

    @cached_property
    def pair_lever(self) -> np.ndarray:
        """(P, n) per pair of the arm's own capsules that collide (``kernel_world.pairs``), a
        bound of how fast their distance changes with joint i's motion: the smaller of the sum
        of both capsules' :attr:`capsule_lever` (what joint i moves) and the sum of their still
        levers (what it does not move, turned back: :mod:`planners.levers`). A joint that moves
        every endpoint of both moves the pair rigidly: 0; so does one that leaves still only
        points on its axis."""
        pairs = self.kernel_world.pairs.reshape(-1, 2)
        moved = self.capsule_lever[pairs[:, 0]] + self.capsule_lever[pairs[:, 1]]
        kept = self._still_lever[pairs[:, 0]] + self._still_lever[pairs[:, 1]]
        return np.minimum(moved, kept).reshape(len(pairs), self.robot.n)

    @cached_property
    def floor_lever(self) -> np.ndarray:
        """(F, n) per floor capsule (:attr:`floor_caps`), a bound of how fast its floor
        distance (the height of its lower end) changes with joint i's motion: its
        :attr:`capsule_lever`, except joint 1's, whose axis is fixed (the base frame's z axis
        u): turning about it changes a height by at most sqrt(1 - u_z^2) of the motion,
        sliding along it by |u_z| (a vertical first axis: 0 and 1)."""
        lever = self.capsule_lever[self.floor_caps].copy()
        if lever.size:
            u_z = float(self.robot.chain.base[2, 2])
            tilt = abs(u_z) if self.robot.chain.prismatic[0] else math.sqrt(max(0.0, 1.0 - u_z * u_z))
            lever[:, 0] *= min(1.0, tilt + 1e-12)  # the rounding of u_z, on the safe side
        return lever

    @cached_property
    def part_lever(self) -> np.ndarray:
        """(C + F + P, n): :attr:`capsule_lever`, :attr:`floor_lever` and :attr:`pair_lever`
        stacked, the rows of :class:`planners.kernels.world.Parts`."""
        return np.ascontiguousarray(np.vstack([self.capsule_lever, self.floor_lever, self.pair_lever]))

    @cached_property
    def lever(self) -> np.ndarray:
        """(n,) the largest of :attr:`capsule_lever` over the capsules: a bound of how far any
        capsule point moves per unit of joint i's motion."""
        if not len(self.kernel_world.cap_frame):
            return np.zeros(self.robot.n)
        return self.capsule_lever.max(axis=0)

    @property
    def floor_caps(self) -> np.ndarray:
        """(F,) indices of the capsules that collide with the floor."""
        return self.kernel_world.floor_caps

    def tool_positions(self, q: np.ndarray) -> np.ndarray:
        """The tool positions (m, 3) [m] of q (m, n), the same bits as :meth:`slack_and_tool`'s
        (no distances: for a caller that decides from them whether it needs the slack)."""
        q = as_input(np.atleast_2d(np.asarray(q, dtype=float)))
        return kchain.tool_positions(self.robot.chain, q)


def _margin_array(margins: Margins) -> np.ndarray:
    return np.array([margins.obstacle, margins.floor, margins.self], dtype=float)
