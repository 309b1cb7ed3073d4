"""Write each shipped arm's URDF and MJCF from its TOML (``assets/robots/<name>/<name>.toml``,
the published parameters): ``python assets/robots/write_models.py``. The files are ours,
written by this script, not copied from any other project; ``tests/test_robot_files.py``
checks that the committed files are what the script writes.

Both formats describe the same arm: link i's frame is the TOML chain's link body frame
(``Robot.body_transforms``), joint i turns about its z axis, the tool is a fixed ``tool`` link
(URDF) or ``attachment_site`` (MJCF). Geometry, the same in both (:func:`link_geoms`). The
MJCF is laid out as MuJoCo Menagerie lays out its arms (a default class per robot, visual and
collision classes, ``general`` position actuators with their own gains and force ranges, a
``home`` keyframe); its gains are a 10 Hz critically damped servo at home, and gravity is
compensated (``gravcomp``), as the
arms' own controllers do.
"""

from __future__ import annotations

import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))

from planners.robot_files import read_robot_toml  # noqa: E402
from planners.robots import Robot  # noqa: E402
from planners.transforms import matrix_to_quat, matrix_to_rpy  # noqa: E402

SHIPPED = ("ur5e", "panda")


def _f(values) -> str:
    return " ".join(repr(0.0 if abs(float(v)) < 1e-15 else float(v)) for v in np.ravel(values))


def link_geoms(robot: Robot) -> list[list[tuple[str, np.ndarray, list[float], bool]]]:
    """Per link (0-based), its geoms in the link's body frame: (``cylinder`` or ``capsule``,
    4x4 pose whose z is the axis, [r, half length], collides). A housing cylinder (drawn
    only) on the joint axis; a capsule of radius 0.8 r_i from the joint to the next, each end
    pulled back by r_i so that links meeting at a joint do not overlap; the hand, where the
    tool is more than 5 cm past the flange, a capsule to 4 cm short of the tool point."""
    body = robot.body_transforms()
    length = np.linalg.norm(body[:, :3, 3], axis=1)
    bare = length - 2 * np.asarray(robot.link_radii) < 1e-3  # links too short for a capsule
    out = []
    for i in range(robot.n):
        r = float(robot.link_radii[i])
        geoms = [("cylinder", np.eye(4), [r, 0.9 * r], False)]
        # Where the neighbour across a joint carries no capsule (a wrist), the two links on
        # either side meet at one point: each end pulled back 2 r there, not r.
        pull_a = 2 * r if i > 0 and bare[i - 1] else r
        pull_b = 2 * r if i + 1 < robot.n and bare[i + 1] else r
        ends = [(np.zeros(3), body[i, :3, 3], pull_a, pull_b)]
        if i == robot.n - 1:
            tcp = (body[i] @ robot.tool)[:3, 3]
            flange = body[i, :3, 3]
            if np.linalg.norm(tcp - flange) > 0.05:
                ends.append((flange, tcp, 0.0, 0.04))
        for a, b, pull_a, pull_b in ends:
            length = float(np.linalg.norm(b - a))
            if length - pull_a - pull_b < 1e-3:
                continue
            z = (b - a) / length
            a, b = a + pull_a * z, b - pull_b * z
            length = float(np.linalg.norm(b - a))
            helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
            x = np.cross(helper, z)
            x /= np.linalg.norm(x)
            T = np.eye(4)
            T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
            T[:3, 3] = (a + b) / 2
            geoms.append(("capsule", T, [0.8 * r, length / 2], True))
        out.append(geoms)
    return out


def inertials(robot: Robot) -> list[tuple[np.ndarray, float, np.ndarray]]:
    """Per link: the COM (3,), the mass [kg] and the inertia tensor (3, 3) about the COM, in
    the link body frame: those of the model armsim generates from the same table
    (:mod:`sim.mjcf`, whose inertias are made physical), so every format weighs the same."""
    import mujoco

    from sim.mjcf import robot_xml

    model = mujoco.MjModel.from_xml_string(robot_xml(robot))
    out = []
    for i in range(robot.n):
        b = model.body(f"link{i + 1}").id
        q = model.body_iquat[b]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q)
        R = R.reshape(3, 3)
        out.append(
            (
                model.body_ipos[b].copy(),
                float(model.body_mass[b]),
                R @ np.diag(model.body_inertia[b]) @ R.T,
            )
        )
    return out


def servo_gains(robot: Robot, xml: str) -> tuple[np.ndarray, np.ndarray]:
    """kp, kv of armsim's servo rule at home (:func:`sim.mjcf.servo_gains`), 4 significant
    digits."""
    import mujoco

    from sim.mjcf import round4
    from sim.mjcf import servo_gains as rule

    kp, kv = rule(mujoco.MjModel.from_xml_string(xml), robot.home)
    return round4(kp), round4(kv)


def mjcf(robot: Robot, gains: tuple[np.ndarray, np.ndarray] | None = None) -> str:
    """The arm as MuJoCo Menagerie lays out an arm (module docstring)."""
    name = robot.name
    mj = ET.Element("mujoco", model=name)
    ET.SubElement(mj, "compiler", angle="radian", autolimits="true")
    ET.SubElement(mj, "option", integrator="implicitfast")
    default = ET.SubElement(ET.SubElement(mj, "default"), "default", {"class": name})
    ET.SubElement(default, "joint", axis="0 0 1")
    ET.SubElement(default, "general", gaintype="fixed", biastype="affine")
    ET.SubElement(ET.SubElement(default, "default", {"class": "visual"}), "geom",
                  contype="0", conaffinity="0", group="2", rgba="0.85 0.85 0.87 1")  # fmt: skip
    ET.SubElement(ET.SubElement(default, "default", {"class": "collision"}), "geom", group="3")
    custom = ET.SubElement(
        mj, "custom"
    )  # MJCF has no velocity limits: sim.robot_import reads these
    ET.SubElement(custom, "numeric", name="armsim_max_velocity", data=_f(robot.max_velocity))
    ET.SubElement(
        custom, "numeric", name="armsim_max_acceleration", data=_f(robot.max_acceleration)
    )
    world = ET.SubElement(mj, "worldbody")
    base = ET.SubElement(world, "body", name="base", childclass=name)
    r0 = float(robot.link_radii[0])
    ET.SubElement(base, "geom", {"class": "visual"}, type="cylinder", size=_f([1.1 * r0, 0.02]),
                  pos=_f(robot.base[:3, 3] - [0, 0, 0.02]))  # fmt: skip
    body_T = robot.body_transforms()
    geoms, masses = link_geoms(robot), inertials(robot)
    parent = base
    for i in range(robot.n):
        T = robot.base if i == 0 else body_T[i - 1]
        body = ET.SubElement(parent, "body", name=f"link{i + 1}", pos=_f(T[:3, 3]),
                             quat=_f(matrix_to_quat(T[:3, :3])), gravcomp="1")  # fmt: skip
        com, mass, I = masses[i]
        ET.SubElement(body, "inertial", pos=_f(com), mass=_f([mass]),
                      fullinertia=_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))  # fmt: skip
        joint = {"name": f"joint{i + 1}", "range": _f(robot.qlim[i])}
        if robot.armature is not None:
            joint["armature"] = _f([robot.armature[i]])
        ET.SubElement(body, "joint", joint)
        for k, (shape, G, size, collides) in enumerate(geoms[i]):
            attrs = {
                "type": shape,
                "size": _f(size),
                "pos": _f(G[:3, 3]),
                "quat": _f(matrix_to_quat(G[:3, :3])),
            }
            if collides:
                ET.SubElement(
                    body, "geom", {"class": "collision"}, name=f"link{i + 1}_collision{k}", **attrs
                )
            ET.SubElement(body, "geom", {"class": "visual"}, **attrs)
        parent = body
    tool = body_T[-1] @ robot.tool
    ET.SubElement(parent, "site", name="attachment_site", pos=_f(tool[:3, 3]),
                  quat=_f(matrix_to_quat(tool[:3, :3])), size="0.01")  # fmt: skip
    if gains is not None:
        actuator = ET.SubElement(mj, "actuator")
        for i in range(robot.n):
            kp, kv = gains[0][i], gains[1][i]
            attrs = {"name": f"actuator{i + 1}", "joint": f"joint{i + 1}", "class": name,
                     "gainprm": _f([kp]), "biasprm": _f([0, -kp, -kv]),
                     "ctrlrange": _f(robot.qlim[i] + [-0.25, 0.25])}  # fmt: skip
            # The control range is wider than the joint's: the velocity feed-forward asks a
            # little past it near a limit (sim.robot_import.CTRL_SLACK).
            if robot.force_limit is not None:
                attrs["forcerange"] = _f([-robot.force_limit[i], robot.force_limit[i]])
            ET.SubElement(actuator, "general", attrs)
        keyframe = ET.SubElement(mj, "keyframe")
        ET.SubElement(keyframe, "key", name="home", qpos=_f(robot.home), ctrl=_f(robot.home))
    ET.indent(mj)
    return (
        f"<!-- {robot.description}. Written by assets/robots/write_models.py. -->\n"
        + ET.tostring(mj, encoding="unicode")
        + "\n"
    )


def _origin(parent: ET.Element, T: np.ndarray) -> None:
    with warnings.catch_warnings():  # gimbal lock: scipy's angles still give the matrix
        warnings.simplefilter("ignore", UserWarning)
        rpy = matrix_to_rpy(T[:3, :3])
    ET.SubElement(parent, "origin", xyz=_f(T[:3, 3]), rpy=_f(rpy))


def _urdf_geometry(parent: ET.Element, shape: str, size: list[float]) -> None:
    g = ET.SubElement(parent, "geometry")
    if shape == "cylinder":
        ET.SubElement(g, "cylinder", radius=_f([size[0]]), length=_f([2 * size[1]]))
    else:  # URDF 1.0 has no capsule: ROS tools read <capsule> too, and so does sim.urdf
        ET.SubElement(g, "capsule", radius=_f([size[0]]), length=_f([2 * size[1]]))


def urdf(robot: Robot) -> str:
    """The arm as a URDF (module docstring)."""
    root = ET.Element("robot", name=robot.name)
    ET.SubElement(root, "link", name="base")
    body_T = robot.body_transforms()
    geoms, masses = link_geoms(robot), inertials(robot)
    for i in range(robot.n):
        link = ET.SubElement(root, "link", name=f"link{i + 1}")
        com, mass, I = masses[i]
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_f(com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=_f([mass]))
        ET.SubElement(inertial, "inertia", ixx=_f([I[0, 0]]), ixy=_f([I[0, 1]]), ixz=_f([I[0, 2]]),
                      iyy=_f([I[1, 1]]), iyz=_f([I[1, 2]]), izz=_f([I[2, 2]]))  # fmt: skip
        for tag in ("visual", "collision"):
            for shape, G, size, collides in geoms[i]:
                if tag == "collision" and not collides:
                    continue
                el = ET.SubElement(link, tag)
                _origin(el, G)
                _urdf_geometry(el, shape, size)
        joint = ET.SubElement(root, "joint", name=f"joint{i + 1}", type="revolute")
        _origin(joint, robot.base if i == 0 else body_T[i - 1])
        ET.SubElement(joint, "parent", link="base" if i == 0 else f"link{i}")
        ET.SubElement(joint, "child", link=f"link{i + 1}")
        ET.SubElement(joint, "axis", xyz="0 0 1")
        limit = {"lower": _f([robot.qlim[i, 0]]), "upper": _f([robot.qlim[i, 1]]),
                 "velocity": _f([robot.max_velocity[i]])}  # fmt: skip
        if robot.force_limit is not None:
            limit["effort"] = _f([robot.force_limit[i]])
        ET.SubElement(joint, "limit", limit)
    ET.SubElement(root, "link", name="tool")
    joint = ET.SubElement(root, "joint", name="tool_joint", type="fixed")
    _origin(joint, body_T[-1] @ robot.tool)
    ET.SubElement(joint, "parent", link=f"link{robot.n}")
    ET.SubElement(joint, "child", link="tool")
    ET.indent(root)
    return (
        f'<?xml version="1.0"?>\n<!-- {robot.description}. Written by assets/robots/write_models.py. -->\n'
        + ET.tostring(root, encoding="unicode")
        + "\n"
    )


def models() -> dict[Path, str]:
    """Path -> text of every file this script writes: each shipped arm's URDF and MJCF in
    ``<name>/``, and a URDF of each of the paper's arms beside their MJCF (``<name>.urdf``)."""
    from planners.arms import BUILTIN

    out = {}
    for name in SHIPPED:
        robot = read_robot_toml(HERE / name / f"{name}.toml")
        gains = servo_gains(robot, mjcf(robot))
        out[HERE / name / f"{name}.urdf"] = urdf(robot)
        out[HERE / name / f"{name}.xml"] = mjcf(robot, gains)
    for name, make in BUILTIN.items():
        out[HERE / f"{name}.urdf"] = urdf(make())
    return out


def main() -> None:
    for path, text in models().items():
        path.write_text(text)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
