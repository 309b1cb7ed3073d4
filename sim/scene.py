"""Scenes: an arm plus floor, lights, cameras and obstacle geoms, as one self-contained MJCF.

Obstacle geoms are named ``obstacle_<k>`` (k from 0, in scenario order), the floor ``floor``;
robot collision geoms ``link<i>_<d|a>_collision``. See :mod:`sim.mjcf` for the collision bits.
Cameras: ``overview`` (fixed, three-quarter view) and ``side`` (fixed, from -y).
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from planners.errors import SimulationError
from planners.geometry import (
    FLOOR_CONAFFINITY,
    FLOOR_CONTYPE,
    FLOOR_HEIGHT,
    OBSTACLE_CONAFFINITY,
    OBSTACLE_CONTYPE,
    Obstacle,
)
from planners.kinematics import reach
from planners.robots import Robot
from planners.tables import shorten
from planners.transforms import matrix_to_quat
from sim.mjcf import _fmt, robot_xml
from sim.robot_import import servo_actuators

OBSTACLE_RGBA = (0.85, 0.15, 0.15, 0.85)


def _look_at(position: np.ndarray, target: np.ndarray) -> list[float]:
    """Camera quaternion looking from position to target with world z up (camera looks along -z)."""
    forward = target - position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    R = np.column_stack([right, up, -forward])
    return _fmt(matrix_to_quat(R))


ALL_BITS = 0x7FFFFFFF  # floor and obstacles of an imported arm's scene meet every geom
ROBOT_FILE = "robot.xml"  # a converted URDF, written beside scene.xml


FOVY = 45.0  # [deg] the cameras' vertical field of view
CAMERA_ELEVATION = 30.0  # [deg] the overview camera above the horizontal
AZIMUTHS = np.radians(np.arange(0.0, 360.0, 15.0))  # the overview camera's candidate sides


def frame_camera(robot: Robot, obstacles: Sequence[Obstacle] = (), focus=None):
    """The overview camera's (position (3,), target (3,)) for a scene: it looks at the middle
    of the bounding box of the base, the obstacles and the ``focus`` points (the waypoints)
    from far enough that their bounding sphere fills 80 % of the view, 30 deg up, from the
    side (of 24) that shows the most gap, in the image, between the arm's column (above its
    base) and the nearest obstacle, preferring the obstacles' side of the arm (so they stand
    in front of it). Without obstacles or focus points, the fixed three-quarter view."""
    R = reach(robot)
    base = robot.base[:3, 3]
    pts = [base, base + [0.0, 0.0, 0.5 * R]]
    radii = [0.0, 0.0]
    for ob in obstacles:
        pts.append(ob.position)
        radii.append(float(np.linalg.norm(ob.size)))
    for p in () if focus is None else focus:
        pts.append(np.asarray(p, float))
        radii.append(0.0)
    if len(pts) == 2:
        target = base + np.array([0.3 * R, 0.0, 0.25 * R])
        return target + np.array([0.85 * R, -0.85 * R, 0.5 * R]), target
    P, rad = np.array(pts), np.array(radii)
    lo, hi = (P - rad[:, None]).min(axis=0), (P + rad[:, None]).max(axis=0)
    target = (lo + hi) / 2.0
    sphere = float(np.max(np.linalg.norm(P - target, axis=1) + rad))
    distance = sphere / np.sin(np.radians(0.8 * FOVY / 2.0))
    el = np.radians(CAMERA_ELEVATION)
    views = np.stack(
        [
            np.cos(AZIMUTHS) * np.cos(el),
            np.sin(AZIMUTHS) * np.cos(el),
            np.full(AZIMUTHS.shape, np.sin(el)),
        ],
        axis=1,
    )  # fmt: skip  (target -> camera)
    across = np.stack([-np.sin(AZIMUTHS), np.cos(AZIMUTHS), np.zeros(AZIMUTHS.shape)], axis=1)
    obs = np.array([ob.position for ob in obstacles]).reshape(-1, 3)
    if len(obs):
        gap = np.abs((obs - base) @ across.T).min(axis=0)  # (A,) image-plane gap to the column
        side = (obs.mean(axis=0) - base)[:2]
        front = views[:, :2] @ (side / max(np.linalg.norm(side), 1e-9))  # obstacles before the arm
        score = gap + 0.1 * R * front
    else:
        focus_mid = P[2:].mean(axis=0) - base
        score = views[:, :2] @ focus_mid[:2]
    k = int(np.argmax(score))
    return target + distance * views[k], target


# MJCF's top-level sections in the schema's order (where a section a scene adds is placed).
_SECTIONS = ("include", "compiler", "option", "size", "visual", "statistic", "default",
             "extension", "custom", "asset", "worldbody", "contact", "equality", "tendon",
             "actuator", "sensor", "keyframe")  # fmt: skip


def _text(value) -> str:
    """An attribute's text: floats as their shortest exact repr (a parsed model has the very
    doubles), ints as ints, booleans as MJCF's words, sequences space-separated."""
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        r = repr(float(value))
        return r[:-2] if r.endswith(".0") else r
    return " ".join(_text(v) for v in np.ravel(np.asarray(value, dtype=object)))


def _add(parent: ET.Element, tag: str, **attributes) -> ET.Element:
    """A child element; attributes that are None are left out."""
    return ET.SubElement(
        parent, tag, {k: _text(v) for k, v in attributes.items() if v is not None}
    )


def _section(root: ET.Element, tag: str) -> ET.Element:
    """The root's top-level section ``tag``, made where the schema puts it when missing."""
    found = root.find(tag)
    if found is not None:
        return found
    rank = _SECTIONS.index(tag)
    later = [i for i, child in enumerate(root) if _SECTIONS.index(child.tag) > rank]
    at = later[0] if later else len(root)  # before the first section the schema puts after it
    element = ET.Element(tag)
    root.insert(at, element)
    return element


def _scene_tree(robot: Robot, obstacles: Sequence[Obstacle] = (), focus=None) -> ET.Element:
    """Robot + floor + lights + cameras + obstacles (``focus``: points the overview camera
    frames too, the waypoints), as an element tree. A DH arm's model (:func:`robot_xml`, kept
    per arm) is its start; an arm read from a file is not in it: :func:`scene_xml` includes
    the file."""
    imported = robot.model_file is not None
    root = ET.Element("mujoco") if imported else ET.fromstring(robot_xml(robot))
    root.set("model", f"{robot.name}_scene")
    bits = (ALL_BITS, ALL_BITS) if imported else (None, None)
    visual = _section(root, "visual")
    _add(visual, "global", offwidth=1920, offheight=1080)
    _add(visual, "headlight", ambient=[0.3, 0.3, 0.3], diffuse=[0.5, 0.5, 0.5])
    asset = _section(root, "asset")
    _add(asset, "texture", name="skybox", type="skybox", builtin="gradient",
         rgb1=[0.55, 0.7, 0.85], rgb2=[0.1, 0.12, 0.15], width=256, height=256)  # fmt: skip
    _add(asset, "texture", name="grid", type="2d", builtin="checker", mark="edge",
         rgb1=[0.78, 0.79, 0.8], rgb2=[0.68, 0.69, 0.7], markrgb=[0.5, 0.5, 0.5], width=300,
         height=300)  # fmt: skip
    _add(asset, "material", name="grid", texture="grid", texrepeat=[4, 4], texuniform=True,
         reflectance=0.0)  # fmt: skip
    R = reach(robot)
    base = robot.base[:3, 3]
    world = _section(root, "worldbody")
    _add(
        world,
        "geom",
        name=FLOOR_GEOM,
        type="plane",
        # The third size is the spacing of the quads the renderer draws the plane with (not the
        # checker, which is the texture's; lighting is per pixel): 8 quads a side instead of a
        # 5 cm grid (18,000 quads for the Puma). Measured on llvmpipe, 640x480: a frame 29 ->
        # 22 CPU-ms; the same image but for 76 of 307,200 pixels, where a checker edge rounds
        # the other way.
        size=[2 * R, 2 * R, R / 2],
        pos=[0.0, 0.0, FLOOR_HEIGHT] if FLOOR_HEIGHT else None,
        material="grid",
        contype=bits[0] or FLOOR_CONTYPE,
        conaffinity=bits[1] or FLOOR_CONAFFINITY,
    )
    _add(world, "light", name="key", pos=_fmt(base + [0.5 * R, -0.5 * R, 2.5 * R]),
         dir=[-0.2, 0.2, -1], directional=True, castshadow=False)  # fmt: skip
    _add(world, "light", name="fill", pos=_fmt(base + [-R, R, 2 * R]), dir=[0.4, -0.4, -1],
         diffuse=[0.3, 0.3, 0.3], directional=True, castshadow=False)  # fmt: skip
    # No shadows: on a software renderer (llvmpipe) a shadow map costs a full extra pass per
    # light (measured: 15 ms -> 50-110 ms a frame) and shows acne at affordable map sizes.
    # Cameras: "overview" framed on this scene (frame_camera), "side" on the working volume.
    target = base + np.array([0.3 * R, 0.0, 0.25 * R])
    for name, pos, look in (
        ("overview", *frame_camera(robot, obstacles, focus)),
        ("side", target + np.array([0.05 * R, -1.15 * R, 0.15 * R]), target),
    ):
        _add(world, "camera", name=name, pos=_fmt(pos), quat=_look_at(pos, look), fovy=FOVY)
    for k, obs in enumerate(obstacles):
        # An imported arm's scene: each obstacle in a static body of its own, so the floor
        # alone (the world body's) can be excluded from link 1 (scene_xml).
        holder = _add(world, "body", name=f"{obstacle_geom_name(k)}_body") if imported else world
        _add(
            holder,
            "geom",
            name=obstacle_geom_name(k),
            type=obs.shape,
            size=_fmt(obs.size),
            pos=_fmt(obs.position),
            quat=_fmt(matrix_to_quat(obs.rotation)),
            rgba=OBSTACLE_RGBA,
            contype=bits[0] or OBSTACLE_CONTYPE,
            conaffinity=bits[1] or OBSTACLE_CONAFFINITY,
            group=1,
        )
    return root


FLOOR_GEOM = "floor"


def obstacle_geom_name(k: int) -> str:
    """The name of the scene's geom for obstacle k (0-based, the scenario's order)."""
    return f"obstacle_{k}"


@dataclass(frozen=True, eq=False)
class SceneGeoms:
    """What each geom of a compiled scene is: by the body tree for the arm's links, by the
    names this module gives them for obstacles and the floor (never parsed back from a name).

    Attributes:
        link: (ngeom,) 1-based robot link of each geom, 0 if not the robot's.
        obstacle: (ngeom,) obstacle index of each geom, -1 if not an obstacle.
        floor: (ngeom,) whether the geom is the floor.
        obstacle_geoms: (O,) geom id of obstacle k at index k.
    """

    link: np.ndarray
    obstacle: np.ndarray
    floor: np.ndarray
    obstacle_geoms: np.ndarray

    @staticmethod
    def of(model: mujoco.MjModel) -> SceneGeoms:
        """Link i is the body of the model's i-th joint and every body welded to it (so a
        hand fixed to the last link is that link's); names are looked up for obstacles and
        the floor only."""
        geom = mujoco.mjtObj.mjOBJ_GEOM
        link_of_body = np.zeros(model.nbody, dtype=int)
        link_of_body[model.jnt_bodyid] = np.arange(1, model.njnt + 1)
        link = link_of_body[model.body_weldid[model.geom_bodyid]]
        obstacle_geoms = []
        for k in itertools.count():
            g = mujoco.mj_name2id(model, geom, obstacle_geom_name(k))
            if g < 0:
                break
            obstacle_geoms.append(g)
        obstacle = np.full(model.ngeom, -1)
        obstacle[obstacle_geoms] = np.arange(len(obstacle_geoms))
        floor = np.zeros(model.ngeom, dtype=bool)
        f = mujoco.mj_name2id(model, geom, FLOOR_GEOM)
        if f >= 0:
            floor[f] = True
        return SceneGeoms(link, obstacle, floor, np.array(obstacle_geoms, dtype=int))


def _asset_dirs(path: Path) -> dict[str, str]:
    """The absolute mesh and texture folders an MJCF file's own ``<compiler>`` names (an
    included file's relative asset paths would otherwise be read from the scene's folder)."""
    compiler = ET.parse(path).getroot().find("compiler")
    get = (lambda k: None) if compiler is None else compiler.get
    here = path.resolve().parent
    asset = get("assetdir")
    out = {}
    for key in ("meshdir", "texturedir"):
        folder = get(key) or asset
        out[key] = str(here / folder) if folder else str(here)
    return out


def scene_xml(robot: Robot, obstacles: Sequence[Obstacle] = (), focus=None) -> str:
    """MJCF text of the scene (loadable with ``MjModel.from_xml_path``). For a DH arm it is
    self-contained; an arm read from a file is included the Menagerie way: its MJCF by
    absolute path, a converted URDF as ``robot.xml`` beside the scene (:func:`scene_assets`),
    with position servos added when the model has no actuators. Written with ElementTree
    around the arm's kept model text: through dm_control's ``mjcf`` a scene took 25-45 ms,
    most of a sweep run's time outside planning and simulation."""
    root = _scene_tree(robot, obstacles, focus)
    if robot.model_file is not None:
        if robot.model_xml is not None:
            root.insert(0, ET.Element("include", file=ROBOT_FILE))
        else:
            path = Path(robot.model_file)
            root.insert(0, ET.Element("include", file=str(path)))
            root.insert(1, ET.Element("compiler", _asset_dirs(path)))
        servos = _servos(robot)
        if servos is not None:
            _section(root, "actuator").extend(list(ET.fromstring(servos)))
        # Link 1 turns on the base bolted to the floor: the planner never measures it against
        # the floor (planners.geometry), and neither does the scene.
        _add(_section(root, "contact"), "exclude", body1="world", body2=robot.link_names[0])
    ET.indent(root, "  ")
    return ET.tostring(root, encoding="unicode") + "\n"


_SERVOS: dict[str, str | None] = {}  # _servos' answers by Robot.digest, the last few arms


def _servos(robot: Robot) -> str | None:
    """The ``<actuator>`` text of position servos for an imported arm whose model has no
    actuators, None when it has its own (kept per arm: it compiles the arm's model)."""
    key = robot.digest
    if key not in _SERVOS:
        model = _compile_robot(robot)
        if len(_SERVOS) >= 16:
            _SERVOS.pop(next(iter(_SERVOS)))
        _SERVOS[key] = None if model.nu else servo_actuators(model, robot.force_limit)
    return _SERVOS[key]


def _compile_robot(robot: Robot) -> mujoco.MjModel:
    if robot.model_xml is not None:
        return mujoco.MjModel.from_xml_string(robot.model_xml)
    return mujoco.MjModel.from_xml_path(robot.model_file)


def scene_assets(robot: Robot) -> dict[str, str]:
    """The files :func:`scene_xml` refers to by name: ``robot.xml`` for a converted URDF."""
    return {} if robot.model_xml is None else {ROBOT_FILE: robot.model_xml}


def compile_scene(xml: str, robot: Robot) -> mujoco.MjModel:
    """The compiled scene of :func:`scene_xml`'s text. MuJoCo refusing it (physics it cannot
    build: a body too light, an inertia it rejects) raises SimulationError in one line naming
    the robot, before any planning (:func:`sim.evaluate.evaluate` compiles first)."""
    assets = {k: v.encode() for k, v in scene_assets(robot).items()}
    try:
        return (
            mujoco.MjModel.from_xml_string(xml, assets)
            if assets
            else mujoco.MjModel.from_xml_string(xml)
        )
    except ValueError as exc:
        words = " ".join(str(exc).split())
        raise SimulationError(
            f"{robot.name}: MuJoCo cannot build the scene: {shorten(words, 300)} (check the "
            "robot's masses, inertias, sizes and the obstacles)"
        ) from None


def scene_model(
    robot: Robot, obstacles: Sequence[Obstacle] = (), focus=None
) -> tuple[mujoco.MjModel, str]:
    """Compiled scene and the exact XML it was compiled from."""
    xml = scene_xml(robot, obstacles, focus)
    return compile_scene(xml, robot), xml
