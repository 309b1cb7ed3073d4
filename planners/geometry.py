"""Shared geometry of the arm (collision capsules) and of obstacles.

The same capsules are used by :mod:`planners.collision` (numpy distances) and by
:mod:`sim.mjcf` (MuJoCo geoms), so the planner and the simulator see one arm.

The capsules (:class:`planners.capsules.LinkCapsule`) are the robot's own when it brings them
(fitted to an imported model's collision geoms, :mod:`planners.capsules`). Otherwise, for a DH
arm, link i (1-based) carries up to two, following its DH offsets: the ``d`` capsule from the
origin of frame i-1 along z_{i-1} by d_i (to the point m_i), and the ``a`` capsule from m_i to
the origin of frame i (along x_i, length a_i); for a chain given otherwise (modified DH,
URDF-style joints), one ``s`` capsule on the line from the origin of frame i-1 (on joint i's
axis) to the origin of frame i, each end pulled back by its radius, so that links meeting at a
joint (a spherical shoulder or wrist) do not overlap. A segment shorter than 1 mm is dropped, so
a link with a = d = 0 (a pure wrist joint) carries no capsule. Radii are ``Robot.link_radii``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planners.capsules import LinkCapsule
from planners.choices import SHAPE_SIZES, SHAPES, SIZE_FORMS
from planners.errors import ScenarioError
from planners.robots import Robot
from planners.tables import quote
from planners.transforms import euler_to_matrix

MIN_SEGMENT = 1e-3  # [m]


def arm_capsules(robot: Robot) -> tuple[LinkCapsule, ...]:
    """The arm's collision capsules, in link order (module docstring)."""
    if robot.capsules is not None:
        return robot.capsules
    caps = []
    origin = (0.0, 0.0, 0.0)
    if robot.dh is None:
        body = robot.body_transforms()
        for i in range(robot.n):
            r = float(robot.link_radii[i])
            end = body[i, :3, 3]
            length = float(np.linalg.norm(end))
            if length - 2 * r < MIN_SEGMENT:
                continue
            u = end / length
            a, b = r * u, end - r * u  # each end pulled back by r (neighbours meet at joints)
            to_x = np.linalg.inv(body[i])
            pa, pb = (tuple(float(x) for x in (to_x @ np.append(p, 1.0))[:3]) for p in (a, b))
            la, lb = tuple(float(x) for x in a), tuple(float(x) for x in b)
            caps.append(LinkCapsule(i + 1, "s", r, la, lb, (i + 1, i + 1), (pa, pb)))
        return tuple(caps)
    for i in range(robot.n):
        a, _, d, off = robot.dh[i]
        r = float(robot.link_radii[i])
        top = (0.0, 0.0, float(d))
        if abs(d) >= MIN_SEGMENT:
            caps.append(LinkCapsule(i + 1, "d", r, origin, top, (i, i), (origin, top)))
        if abs(a) >= MIN_SEGMENT:
            end = (float(a * np.cos(off)), float(a * np.sin(off)), float(d))
            caps.append(LinkCapsule(i + 1, "a", r, top, end, (i, i + 1), (top, origin)))
    return tuple(caps)


# ---------------------------------------------------------------------------------------------
# What collides with what: the one description the planner (planners.collision) and the MJCF
# (sim.mjcf, sim.scene) both use. MuJoCo collides two geoms when
# (contype_a & conaffinity_b) or (contype_b & conaffinity_a), unless their bodies are excluded.

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 7  # robot links touch robot, floor and obstacles
BASE_CONAFFINITY = 5  # link 1 touches robot and obstacles, not the floor it is bolted to
FLOOR_CONTYPE, FLOOR_CONAFFINITY = 2, 0
OBSTACLE_CONTYPE, OBSTACLE_CONAFFINITY = 4, 0
FLOOR_HEIGHT = 0.0  # [m] the floor plane z = FLOOR_HEIGHT of every scene (world frame)


def link_collision_bits(link: int) -> tuple[int, int]:
    """(contype, conaffinity) of link ``link``'s (1-based) collision capsules."""
    return ROBOT_CONTYPE, BASE_CONAFFINITY if link == 1 else ROBOT_CONAFFINITY


def bits_collide(a: tuple[int, int], b: tuple[int, int]) -> bool:
    """MuJoCo's contype/conaffinity test for two geoms' (contype, conaffinity)."""
    return bool((a[0] & b[1]) or (b[0] & a[1]))


def excluded_link_pairs(robot: Robot) -> tuple[tuple[int, int], ...]:
    """Link pairs (1-based, i < j) written as ``<exclude>`` in the MJCF: adjacent links, which
    touch at their joint, and the two links on either side of links that carry no capsule (a
    wrist), which meet at the same frame origin; or the robot's own (an imported model's,
    from MuJoCo's contact filtering)."""
    if robot.excluded_pairs is not None:
        return robot.excluded_pairs
    pairs = [(i, i + 1) for i in range(1, robot.n)]
    with_caps = sorted({c.link for c in arm_capsules(robot)})
    pairs += [(i, j) for i, j in zip(with_caps[:-1], with_caps[1:], strict=True) if j > i + 1]
    return tuple(pairs)


def self_collision_pairs(robot: Robot) -> np.ndarray:
    """Indices (P, 2) into :func:`arm_capsules` of the capsule pairs MuJoCo collides (different
    links, bits that collide, links not excluded)."""
    caps = arm_capsules(robot)
    excluded = set(excluded_link_pairs(robot))
    pairs = [
        (i, j)
        for i in range(len(caps))
        for j in range(i + 1, len(caps))
        if caps[i].link != caps[j].link
        and (min(caps[i].link, caps[j].link), max(caps[i].link, caps[j].link)) not in excluded
        and bits_collide(link_collision_bits(caps[i].link), link_collision_bits(caps[j].link))
    ]
    return np.array(pairs, dtype=int).reshape(-1, 2)


def floor_capsules(robot: Robot) -> np.ndarray:
    """Indices (F,) into :func:`arm_capsules` of the capsules that collide with the floor."""
    floor = (FLOOR_CONTYPE, FLOOR_CONAFFINITY)
    caps = arm_capsules(robot)
    return np.array(
        [k for k, c in enumerate(caps) if bits_collide(link_collision_bits(c.link), floor)],
        dtype=int,
    )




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
        euler: the scenario's ``euler`` [rad] that gave ``rotation``, or None.
    """

    shape: str
    position: np.ndarray
    size: np.ndarray
    rotation: np.ndarray
    name: str = "obstacle"
    euler: np.ndarray | None = None  # as given [rad] (None: not turned); rotation is its matrix

    @property
    def extent(self) -> float:
        """[m] the radius of a sphere about ``position`` that holds the whole obstacle (its
        corners, a capsule's caps, a cylinder's rims), a hair large for the rounding."""
        s = self.size
        r = {"sphere": s[0], "capsule": s[0] + s[-1], "box": np.linalg.norm(s),
             "cylinder": math.hypot(s[0], s[-1])}[self.shape]  # fmt: skip
        return float(r) * (1.0 + 1e-12)

    @staticmethod
    def make(shape: str, position, size, euler=None, name: str = "obstacle") -> Obstacle:
        """Validated constructor (:func:`obstacle_problem`); ``euler`` [rad] follows MuJoCo's
        default eulerseq="xyz"."""
        problem = obstacle_problem(shape, position, size, euler)
        if problem is not None:
            raise ScenarioError(f"{problem[0]}: {problem[1]}")
        size = np.asarray(size, dtype=float).reshape(-1)
        position = np.asarray(position, dtype=float).reshape(-1)
        R = np.eye(3) if euler is None else euler_to_matrix(euler)
        euler = None if euler is None else np.asarray(euler, dtype=float).reshape(-1)
        return Obstacle(shape, position, size, R, name, euler)


def obstacle_problem(shape: str, position, size, euler=None) -> tuple[str, str] | None:
    """What is wrong with an obstacle, as (field, message), or None: the one rule for obstacles
    (the scenario reader reports it under the obstacle's key)."""
    if not isinstance(shape, str) or shape not in SHAPE_SIZES:
        return "shape", f"expected one of {list(SHAPES)}, got {quote(shape)}"
    size = np.asarray(size, dtype=float).reshape(-1)
    if size.size != SHAPE_SIZES[shape]:
        k = SHAPE_SIZES[shape]
        return "size", f"a {shape} takes {k} value{'s' * (k > 1)} {SIZE_FORMS[shape]}, got {size.size}"
    if not np.all(np.isfinite(size)):
        return "size", f"every value must be finite, got {size.tolist()}"
    if np.any(size <= 0):
        return "size", f"every value must be > 0, got {size.tolist()}"
    position = np.asarray(position, dtype=float).reshape(-1)
    if position.size != 3 or not np.all(np.isfinite(position)):
        return "position", f"expected 3 finite numbers, got {position.tolist()}"
    if euler is not None and shape == "sphere":
        return "euler", "a sphere takes no orientation"
    return None
