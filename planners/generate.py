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
* **Modes**: interpolation uniform over ``interpolations``, via uniform over ``vias``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planners.collision import CollisionModel, Margins
from planners.errors import ScenarioError
from planners.geometry import SHAPES, Obstacle
from planners.kinematics import fkine
from planners.robots import Robot, get_robot
from planners.scenario import PlannerSettings
from planners.transforms import matrix_to_rpy

MARGIN_SLACK = 0.01  # [m] extra the generator keeps beyond every margin at the waypoints
JOINT_MARGIN = PlannerSettings().joint_margin  # [rad]


@dataclass(frozen=True)
class SuiteOptions:
    """What :func:`generate_suite` draws from (see the module docstring)."""

    robot: str = "vx300"
    waypoints: int = 5
    obstacles: int = 1
    shapes: tuple[str, ...] = ("sphere", "box", "capsule", "cylinder")
    interpolations: tuple[str, ...] = ("cartesian", "joint")
    vias: tuple[str, ...] = ("stop", "continuous")
    orientation: str = "free"  # or "pose"
    z_range: tuple[float, float] = (0.06, 0.6)  # [m]
    min_radius: float = 0.15  # [m]
    min_step: float = 0.15  # [m]
    clearance: float = 0.02
    floor_margin: float = 0.01
    self_margin: float = 0.01
    particles: int = 40
    iterations: int = 150

    def validate(self) -> None:
        bad = sorted(set(self.shapes) - set(SHAPES))
        if bad or not self.shapes:
            raise ScenarioError(f"shapes: {bad or 'none'} not among {sorted(SHAPES)}")
        if not set(self.interpolations) <= {"cartesian", "joint"} or not self.interpolations:
            raise ScenarioError(
                f"interpolations: expected cartesian/joint, got {self.interpolations}"
            )
        if not set(self.vias) <= {"stop", "continuous"} or not self.vias:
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


def _waypoint_configs(robot: Robot, o: SuiteOptions, rng, collision, margins) -> np.ndarray:
    # Inside the range the planner plans in (narrowed by its default joint margin), with room.
    lo, hi = robot.qlim[:, 0] + 2 * JOINT_MARGIN, robot.qlim[:, 1] - 2 * JOINT_MARGIN
    base = robot.base[:3, 3]
    chosen: list[np.ndarray] = []
    for _ in range(200):  # batches of candidates; a feasible draw is common
        q = lo + rng.random((256, robot.n)) * (hi - lo)
        p = fkine(robot, q)[:, :3, 3]
        ok = (p[:, 2] >= o.z_range[0]) & (p[:, 2] <= o.z_range[1])
        ok &= np.linalg.norm(p[:, :2] - base[:2], axis=1) >= o.min_radius
        ok &= collision.slack(q, margins) >= MARGIN_SLACK
        for k in np.flatnonzero(ok):
            if chosen and np.linalg.norm(p[k] - fkine(robot, chosen[-1])[:3, 3]) < o.min_step:
                continue
            chosen.append(q[k])
            if len(chosen) == o.waypoints:
                return np.stack(chosen)
    raise ScenarioError(f"could not sample {o.waypoints} feasible waypoints for {robot.name}")


def generate_scenario(options: SuiteOptions, rng: np.random.Generator, name: str) -> dict:
    """One random scenario as a TOML-ready table (see the module docstring)."""
    o = options
    robot = get_robot(o.robot)
    margins = Margins(o.clearance, o.floor_margin, o.self_margin)
    for _ in range(100):  # a scene whose obstacles cannot all be placed is drawn again
        Q = _waypoint_configs(robot, o, rng, CollisionModel.make(robot, ()), margins)
        interpolation = str(rng.choice(o.interpolations))
        via = str(rng.choice(o.vias))
        T = fkine(robot, Q)
        K = len(Q) - 1
        segments = rng.permutation(K)
        obstacles: list[Obstacle] = []
        for k_ob in range(o.obstacles):
            for _ in range(50):
                k = int(segments[k_ob % K])
                u = rng.uniform(0.35, 0.65)
                if interpolation == "cartesian":
                    centre = T[k, :3, 3] + u * (T[k + 1, :3, 3] - T[k, :3, 3])
                else:
                    centre = fkine(robot, Q[k] + u * (Q[k + 1] - Q[k]))[:3, 3]
                shape = str(rng.choice(o.shapes))
                ob = _sample_obstacle(rng, shape, centre, f"obstacle_{len(obstacles)}")
                world = CollisionModel.make(robot, (ob,)).world(Q)
                if np.all(world.obstacle >= o.clearance + MARGIN_SLACK):
                    obstacles.append(ob)
                    break
        if len(obstacles) == o.obstacles:
            break
    else:
        raise ScenarioError(f"could not place {o.obstacles} obstacles clear of the waypoints")
    waypoints = []
    for Tk in T:
        wp = {"position": [float(x) for x in Tk[:3, 3]]}
        if o.orientation == "pose":
            wp["rpy"] = [float(x) for x in matrix_to_rpy(Tk[:3, :3])]
        waypoints.append(wp)
    return {
        "name": name,
        "description": f"generated: {o.robot}, {len(obstacles)} obstacle(s), {interpolation}/{via}",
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
    """``count`` random scenarios (TOML-ready tables) named ``<robot>_<seed>_<index>``."""
    options.validate()
    rng = np.random.default_rng([int(seed), 7919])
    return [
        generate_scenario(options, rng, f"{options.robot}_{seed}_{i:04d}") for i in range(count)
    ]


def to_toml(table: dict) -> str:
    """TOML text of a scenario table as :func:`generate_scenario` makes it (floats in full
    round-trip precision)."""

    def value(v) -> str:
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        return "[" + ", ".join(value(x) for x in v) + "]"

    lines = [f"{k} = {value(v)}" for k, v in table.items() if not isinstance(v, (dict, list))]
    lines += [
        f"{k} = {value(v)}"
        for k, v in table.items()
        if isinstance(v, list) and v and not isinstance(v[0], dict)
    ]
    for key in ("waypoints", "obstacles"):
        for item in table.get(key, []):
            lines += ["", f"[[{key}]]"] + [f"{k} = {value(v)}" for k, v in item.items()]
    for key, sub in table.items():
        if isinstance(sub, dict):
            lines += ["", f"[{key}]"] + [f"{k} = {value(v)}" for k, v in sub.items()]
    return "\n".join(lines) + "\n"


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
