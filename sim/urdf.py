"""URDF -> MJCF: a robot description as ROS writes it, turned into a model MuJoCo compiles.

Our own converter rather than MuJoCo's URDF reader, which fuses fixed links into their parents
(the tool link is lost), drops every visual and resolves meshes by their file name alone, or
``urdfpy``/``yourdfpy``, which would add a dependency for what ``xml.etree`` reads in a page.
The rules (README: robots from files):

* Links become bodies and joints keep their names; ``revolute`` and ``continuous`` joints become
  hinges, ``prismatic`` slides, ``fixed`` joints a body without a joint. A ``continuous`` joint
  gets the range [-2 pi, 2 pi] (a note). ``floating`` and ``planar`` joints are refused.
* The arm is the chain of moving joints from the root link, followed while one branch holds
  moving joints (branches of fixed joints only, frames, are passed by); where several do (a
  gripper's fingers) the arm ends, and the joints below are held fixed at 0 (a note).
* Inertials are kept as written (``fullinertia`` in the inertial origin's frame).
* Collision geoms get ``contype = conaffinity = 1`` and group 3; visual geoms collide with
  nothing, weigh nothing and draw in group 2. A visual mesh MuJoCo cannot read (COLLADA
  ``.dae``, anything but STL, OBJ and MSH) is replaced by the link's collision geometry (a
  note). A collision mesh it cannot read is an error.
* Mesh files: ``package://pkg/path`` is looked for as ``<dir>/pkg/path`` for each ``dir`` in
  ``ARMSIM_PACKAGE_PATH`` then ``ROS_PACKAGE_PATH`` (``os.pathsep``-separated), then in the
  URDF's own folder and each folder above it (as ``<folder>/pkg/path``, or ``<folder>/path``
  when the folder is named ``pkg``); ``file://`` paths and relative paths are taken from the
  URDF's folder. Written as absolute paths, so the MJCF compiles from anywhere.
* The integrator is ``implicitfast``, as armsim's generated models' (and Menagerie's arms').
* Gravity is compensated on every link (``gravcomp="1"``), as an arm's own controller does
  and as armsim's generated models are.
* Every moving joint gets a ``position`` actuator (gains: :func:`sim.robot_import` servo rule)
  with the URDF's ``effort`` as its force range; ``velocity`` limits become the robot's.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planners.errors import RobotFileError
from planners.tables import quote
from planners.transforms import matrix_to_quat, quat_to_matrix, rpy_to_matrix

MESH_SUFFIXES = (".stl", ".obj", ".msh")
CONTINUOUS_RANGE = 2.0 * math.pi  # [rad] the range given to a continuous joint, each side
PACKAGE_PATH_VARIABLES = ("ARMSIM_PACKAGE_PATH", "ROS_PACKAGE_PATH")


@dataclass
class UrdfModel:
    """A converted URDF: the MJCF text (no actuators yet), the arm's moving joints in chain
    order with their URDF limits, and what the conversion did that the file did not say.

    Attributes:
        name: the robot's name.
        xml: MJCF text.
        joints: names of the arm's moving joints, root to tip.
        velocity: (n,) URDF velocity limits [rad/s or m/s], NaN where not given.
        effort: (n,) URDF effort limits [N m or N], NaN where not given.
        tool_body: the body whose frame is the arm's tool (the last link of the chain's
            trailing fixed joints).
        notes: one line each.
    """

    name: str
    xml: str
    joints: list[str]
    velocity: np.ndarray
    effort: np.ndarray
    tool_body: str
    notes: list[str] = field(default_factory=list)


def _floats(text: str | None, n: int, default: float, where: str, path: Path) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        raise RobotFileError(f"{path}: {where}: expected {n} numbers, got {quote(text)}") from None
    if values.size != n or not np.all(np.isfinite(values)):
        raise RobotFileError(f"{path}: {where}: expected {n} finite numbers, got {quote(text)}")
    return values


def _origin(el: ET.Element | None, where: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion (4,)) of an ``<origin xyz rpy>`` (identity when absent)."""
    if el is None:
        return np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    xyz = _floats(el.get("xyz"), 3, 0.0, f"{where} origin xyz", path)
    rpy = _floats(el.get("rpy"), 3, 0.0, f"{where} origin rpy", path)
    return xyz, matrix_to_quat(rpy_to_matrix(rpy))


def _fmt(values) -> str:
    return " ".join(repr(0.0 if abs(float(v)) < 1e-300 else float(v)) for v in np.ravel(values))


def package_dirs() -> list[Path]:
    """The folders ``package://`` URIs are looked for in, from the environment (module
    docstring), in order."""
    dirs = []
    for var in PACKAGE_PATH_VARIABLES:
        dirs += [Path(p) for p in os.environ.get(var, "").split(os.pathsep) if p]
    return dirs


def resolve_mesh(uri: str, urdf: Path) -> Path | None:
    """The file a mesh ``filename`` names (module docstring), or None if none exists."""
    here = urdf.resolve().parent
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://") :].partition("/")
        candidates = [d / package / rest for d in package_dirs()]
        for folder in (here, *here.parents):
            candidates.append(folder / package / rest)
            if folder.name == package:
                candidates.append(folder / rest)
    elif uri.startswith("file://"):
        candidates = [here / uri[len("file://") :]]
    else:
        candidates = [here / uri]
    return next((c.resolve() for c in candidates if c.is_file()), None)


def _link_of(joint: ET.Element, tag: str) -> str | None:
    el = joint.find(tag)
    return None if el is None else el.get("link")


def _child(joint: ET.Element) -> str | None:
    return _link_of(joint, "child")


def _parent(joint: ET.Element) -> str | None:
    return _link_of(joint, "parent")


class _Writer:
    """Builds the MJCF of one URDF (one instance per conversion)."""

    def __init__(self, path: Path, root: ET.Element):
        self.path = path
        self.urdf = root
        self.notes: list[str] = []
        self.meshes: dict[tuple[str, str], str] = {}  # (file, scale) -> mesh name
        self.links = {el.get("name"): el for el in root.findall("link")}
        self.joints = root.findall("joint")

    def fail(self, msg: str) -> RobotFileError:
        return RobotFileError(f"{self.path}: {msg}")

    def geometry(self, el: ET.Element, where: str, collision: bool) -> dict | None:
        """MJCF geom attributes of a ``<geometry>``, or None (a mesh MuJoCo cannot read)."""
        geometry = el.find("geometry")
        shape = None if geometry is None or len(geometry) == 0 else geometry[0]
        if shape is None:
            raise self.fail(f"{where}: no geometry")
        tag = shape.tag
        if tag == "box":
            return {
                "type": "box",
                "size": _fmt(_floats(shape.get("size"), 3, 0, f"{where} box size", self.path) / 2),
            }
        if tag == "cylinder":
            r = _floats(shape.get("radius"), 1, 0, f"{where} cylinder radius", self.path)[0]
            h = _floats(shape.get("length"), 1, 0, f"{where} cylinder length", self.path)[0]
            return {"type": "cylinder", "size": _fmt([r, h / 2])}
        if tag == "sphere":
            r = _floats(shape.get("radius"), 1, 0, f"{where} sphere radius", self.path)[0]
            return {"type": "sphere", "size": _fmt([r])}
        if tag == "capsule":
            r = _floats(shape.get("radius"), 1, 0, f"{where} capsule radius", self.path)[0]
            h = _floats(shape.get("length"), 1, 0, f"{where} capsule length", self.path)[0]
            return {"type": "capsule", "size": _fmt([r, h / 2])}
        if tag != "mesh":
            raise self.fail(
                f"{where}: unknown geometry <{tag}>; allowed: box, cylinder, sphere, mesh"
            )
        uri = shape.get("filename") or ""
        file = resolve_mesh(uri, self.path)
        suffix = Path(uri).suffix.lower()
        if file is None or suffix not in MESH_SUFFIXES:
            why = "not found" if file is None else f"a {suffix} file MuJoCo cannot read"
            if collision:
                raise self.fail(
                    f"{where}: mesh {uri!r} is {why} (package:// is looked up in "
                    f"{' then '.join('$' + v for v in PACKAGE_PATH_VARIABLES)}, then beside the URDF)"
                )
            self.notes.append(f"{where}: mesh {uri!r} is {why}; drawn as its collision geometry")
            return None
        scale = _fmt(_floats(shape.get("scale"), 3, 1.0, f"{where} mesh scale", self.path))
        key = (str(file), scale)
        if key not in self.meshes:
            self.meshes[key] = f"mesh{len(self.meshes)}_{file.stem}"
        return {"type": "mesh", "mesh": self.meshes[key]}

    def arm_chain(self) -> tuple[str, list[ET.Element]]:
        """The root link and the arm's moving joints, root to tip (module docstring)."""
        children = {_child(j) for j in self.joints}
        roots = [name for name in self.links if name not in children]
        if len(roots) != 1:
            raise self.fail(f"expected one root link, found {roots}")
        below: dict[str, list[ET.Element]] = {}
        for j in self.joints:
            if _parent(j) not in self.links or _child(j) not in self.links:
                raise self.fail(f"joint {j.get('name')!r}: parent or child is not a link")
            kind = j.get("type")
            if kind in ("floating", "planar"):
                raise self.fail(f"joint {j.get('name')!r}: a {kind} joint is not part of an arm")
            if kind not in ("revolute", "continuous", "prismatic", "fixed"):
                raise self.fail(f"joint {j.get('name')!r}: unknown type {kind!r}")
            below.setdefault(_parent(j), []).append(j)

        def moving_below(link: str) -> bool:
            return any(
                j.get("type") != "fixed" or moving_below(_child(j)) for j in below.get(link, [])
            )

        chain, link = [], roots[0]
        while True:
            branches = [
                j
                for j in below.get(link, [])
                if j.get("type") != "fixed" or moving_below(_child(j))
            ]
            if len(branches) != 1:
                if len(branches) > 1 and chain:
                    self.notes.append(
                        f"the chain branches at link {link!r} (a gripper?): the arm ends there"
                    )
                elif len(branches) > 1:
                    raise self.fail(
                        f"the root link {link!r} has {len(branches)} moving branches; an arm has one"
                    )
                break
            j = branches[0]
            if j.get("type") != "fixed":
                chain.append(j)
            link = _child(j)
        return roots[0], chain

    def tool_link(self, last: str, below: dict[str, list[ET.Element]]) -> str:
        """The end of the trail of fixed joints after the chain's last link, followed while a
        link has exactly one fixed child (a flange, a hand, its TCP frame)."""
        link = last
        while True:
            fixed = [j for j in below.get(link, []) if j.get("type") == "fixed"]
            if len(fixed) != 1:
                return link
            link = _child(fixed[0])

    def body(self, name: str, body: ET.Element, arm: set[str], below) -> None:
        """The bodies below link ``name`` (whose own body is ``body``), recursively."""
        for j in below.get(name, []):
            child = ET.SubElement(body, "body", name=_child(j), gravcomp="1")
            pos, quat = _origin(j.find("origin"), f"joint {j.get('name')!r}", self.path)
            child.set("pos", _fmt(pos))
            child.set("quat", _fmt(quat))
            if j.get("name") in arm:
                self.joint(j, child)
            elif j.get("type") != "fixed":
                self.notes.append(
                    f"joint {j.get('name')!r} is off the arm's chain: held fixed at 0"
                )
            self.link_contents(self.links[_child(j)], child)
            self.body(_child(j), child, arm, below)

    def joint(self, j: ET.Element, body: ET.Element) -> None:
        name = j.get("name")
        axis_el = j.find("axis")  # URDF's default axis is x
        xyz = axis_el.get("xyz") if axis_el is not None else None
        axis = (
            _floats(xyz, 3, 0.0, f"joint {name!r} axis", self.path)
            if xyz
            else np.array([1.0, 0, 0])
        )
        if np.linalg.norm(axis) < 1e-9:
            raise self.fail(f"joint {name!r}: axis must not be zero")
        kind = j.get("type")
        attrs = {
            "name": name,
            "type": "slide" if kind == "prismatic" else "hinge",
            "axis": _fmt(axis),
        }
        limit = j.find("limit")
        if kind == "continuous":
            lo, hi = -CONTINUOUS_RANGE, CONTINUOUS_RANGE
            self.notes.append(f"joint {name!r} is continuous: planned within [-2 pi, 2 pi]")
        else:
            if limit is None or limit.get("lower") is None or limit.get("upper") is None:
                raise self.fail(f"joint {name!r}: a {kind} joint needs <limit lower=... upper=...>")
            lo = _floats(limit.get("lower"), 1, 0, f"joint {name!r} limit lower", self.path)[0]
            hi = _floats(limit.get("upper"), 1, 0, f"joint {name!r} limit upper", self.path)[0]
            if lo >= hi:
                raise self.fail(f"joint {name!r}: limit lower must be < upper, got {lo} and {hi}")
        attrs["range"] = _fmt([lo, hi])
        dynamics = j.find("dynamics")
        if dynamics is not None and dynamics.get("damping") is not None:
            attrs["damping"] = _fmt(
                _floats(dynamics.get("damping"), 1, 0, f"joint {name!r} damping", self.path)
            )
        ET.SubElement(body, "joint", attrs)

    def link_contents(self, link: ET.Element, body: ET.Element) -> None:
        name = link.get("name")
        inertial = link.find("inertial")
        if inertial is not None:
            pos, quat = _origin(inertial.find("origin"), f"link {name!r} inertial", self.path)
            mass_el, inertia = inertial.find("mass"), inertial.find("inertia")
            mass = _floats(mass_el.get("value") if mass_el is not None else None, 1, 0.0,
                           f"link {name!r} mass", self.path)[0]  # fmt: skip
            if mass > 0:
                I = [float((inertia.get(k) if inertia is not None else None) or 0.0)
                     for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]  # fmt: skip
                # The tensor is given in the inertial origin's frame: turn it into the body's.
                R = quat_to_matrix(quat)
                Ib = (
                    R @ np.array([[I[0], I[3], I[4]], [I[3], I[1], I[5]], [I[4], I[5], I[2]]]) @ R.T
                )
                full = [Ib[0, 0], Ib[1, 1], Ib[2, 2], Ib[0, 1], Ib[0, 2], Ib[1, 2]]
                ET.SubElement(body, "inertial", pos=_fmt(pos), mass=_fmt([mass]),
                              fullinertia=_fmt(full))  # fmt: skip
        collisions = []
        for k, el in enumerate(link.findall("collision")):
            geom = self.geometry(el, f"link {name!r} collision {k}", True)
            pos, quat = _origin(el.find("origin"), f"link {name!r} collision {k}", self.path)
            collisions.append((geom, pos, quat))
            ET.SubElement(body, "geom", name=f"{name}_collision{k}", pos=_fmt(pos), quat=_fmt(quat),
                          **{"class": "collision"}, **geom)  # fmt: skip
        drawn = 0
        for k, el in enumerate(link.findall("visual")):
            geom = self.geometry(el, f"link {name!r} visual {k}", False)
            if geom is None:
                continue
            pos, quat = _origin(el.find("origin"), f"link {name!r} visual {k}", self.path)
            ET.SubElement(body, "geom", name=f"{name}_visual{k}", pos=_fmt(pos), quat=_fmt(quat),
                          **{"class": "visual"}, **geom)  # fmt: skip
            drawn += 1
        if not drawn:
            for k, (geom, pos, quat) in enumerate(collisions):
                ET.SubElement(body, "geom", name=f"{name}_shown{k}", pos=_fmt(pos), quat=_fmt(quat),
                              **{"class": "visual"}, **geom)  # fmt: skip


def convert_urdf(path: Path) -> UrdfModel:
    """Read a URDF and write its MJCF (module docstring). Raises RobotFileError naming the
    file and the element for anything it cannot convert."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, ValueError) as exc:
        raise RobotFileError(f"{path}: not a readable URDF ({exc})") from None
    if root.tag != "robot":
        raise RobotFileError(f"{path}: the root element is <{root.tag}>, a URDF's is <robot>")
    name = "".join(c if c.isalnum() or c == "_" else "_" for c in (root.get("name") or path.stem))
    w = _Writer(path, root)
    if not w.links:
        raise w.fail("no <link>")
    root_link, chain = w.arm_chain()
    if not chain:
        raise w.fail("no moving joint (revolute, continuous or prismatic)")
    below: dict[str, list[ET.Element]] = {}
    for j in w.joints:
        below.setdefault(_parent(j), []).append(j)
    mj = ET.Element("mujoco", model=name)
    ET.SubElement(mj, "compiler", angle="radian", autolimits="true", inertiafromgeom="auto")
    # Stiff servos on light wrists without armature (a URDF has none): the implicit damping
    # keeps them stable (with Euler a UR5e's wrist servos fought its shoulder's at 150 N m).
    ET.SubElement(mj, "option", integrator="implicitfast")
    default = ET.SubElement(mj, "default")
    ET.SubElement(ET.SubElement(default, "default", {"class": "collision"}), "geom",
                  contype="1", conaffinity="1", group="3", rgba="0.3 0.5 0.9 0.4")  # fmt: skip
    ET.SubElement(ET.SubElement(default, "default", {"class": "visual"}), "geom",
                  contype="0", conaffinity="0", group="2", density="0", rgba="0.8 0.8 0.82 1")  # fmt: skip
    asset = ET.SubElement(mj, "asset")
    world = ET.SubElement(mj, "worldbody")
    base = ET.SubElement(world, "body", name=root_link)
    w.link_contents(w.links[root_link], base)
    w.body(root_link, base, {j.get("name") for j in chain}, below)
    for (file, scale), mesh in w.meshes.items():
        ET.SubElement(asset, "mesh", name=mesh, file=file, scale=scale)
    if not len(asset):
        mj.remove(asset)
    velocity, effort = np.full(len(chain), np.nan), np.full(len(chain), np.nan)
    for i, j in enumerate(chain):
        limit = j.find("limit")
        if limit is not None:
            for arr, key in ((velocity, "velocity"), (effort, "effort")):
                if limit.get(key) is not None:
                    arr[i] = _floats(
                        limit.get(key), 1, 0, f"joint {j.get('name')!r} limit {key}", path
                    )[0]
    ET.indent(mj)
    return UrdfModel(
        name=name,
        xml=ET.tostring(mj, encoding="unicode"),
        joints=[j.get("name") for j in chain],
        velocity=velocity,
        effort=effort,
        tool_body=w.tool_link(_child(chain[-1]), below),
        notes=w.notes,
    )
