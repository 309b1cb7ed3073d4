"""Scenario files (TOML): the robot, the waypoints, the obstacles, the limits and the planner.

Every error names the file and the key path, e.g.
``puma_shelf.toml: obstacles[2].size: a sphere takes 1 value, got 3``.
See the README for the format; ``assets/scenarios/`` holds the demos.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from planners import search
from planners.choices import INTERPOLATIONS, ORDERS, TIMING_METHODS, VIAS, PlannerSettings
from planners.errors import ArmsimError, ScenarioError
from planners.geometry import Obstacle, obstacle_problem
from planners.robot_files import is_robot_file, load_robot
from planners.robots import Robot
from planners.tables import TableChecker, quote
from planners.toml_io import read_toml
from planners.transforms import pose

DEMO_DIR = Path(__file__).resolve().parent.parent / "assets" / "scenarios"


@dataclass(frozen=True, eq=False)
class Waypoint:
    """A Cartesian waypoint: ``position`` (3,) [m] in the world; ``rpy`` (3,) [rad] or None
    (orientation free)."""

    position: np.ndarray
    rpy: np.ndarray | None = None

    @property
    def pose(self) -> np.ndarray:
        return pose(self.position, self.rpy)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario. ``robot`` carries the scenario's velocity/acceleration limits."""

    name: str
    robot: Robot
    waypoints: tuple[Waypoint, ...]
    obstacles: tuple[Obstacle, ...]
    interpolation: str = "cartesian"
    via: str = "stop"
    order: str = "given"
    planner: PlannerSettings = PlannerSettings()
    source: str = "<scenario>"
    timing: str = "quintic"  # [timing] method: "quintic" (the paper's) or "time_optimal"
    robot_spec: str = ""  # the robot as the file names it: a built-in name, or a file's path

    def with_seed(self, seed: int) -> Scenario:
        return replace(self, planner=replace(self.planner, seed=int(seed)))


_TOP = {
    "name",
    "robot",
    "interpolation",
    "via",
    "order",
    "waypoints",
    "obstacles",
    "limits",
    "planner",
    "timing",
    "description",
}
_CHOICES = {"interpolation": INTERPOLATIONS, "via": VIAS, "order": ORDERS}


# ``max_torque = "actuator"`` plans to the actuators' force limits over this: a position servo
# needs more than the reference's torque where the reference's acceleration jumps (a
# critically damped servo with velocity feed-forward overshoots an acceleration step by e^-2,
# so a reversal from +a to -a by 27 %), and its gains, set at home, differ from the inertia
# elsewhere. Measured on the Puma's shelf scene timed time-optimal with 10x its velocity
# limits: the servo's peak force 1.46x the planned peak torque.
SERVO_HEADROOM = 1.6
# [limits] ranges (low, high, low excluded): a velocity below 0.01 rad/s makes a trajectory of
# days (10^8 samples at 1 ms; 1e-9 rad/s asked for 14.7 TiB); above 1000 rad/s no servo follows.
LIMIT_RANGES = {
    "max_velocity": (1e-2, 1e3, False),
    "max_acceleration": (1e-2, 1e5, False),
    "max_torque": (0.0, 1e6, True),
}


# Positions [m], each coordinate (waypoints and obstacles): no arm reaches a kilometre, and
# beyond it the planner's and MuJoCo's single-precision rendering lose the millimetre.
REACH = 1e3
OBSTACLE_SIZE = 100.0  # [m], each half-size or radius: a room-sized box is 10


def check_rpy(rpy: np.ndarray, where: str, error, what: str = "rpy") -> None:
    """Refuse angles (roll-pitch-yaw, Euler) that look like degrees (any |value| > 2 pi): they
    are radians, and 180 read as radians is a pitch of 180 rad, silently 4.07 rad after
    wrapping."""
    if np.any(np.abs(rpy) > 2 * np.pi):
        raise error(
            f"{where}: {rpy.tolist()} has a value beyond 2 pi: {what} is in radians (degrees? "
            f"{np.radians(rpy).round(6).tolist()})"
        )


def scenario_from_dict(
    data: dict, source: str = "<scenario>", base_dir: Path | None = None
) -> Scenario:
    """Validate a parsed TOML table into a :class:`Scenario` (robot paths relative to base_dir)."""
    ck = TableChecker(source, ScenarioError)
    ck.keys(data, "scenario", _TOP, {"name", "robot", "waypoints"})
    name = data["name"]
    if not isinstance(name, str) or not name or not all(ch.isalnum() or ch in "_-" for ch in name):
        raise ck.fail(
            "name", f"expected letters, digits, '_' and '-' (used as a folder name), got {quote(name)}"
        )
    robot_spec = data["robot"]
    if not isinstance(robot_spec, str):
        raise ck.fail("robot", f"expected a built-in name or a path, got {quote(robot_spec)}")
    if is_robot_file(robot_spec) and base_dir is not None and not Path(robot_spec).is_absolute():
        robot_spec = str(base_dir / robot_spec)
    try:
        robot = load_robot(robot_spec)
    except ArmsimError as exc:
        raise ck.fail("robot", str(exc)) from None
    choices = {}
    for key, allowed in _CHOICES.items():
        value = data.get(key, allowed[0])
        if value not in allowed:
            raise ck.fail(key, f"expected one of {list(allowed)}, got {quote(value)}")
        choices[key] = value

    raw_wps = data["waypoints"]
    if isinstance(raw_wps, dict):
        raise ck.fail("waypoints", "a single [waypoints] table: write each as [[waypoints]]")
    if not isinstance(raw_wps, list) or len(raw_wps) < 2:
        raise ck.fail("waypoints", "expected at least 2 [[waypoints]] tables")
    waypoints = []
    for i, wp in enumerate(raw_wps):
        key = f"waypoints[{i}]"
        ck.keys(wp, key, {"position", "rpy"}, {"position"})
        position = ck.within(
            ck.vector(wp["position"], f"{key}.position", 3), f"{key}.position", -REACH, REACH
        )
        rpy = ck.vector(wp["rpy"], f"{key}.rpy", 3) if "rpy" in wp else None
        if rpy is not None:
            check_rpy(rpy, f"{source}: {key}.rpy", ScenarioError)
        waypoints.append(Waypoint(position, rpy))

    obstacles = []
    raw_obs = data.get("obstacles", [])
    if isinstance(raw_obs, dict):
        raise ck.fail("obstacles", "a single [obstacles] table: write each as [[obstacles]]")
    if not isinstance(raw_obs, list):
        raise ck.fail("obstacles", f"expected [[obstacles]] tables, got {quote(raw_obs)}")
    for k, ob in enumerate(raw_obs):
        key = f"obstacles[{k}]"
        ck.keys(ob, key, {"shape", "position", "size", "euler"}, {"shape", "position", "size"})
        shape = ob["shape"]
        size = ck.vector(ob["size"], f"{key}.size")
        if size.size and np.all(size > 0):  # zero and negative sizes: obstacle_problem's words
            ck.within(size, f"{key}.size", 0.0, OBSTACLE_SIZE, lo_open=True)
        position = ck.within(
            ck.vector(ob["position"], f"{key}.position", 3), f"{key}.position", -REACH, REACH
        )
        euler = ck.vector(ob["euler"], f"{key}.euler", 3) if "euler" in ob else None
        if euler is not None:
            check_rpy(euler, f"{source}: {key}.euler", ScenarioError, "euler")
        problem = obstacle_problem(shape, position, size, euler)
        if problem is not None:
            raise ck.fail(f"{key}.{problem[0]}", problem[1])
        obstacles.append(Obstacle.make(shape, position, size, euler, name=f"obstacle_{k}"))

    limits = ck.keys(
        data.get("limits", {}), "limits", {"max_velocity", "max_acceleration", "max_torque"}
    )
    lim = {}
    for key in ("max_velocity", "max_acceleration", "max_torque"):
        if key == "max_torque" and limits.get(key) == "actuator":
            if robot.force_limit is None:
                raise ck.fail("limits.max_torque", f"'actuator': {robot.name} has no force_limit")
            lim[key] = np.asarray(robot.force_limit, float) / SERVO_HEADROOM
        elif key in limits:
            arr = ck.vector(limits[key], f"limits.{key}", robot.n)
            lo, hi, lo_open = LIMIT_RANGES[key]
            lim[key] = ck.within(arr, f"limits.{key}", lo, hi, lo_open)
    if "max_torque" in lim and robot.link_mass is None:
        raise ck.fail(
            "limits.max_torque", f"{robot.name} has no link masses: its inverse dynamics is unknown"
        )
    robot = robot.with_limits(**lim)

    pl = ck.keys(data.get("planner", {}), "planner", set(PlannerSettings.__dataclass_fields__))
    method = pl.get("method", PlannerSettings.method)
    if method not in search.METHODS:
        raise ck.fail("planner.method", f"expected one of {search.method_names()}, got {quote(method)}")
    why_not = search.METHODS[method].available()
    if why_not is not None:
        raise ck.fail("planner.method", why_not)
    planner = PlannerSettings(
        clearance=float(ck.number(pl.get("clearance", 0.02), "planner.clearance", 0.0, 1.0)),
        floor_margin=float(
            ck.number(pl.get("floor_margin", 0.01), "planner.floor_margin", 0.0, 1.0)
        ),
        self_margin=float(ck.number(pl.get("self_margin", 0.01), "planner.self_margin", 0.0, 1.0)),
        joint_margin=float(
            ck.number(pl.get("joint_margin", 0.01), "planner.joint_margin", 0.0, 0.5)
        ),
        seed=int(ck.number(pl.get("seed", 0), "planner.seed", 0, 2**63 - 1, integer=True)),
        particles=int(
            ck.number(pl.get("particles", 40), "planner.particles", 2, 10_000, integer=True)
        ),
        iterations=int(
            ck.number(pl.get("iterations", 200), "planner.iterations", 1, 100_000, integer=True)
        ),
        max_via_points=int(
            ck.number(pl.get("max_via_points", 2), "planner.max_via_points", 1, 4, integer=True)
        ),
        method=method,
    )
    width = robot.qlim[:, 1] - robot.qlim[:, 0]
    if np.any(width <= 2 * planner.joint_margin):
        j = int(np.argmin(width))
        raise ck.fail(
            "planner.joint_margin",
            f"{planner.joint_margin:g} rad at both ends leaves joint {j + 1} of {robot.name} no "
            f"range: it spans {width[j]:.4g} rad; the margin must be below {width.min() / 2:.4g}",
        )
    tm = ck.keys(data.get("timing", {}), "timing", {"method"})
    timing = tm.get("method", TIMING_METHODS[0])
    if timing not in TIMING_METHODS:
        raise ck.fail("timing.method", f"expected one of {list(TIMING_METHODS)}, got {quote(timing)}")
    if "max_torque" in lim and timing != "time_optimal":
        raise ck.fail(
            "limits.max_torque", 'torque limits are kept by [timing] method = "time_optimal" only'
        )
    if choices["order"] == "shortest" and len(waypoints) > 10:
        raise ck.fail(
            "order",
            f"'shortest' tries every order of the middle waypoints: at most 10 waypoints, got {len(waypoints)}",
        )
    return Scenario(
        name,
        robot,
        tuple(waypoints),
        tuple(obstacles),
        choices["interpolation"],
        choices["via"],
        choices["order"],
        planner,
        source,
        timing,
        str(Path(robot_spec).resolve()) if is_robot_file(robot_spec) else robot_spec,
    )


def scenario_table(sc: Scenario) -> dict:
    """The whole scenario as a TOML-ready table, every default made explicit: waypoints with
    their orientations, obstacles, the limits in force (the robot's where the file gave none),
    the planner's every setting and the time law. :func:`scenario_from_dict` of it gives the
    same scenario (a run folder's ``scenario.toml`` reproduces its run; a sweep's run identity
    hashes it)."""

    def floats(a) -> list[float]:
        return [float(x) for x in np.asarray(a, float).reshape(-1)]

    limits = {
        "max_velocity": floats(sc.robot.max_velocity),
        "max_acceleration": floats(sc.robot.max_acceleration),
    }
    if sc.robot.max_torque is not None:
        limits["max_torque"] = floats(sc.robot.max_torque)
    planner = {k: getattr(sc.planner, k) for k in PlannerSettings.__dataclass_fields__}
    return {
        "name": sc.name,
        "robot": sc.robot_spec or sc.robot.name,
        "interpolation": sc.interpolation,
        "via": sc.via,
        "order": sc.order,
        "waypoints": [
            {"position": floats(w.position)} | ({} if w.rpy is None else {"rpy": floats(w.rpy)})
            for w in sc.waypoints
        ],
        "obstacles": [
            {"shape": o.shape, "position": floats(o.position), "size": floats(o.size)}
            | ({} if o.euler is None else {"euler": floats(o.euler)})
            for o in sc.obstacles
        ],
        "limits": limits,
        "timing": {"method": sc.timing},
        "planner": planner,
    }


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    path = Path(path)
    data = read_toml(path, ScenarioError, "scenario")
    return scenario_from_dict(data, source=str(path), base_dir=path.parent)


def demo_scenarios() -> list[Path]:
    """The built-in demo scenario files (one per arm)."""
    return sorted(DEMO_DIR.glob("*.toml"))
