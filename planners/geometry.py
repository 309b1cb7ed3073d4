"""Shared geometry of the arm (collision capsules) and of obstacles.

The same capsules are used by :mod:`planners.collision` (numpy distances) and by
:mod:`sim.mjcf` (MuJoCo geoms), so the planner and the simulator see one arm.

Link i (1-based) carries up to two capsules, following its DH offsets: the ``d`` capsule from
the origin of frame i-1 along z_{i-1} by d_i (to the point m_i), and the ``a`` capsule from m_i
to the origin of frame i (along x_i, length a_i). A segment shorter than 1 mm is dropped, so a
link with a = d = 0 (a pure wrist joint) carries no capsule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.errors import ScenarioError
from planners.robots import Robot
from planners.transforms import euler_to_matrix

MIN_SEGMENT = 1e-3  # [m]


@dataclass(frozen=True)
class LinkCapsule:
    """One collision capsule of the arm.

    Attributes:
        link: 1-based link (body) index.
        kind: ``"d"`` (along z_{i-1}) or ``"a"`` (along x_i).
        radius: [m].
        local_from, local_to: (3,) endpoints [m] in link i's body frame (frame i-1 turned by q_i
            about its z axis), as written in the MJCF.
    """

    link: int
    kind: str
    radius: float
    local_from: tuple[float, float, float]
    local_to: tuple[float, float, float]

    @property
    def name(self) -> str:
        return f"link{self.link}_{self.kind}"


def arm_capsules(robot: Robot) -> tuple[LinkCapsule, ...]:
    """The arm's collision capsules, in link order."""
    caps = []
    for i in range(robot.n):
        a, _, d, off = robot.dh[i]
        r = float(robot.link_radii[i])
        top = (0.0, 0.0, float(d))
        if abs(d) >= MIN_SEGMENT:
            caps.append(LinkCapsule(i + 1, "d", r, (0.0, 0.0, 0.0), top))
        if abs(a) >= MIN_SEGMENT:
            end = (float(a * np.cos(off)), float(a * np.sin(off)), float(d))
            caps.append(LinkCapsule(i + 1, "a", r, top, end))
    return tuple(caps)


def capsule_segments(robot: Robot, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World endpoints of every capsule from all DH frames.

    Args:
        frames: (m, n + 1, 4, 4) from ``fkine(robot, q, all_frames=True)``.

    Returns:
        p0, p1: (m, C, 3) capsule endpoints [m]; radii: (C,) [m].
    """
    caps = arm_capsules(robot)
    o = frames[..., :3, 3]  # origins of frames 0..n
    z = frames[..., :3, 2]
    idx = np.array([c.link for c in caps])
    d = robot.d[idx - 1]
    mid = o[:, idx - 1] + d[None, :, None] * z[:, idx - 1]
    is_d = np.array([c.kind == "d" for c in caps])
    p0 = np.where(is_d[None, :, None], o[:, idx - 1], mid)
    p1 = np.where(is_d[None, :, None], mid, o[:, idx])
    return p0, p1, np.array([c.radius for c in caps])


SHAPES = {"sphere": 1, "box": 3, "capsule": 2, "cylinder": 2}


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A static obstacle with MuJoCo geom semantics.

    Attributes:
        shape: ``sphere`` (size [r]), ``box`` (size [hx, hy, hz]), ``capsule`` or ``cylinder``
            (size [r, half_length], axis along the local z).
        position: (3,) world position of the centre [m].
        size: as above [m].
        rotation: (3, 3) world_R_obstacle.
        name: MJCF geom name (``obstacle_<k>``).
    """

    shape: str
    position: np.ndarray
    size: np.ndarray
    rotation: np.ndarray
    name: str = "obstacle"

    @staticmethod
    def make(shape: str, position, size, euler=None, name: str = "obstacle") -> Obstacle:
        """Validated constructor; ``euler`` [rad] follows MuJoCo's default eulerseq="xyz"."""
        if shape not in SHAPES:
            raise ScenarioError(f"shape: {shape!r} is not one of {sorted(SHAPES)}")
        size = np.asarray(size, dtype=float).reshape(-1)
        if size.size != SHAPES[shape]:
            raise ScenarioError(f"size: a {shape} takes {SHAPES[shape]} values, got {size.size}")
        if not np.all(np.isfinite(size)) or np.any(size <= 0):
            raise ScenarioError(f"size: every value must be finite and > 0, got {size.tolist()}")
        position = np.asarray(position, dtype=float).reshape(-1)
        if position.size != 3 or not np.all(np.isfinite(position)):
            raise ScenarioError(f"position: expected 3 finite numbers, got {position.tolist()}")
        R = np.eye(3) if euler is None else euler_to_matrix(euler)
        return Obstacle(shape, position, size, R, name)
