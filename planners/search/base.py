"""The via-point search's protocol and registry (:mod:`planners.search`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from planners.errors import PlanningError
from planners.trajectory import Trajectory, assemble, joint_trajectory
from planners.validity import DENSE_DT, Validity

if TYPE_CHECKING:
    from planners.scenario import Scenario

SEARCH_MARGIN = 0.005  # [m] extra clearance the searches aim for (their checks are coarser)


@dataclass(eq=False)
class SegmentSearch:
    """One blocked segment: segment ``k`` (0-based) from ``q_a`` to ``q_b`` (n,) [rad] of
    ``scenario`` (its robot's range narrowed by the joint margin), in the world of
    ``validity`` (exact) and ``coarse`` (fewer golden-section iterations, for fitness
    functions). :meth:`timed` turns nodes into the trajectory the avoiding path would take
    and says whether it is free; the best slack seen is kept for the failure message."""

    scenario: Scenario
    validity: Validity
    coarse: Validity
    q_a: np.ndarray
    q_b: np.ndarray
    k: int
    best: dict = field(default_factory=lambda: {"slack": -np.inf, "what": "nowhere near free"})

    @property
    def robot(self):
        return self.scenario.robot

    def straight_line(self) -> np.ndarray:
        """The straight joint line's nodes (3, n): q_a, its midpoint (the via point a detour's
        timing needs) and q_b."""
        return np.stack([self.q_a, 0.5 * (self.q_a + self.q_b), self.q_b])

    def timed(self, nodes: np.ndarray) -> Trajectory | None:
        """The trajectory through nodes (V + 2, n), continuous vias first if the scenario asks
        for them, then stops: the first one free (every margin at every dense sample, inside
        the range), or None."""
        sc = self.scenario
        for via in dict.fromkeys((sc.via, "stop")):
            traj = joint_trajectory(nodes, sc.robot.limits, via=via, dt=DENSE_DT,
                                    joint_limits=sc.robot.qlim, timing=sc.timing)  # fmt: skip
            check = self.validity.free(traj)
            if check.min_slack > self.best["slack"]:
                self.best.update(slack=check.min_slack, what=self.validity.describe(check.worst))
            if check.free:
                if via != sc.via:
                    note = (
                        f"segment {self.k + 1}: with continuous via velocities the detour was "
                        "not free; its via points are stops"
                    )
                    first = replace(traj.segments[0], note=note)
                    traj = assemble((first, *traj.segments[1:]), traj.nodes, DENSE_DT, "joint",
                                    via)  # fmt: skip
                return traj
        return None

    def failure(self, how: str) -> PlanningError:
        """The error for a segment no method made free (``how``: what was tried)."""
        k = self.k
        return PlanningError(
            f"{self.scenario.source}: no collision-free path for segment {k + 1} (waypoint "
            f"{k + 1} -> {k + 2}) {how}: the best one found has {self.best['what']}",
            segment=k,
            endpoints=np.stack([self.q_a, self.q_b]),
        )


class Method(Protocol):
    """A via-point search (module docstring)."""

    name: str

    def available(self) -> str | None:
        """None, or why this method cannot run here (a missing package)."""

    def search(self, problem: SegmentSearch) -> tuple[Trajectory, np.ndarray]:
        """A free trajectory for the segment and its via points (V, n); raises
        ``problem.failure(...)`` when it finds none."""


METHODS: dict[str, Method] = {}


def register(cls):
    """Class decorator: add a method to :data:`METHODS` under its ``name`` (a name taken
    already is an error: a method replaced by accident would plan silently otherwise)."""
    if cls.name in METHODS and type(METHODS[cls.name]) is not cls:
        raise ValueError(f"planner method {cls.name!r} is registered already")
    METHODS[cls.name] = cls()
    return cls


def method_names() -> list[str]:
    """The registered methods' names, sorted (what ``planner.method`` accepts)."""
    return sorted(METHODS)


def method(name: str) -> Method:
    """The registered method ``name``."""
    try:
        return METHODS[name]
    except KeyError:
        raise PlanningError(
            f"unknown planner method {name!r}; available: {method_names()}"
        ) from None

