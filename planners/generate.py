"""Random scenario suites: scenes nobody tuned, for tests, benchmarks and sweeps.

Distributions (every draw from one ``numpy.random.Generator`` seeded by ``seed``; the same seed
gives the same scenarios, bit for bit):

* **Waypoints**: a configuration q uniform in the joint range (narrowed by twice the planner's
  default joint margin), kept if its tool lies in the
  height band ``z_range`` [m], at least ``min_radius`` [m] from the base's vertical axis, and q
  keeps the floor and self margins (plus ``MARGIN_SLACK``); consecutive tool positions are at
  least ``min_step`` [m] apart. The waypoint is that tool position (orientation free), or with
  ``orientation = "pose"`` the whole tool pose as roll-pitch-yaw. Each waypoint therefore has an
  IK solution inside the joint limits that keeps the margins for the whole arm.
* **Obstacles**: ``obstacles`` of them, each on a different segment where possible, centred on
  the path the shortest path takes (the tool's straight line in ``cartesian`` mode, the tool's
  path along the straight joint line in ``joint`` mode) at a fraction uniform in [0.35, 0.65],
  so the shortest path runs into it. Shape uniform over ``shapes``; sizes uniform: sphere
  r in [0.03, 0.06]; box half extents in [0.02, 0.05]; capsule and cylinder r in [0.02, 0.04],
  half length in [0.04, 0.09] [m]; orientation uniform Euler angles. An obstacle is kept only if
  every waypoint configuration clears it by the clearance plus ``MARGIN_SLACK``, so an avoiding
  path's end points are free (whether a free detour exists is for the planner to find); a scene
  whose obstacles cannot all be placed so (50 tries each) is drawn again from the start.
* **Modes**: interpolation uniform over ``interpolations``, via uniform over ``vias``; or, with
  ``modes``, one (interpolation, via) pair uniform over those pairs.

**Families** (``family``), the kinds of scene users meet; the above is ``path``:

* ``path``: ``obstacles`` on the segments, as above.
* ``clutter``: 4-8 obstacles of mixed shapes (uniform count, the sizes above), each centred on a
  random segment at a fraction uniform in [0.2, 0.8], moved off the line by a vector
  perpendicular to it of length uniform in [0, 0.12] m: on and beside the path.
* ``wall``: ``obstacles`` (at least 1) thin plates standing across segments: boxes of half
  thickness [0.005, 0.01] m and half width and height [0.06, 0.14] m, their thin axis along the
  segment's tool chord (tilted by up to 0.3 rad), centred at a fraction in [0.35, 0.65].
* ``shelf``: a shelf the arm reaches into, or a bin (each half the scenes): a cubby of five
  boards (bottom, top, two sides and a back, 8-12 mm thick) around a middle waypoint, open
  towards the base's vertical axis, inner half width [0.12, 0.18] m, [0.08, 0.12] m below and
  [0.10, 0.16] m above the waypoint, the back [0.06, 0.12] m behind it; or a bin: a floor and
  four walls around a waypoint drawn [0.06, 0.2] m above the floor, inner half extents
  [0.12, 0.18] m, its rim [0.04, 0.1] m above the waypoint. The other waypoints stay outside.
* ``pose``: every waypoint a full pose (roll-pitch-yaw) from a random joint vector, and the
  ``path`` family's obstacles.
* ``low``: waypoints 0.05-0.12 m above the floor (``z_range`` is ignored), and a box standing
  on the floor between consecutive waypoints (half extents x, y in [0.03, 0.06] m, height
  [0.06, 0.16] m, turned about z) on ``obstacles`` segments (at least 2, at most all).

Every family keeps each obstacle only where every waypoint configuration clears it by the
clearance plus ``MARGIN_SLACK``; whether a free path exists between them is for the planners
to find.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from planners.choices import FAMILIES, INTERPOLATIONS, SHAPES, VIAS, PlannerSettings
from planners.collision import CollisionModel, Margins
from planners.errors import ScenarioError
from planners.geometry import Obstacle
from planners.kinematics import fkine
from planners.robot_files import load_robot
from planners.robots import Robot
from planners.toml_io import to_toml
from planners.transforms import matrix_to_rpy

MARGIN_SLACK = 0.01  # [m] extra the generator keeps beyond every margin at the waypoints
JOINT_MARGIN = PlannerSettings().joint_margin  # [rad]
LOW_BAND = (0.05, 0.12)  # [m] the low family's waypoint heights


@dataclass(frozen=True)
class SuiteOptions:
    """What :func:`generate_suite` draws from (see the module docstring)."""

    robot: str = "vx300"
    waypoints: int = 5
    obstacles: int = 1
    shapes: tuple[str, ...] = SHAPES
    interpolations: tuple[str, ...] = INTERPOLATIONS
    vias: tuple[str, ...] = VIAS
    orientation: str = "free"  # or "pose"
    z_range: tuple[float, float] = (0.06, 0.6)  # [m]
    family: str = "path"  # FAMILIES
    modes: tuple[tuple[str, str], ...] | None = None  # (interpolation, via) pairs, or None
    min_radius: float = 0.15  # [m]
    min_step: float = 0.15  # [m]
    clearance: float = PlannerSettings.clearance
    floor_margin: float = PlannerSettings.floor_margin
    self_margin: float = PlannerSettings.self_margin
    particles: int = 40
    iterations: int = 150

    def validate(self) -> None:
        if self.family not in FAMILIES:
            raise ScenarioError(f"family: expected one of {list(FAMILIES)}, got {self.family!r}")
        for mode in self.modes or ():
            if len(mode) != 2 or mode[0] not in INTERPOLATIONS or mode[1] not in VIAS:
                raise ScenarioError(f"modes: expected (cartesian|joint, stop|continuous), got {mode}")
        bad = sorted(set(self.shapes) - set(SHAPES))
        if bad or not self.shapes:
            raise ScenarioError(f"shapes: {bad or 'none'} not among {sorted(SHAPES)}")
        if not set(self.interpolations) <= set(INTERPOLATIONS) or not self.interpolations:
            raise ScenarioError(
                f"interpolations: expected cartesian/joint, got {self.interpolations}"
            )
        if not set(self.vias) <= set(VIAS) or not self.vias:
            raise ScenarioError(f"vias: expected stop/continuous, got {self.vias}")
        if self.orientation not in ("free", "pose"):
            raise ScenarioError(f"orientation: expected 'free' or 'pose', got {self.orientation!r}")
        if self.waypoints < 2 or self.obstacles < 0:
            raise ScenarioError("waypoints must be >= 2 and obstacles >= 0")
        if not self.z_range[0] < self.z_range[1]:
            raise ScenarioError(f"z_range: expected lo < hi, got {self.z_range}")


def _sample_obstacle(rng: np.random.Generator, shape: str, centre: np.ndarray, name: str):
    if shape == "sphere":
        size = [rng.uniform(0.03, 0.06)]
    elif shape == "box":
        size = rng.uniform(0.02, 0.05, 3).tolist()
    else:
        size = [rng.uniform(0.02, 0.04), rng.uniform(0.04, 0.09)]
    euler = None if shape == "sphere" else rng.uniform(-np.pi, np.pi, 3)
    return Obstacle.make(shape, centre, size, euler, name=name)


def _waypoint_configs(robot: Robot, o: SuiteOptions, rng, collision, margins,
                      z_range=None) -> np.ndarray:  # fmt: skip
    # Inside the range the planner plans in (narrowed by its default joint margin), with room.
    lo, hi = robot.qlim[:, 0] + 2 * JOINT_MARGIN, robot.qlim[:, 1] - 2 * JOINT_MARGIN
    base = robot.base[:3, 3]
    z_lo, z_hi = o.z_range if z_range is None else z_range
    chosen: list[np.ndarray] = []
    for _ in range(200):  # batches of candidates; a feasible draw is common
        q = lo + rng.random((256, robot.n)) * (hi - lo)
        p = fkine(robot, q)[:, :3, 3]
        ok = (p[:, 2] >= z_lo) & (p[:, 2] <= z_hi)
        ok &= np.linalg.norm(p[:, :2] - base[:2], axis=1) >= o.min_radius
        ok &= collision.slack(q, margins) >= MARGIN_SLACK
        for k in np.flatnonzero(ok):
            if chosen and np.linalg.norm(p[k] - fkine(robot, chosen[-1])[:3, 3]) < o.min_step:
                continue
            chosen.append(q[k])
            if len(chosen) == o.waypoints:
                return np.stack(chosen)
    raise ScenarioError(f"could not sample {o.waypoints} feasible waypoints for {robot.name}")


def _segment_point(robot, Q, T, interpolation, k: int, u: float) -> np.ndarray:
    """The point at fraction u of segment k on the path the shortest path takes: the tool's
    straight line (cartesian), or the tool along the straight joint line (joint)."""
    if interpolation == "cartesian":
        return T[k, :3, 3] + u * (T[k + 1, :3, 3] - T[k, :3, 3])
    return fkine(robot, Q[k] + u * (Q[k + 1] - Q[k]))[:3, 3]


def _frame_from_axis(axis: np.ndarray, rng) -> np.ndarray:
    """A rotation (3, 3) whose x axis is ``axis`` (unit), turned about it at random."""
    x = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    a = rng.uniform(-np.pi, np.pi)
    y, z = math.cos(a) * y + math.sin(a) * z, -math.sin(a) * y + math.cos(a) * z
    return np.stack([x, y, z], axis=1)


def _box(name: str, centre, half, R=None) -> Obstacle:
    euler = None if R is None else _matrix_to_euler_xyz(R)
    return Obstacle.make("box", centre, half, euler if euler is not None else [0.0, 0.0, 0.0], name)


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _path_obstacles(robot, o, rng, Q, T, interpolation, clear, count):
    """``count`` obstacles on the segments (the ``path`` family), or None if one of them could
    not be placed (the others are still drawn: the random stream is the same as it always
    was, so a seed gives the scenes it gave before families existed)."""
    K = len(Q) - 1
    segments = rng.permutation(K)
    obstacles: list[Obstacle] = []
    for k_ob in range(count):
        for _ in range(50):
            k = int(segments[k_ob % K])
            centre = _segment_point(robot, Q, T, interpolation, k, rng.uniform(0.35, 0.65))
            shape = str(rng.choice(o.shapes))
            ob = _sample_obstacle(rng, shape, centre, f"obstacle_{len(obstacles)}")
            if clear(ob):
                obstacles.append(ob)
                break
    return obstacles if len(obstacles) == count else None


def _clutter_obstacles(robot, o, rng, Q, T, interpolation, clear):
    count = int(rng.integers(4, 9))
    obstacles: list[Obstacle] = []
    for _ in range(count):
        for _ in range(50):
            k = int(rng.integers(len(Q) - 1))
            centre = _segment_point(robot, Q, T, interpolation, k, rng.uniform(0.2, 0.8))
            chord = T[k + 1, :3, 3] - T[k, :3, 3]
            side = np.cross(chord, rng.normal(size=3))
            side /= max(np.linalg.norm(side), 1e-12)
            centre = centre + side * rng.uniform(0.0, 0.12)
            ob = _sample_obstacle(rng, str(rng.choice(o.shapes)), centre,
                                  f"obstacle_{len(obstacles)}")  # fmt: skip
            if clear(ob):
                obstacles.append(ob)
                break
        else:
            return None
    return obstacles


def _wall_obstacles(robot, o, rng, Q, T, interpolation, clear):
    K = len(Q) - 1
    segments = rng.permutation(K)
    obstacles: list[Obstacle] = []
    for k_ob in range(max(1, o.obstacles)):
        for _ in range(50):
            k = int(segments[k_ob % K])
            centre = _segment_point(robot, Q, T, interpolation, k, rng.uniform(0.35, 0.65))
            normal = T[k + 1, :3, 3] - T[k, :3, 3] + rng.normal(0.0, 0.3, 3) * np.linalg.norm(
                T[k + 1, :3, 3] - T[k, :3, 3]
            ) * 0.3
            half = [rng.uniform(0.005, 0.01), rng.uniform(0.06, 0.14), rng.uniform(0.06, 0.14)]
            ob = _box(f"obstacle_{len(obstacles)}", centre, half, _frame_from_axis(normal, rng))
            if clear(ob):
                obstacles.append(ob)
                break
        else:
            return None
    return obstacles


def _shelf_boards(robot, rng, p: np.ndarray) -> list[Obstacle]:
    """A cubby of five boards around the point p, open towards the base's vertical axis."""
    base = robot.base[:3, 3]
    out = base[:2] - p[:2]
    yaw = math.atan2(out[1], out[0])  # the cubby's x axis points out of its opening
    R = _rz(yaw)
    t = rng.uniform(0.004, 0.006)  # half thickness
    w = rng.uniform(0.12, 0.18)  # inner half width
    below, above = rng.uniform(0.08, 0.12), rng.uniform(0.10, 0.16)
    back = rng.uniform(0.06, 0.12)  # the back wall behind p
    front = rng.uniform(0.02, 0.06)  # the boards reach this far in front of p
    depth = 0.5 * (back + front)  # half depth
    mid = p + R @ np.array([0.5 * (front - back), 0.0, 0.0])
    height = 0.5 * (below + above)
    z_mid = p[2] + 0.5 * (above - below)
    boards = [
        (mid + [0, 0, -(below + t)], [depth, w + 2 * t, t]),  # bottom
        (mid + [0, 0, above + t], [depth, w + 2 * t, t]),  # top
        (mid + R @ [0, w + t, 0] + [0, 0, z_mid - p[2]], [depth, t, height]),  # side
        (mid + R @ [0, -(w + t), 0] + [0, 0, z_mid - p[2]], [depth, t, height]),  # side
        (p + R @ [-(back + t), 0, 0] + [0, 0, z_mid - p[2]], [t, w + 2 * t, height + 2 * t]),
    ]
    return [_box("", c, h, R) for c, h in boards]


def _bin_boards(robot, rng, p: np.ndarray) -> list[Obstacle]:
    """A bin around the point p: a floor on the ground and four walls up to above p."""
    R = _rz(rng.uniform(-np.pi, np.pi))
    t = rng.uniform(0.004, 0.006)
    hx, hy = rng.uniform(0.12, 0.18), rng.uniform(0.12, 0.18)
    rim = p[2] + rng.uniform(0.04, 0.1)
    c = np.array([p[0], p[1], 0.0]) + R @ rng.uniform(-0.04, 0.04, 3) * [1, 1, 0]
    wall_h = 0.5 * rim
    boards = [
        (c + [0, 0, t], [hx + 2 * t, hy + 2 * t, t]),  # the bin's floor, on the ground
        (c + R @ [hx + t, 0, 0] + [0, 0, wall_h], [t, hy + 2 * t, wall_h]),
        (c + R @ [-(hx + t), 0, 0] + [0, 0, wall_h], [t, hy + 2 * t, wall_h]),
        (c + R @ [0, hy + t, 0] + [0, 0, wall_h], [hx, t, wall_h]),
        (c + R @ [0, -(hy + t), 0] + [0, 0, wall_h], [hx, t, wall_h]),
    ]
    return [_box("", cc, h, R) for cc, h in boards]


def _low_obstacles(robot, o, rng, Q, T, interpolation, clear):
    K = len(Q) - 1
    segments = rng.permutation(K)
    obstacles: list[Obstacle] = []
    for k_ob in range(min(K, max(2, o.obstacles))):
        for _ in range(50):
            k = int(segments[k_ob])
            centre = _segment_point(robot, Q, T, interpolation, k, rng.uniform(0.35, 0.65))
            half = [rng.uniform(0.03, 0.06), rng.uniform(0.03, 0.06), rng.uniform(0.03, 0.08)]
            centre = np.array([centre[0], centre[1], half[2]])  # standing on the floor
            ob = _box(f"obstacle_{len(obstacles)}", centre, half, _rz(rng.uniform(-np.pi, np.pi)))
            if clear(ob):
                obstacles.append(ob)
                break
        else:
            return None
    return obstacles


def _named(obstacles: list[Obstacle]) -> list[Obstacle]:
    return [Obstacle(ob.shape, ob.position, ob.size, ob.rotation, f"obstacle_{k}")
            for k, ob in enumerate(obstacles)]  # fmt: skip


def _modes(o: SuiteOptions, rng) -> tuple[str, str]:
    if o.modes:
        interpolation, via = o.modes[int(rng.integers(len(o.modes)))]
        return interpolation, via
    return str(rng.choice(o.interpolations)), str(rng.choice(o.vias))


def generate_scenario(options: SuiteOptions, rng: np.random.Generator, name: str) -> dict:
    """One random scenario as a TOML-ready table (see the module docstring)."""
    o = options
    robot = load_robot(o.robot)
    margins = Margins(o.clearance, o.floor_margin, o.self_margin)
    free = CollisionModel.make(robot, ())
    z_range = LOW_BAND if o.family == "low" else None
    for _ in range(100):  # a scene whose obstacles cannot all be placed is drawn again
        Q = _waypoint_configs(robot, o, rng, free, margins, z_range)
        interpolation, via = _modes(o, rng)
        T = fkine(robot, Q)

        def clear(*obs: Obstacle, Q=Q) -> bool:
            world = CollisionModel.make(robot, obs).world(Q)
            return bool(np.all(world.obstacle >= o.clearance + MARGIN_SLACK))

        if o.family in ("path", "pose"):
            obstacles = _path_obstacles(robot, o, rng, Q, T, interpolation, clear, o.obstacles)
        elif o.family == "clutter":
            obstacles = _clutter_obstacles(robot, o, rng, Q, T, interpolation, clear)
        elif o.family == "wall":
            obstacles = _wall_obstacles(robot, o, rng, Q, T, interpolation, clear)
        elif o.family == "low":
            obstacles = _low_obstacles(robot, o, rng, Q, T, interpolation, clear)
        else:  # shelf or bin around a middle waypoint (drawn again for a bin: low enough)
            k = int(rng.integers(1, len(Q) - 1)) if len(Q) > 2 else 1
            if rng.random() < 0.5:
                obstacles = _shelf_boards(robot, rng, T[k, :3, 3])
            else:
                lower = CollisionModel.make(robot, ())
                q_bin = _waypoint_configs(robot, replace(o, waypoints=1), rng, lower, margins,
                                          (0.06, 0.2))[0]  # fmt: skip
                Q = np.concatenate([Q[:k], q_bin[None], Q[k + 1 :]])
                T = fkine(robot, Q)
                obstacles = _bin_boards(robot, rng, T[k, :3, 3])
            if not clear(*obstacles, Q=Q):
                obstacles = None
        if obstacles is not None:
            obstacles = _named(obstacles)
            break
    else:
        raise ScenarioError(f"could not place the {o.family} family's obstacles clear of the waypoints")
    waypoints = []
    for Tk in T:
        wp = {"position": [float(x) for x in Tk[:3, 3]]}
        if o.orientation == "pose" or o.family == "pose":
            wp["rpy"] = [float(x) for x in matrix_to_rpy(Tk[:3, :3])]
        waypoints.append(wp)
    return {
        "name": name,
        "description": f"generated: {robot.name}, {o.family} family, {len(obstacles)} obstacle(s), "
        f"{interpolation}/{via}",
        "robot": o.robot,
        "interpolation": interpolation,
        "via": via,
        "order": "given",
        "waypoints": waypoints,
        "obstacles": [
            {
                "shape": ob.shape,
                "position": [float(x) for x in ob.position],
                "size": [float(x) for x in ob.size],
                **(
                    {}
                    if ob.shape == "sphere"
                    else {"euler": [float(x) for x in _matrix_to_euler_xyz(ob.rotation)]}
                ),
            }
            for ob in obstacles
        ],
        "planner": {
            "clearance": o.clearance,
            "floor_margin": o.floor_margin,
            "self_margin": o.self_margin,
            "seed": 0,
            "particles": o.particles,
            "iterations": o.iterations,
        },
    }


def _matrix_to_euler_xyz(R: np.ndarray) -> np.ndarray:
    """MuJoCo's default eulerseq 'xyz' (intrinsic x, then y, then z): R = Rx(a) Ry(b) Rz(c)."""
    b = np.arcsin(np.clip(R[0, 2], -1.0, 1.0))
    if abs(R[0, 2]) < 1.0 - 1e-12:
        a = np.arctan2(-R[1, 2], R[2, 2])
        c = np.arctan2(-R[0, 1], R[0, 0])
    else:  # gimbal lock: c = 0
        a = np.arctan2(R[2, 1], R[1, 1])
        c = 0.0
    return np.array([a, b, c])


def generate_suite(options: SuiteOptions, count: int, seed: int = 0) -> list[dict]:
    """``count`` random scenarios (TOML-ready tables) named ``<robot name>_<seed>_<index>``."""
    options.validate()
    rng = np.random.default_rng([int(seed), 7919])
    name = load_robot(options.robot).name  # a robot file's own name, not its path
    return [generate_scenario(options, rng, f"{name}_{seed}_{i:04d}") for i in range(count)]


def write_suite(tables: list[dict], out: Path) -> list[Path]:
    """Write each table to ``out/<name>.toml`` -> the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for table in tables:
        path = out / f"{table['name']}.toml"
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(to_toml(table))
        tmp.replace(path)
        paths.append(path)
    return paths
