"""MJCF models of DH arms, built in code with dm_control's ``mjcf`` (MuJoCo Menagerie conventions).

dm_control's writer keeps 17 significant digits (``MjSpec.to_xml`` keeps 6), so a model loaded
from the written file has exactly the DH geometry.

Body tree: ``link1`` sits at ``robot.base``; ``link(i+1)`` sits in ``link i`` at
``Rz(offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; each link's hinge turns about its body z axis, so
link i's body frame is DH frame i-1 turned by q_i, and ``attachment_site`` (in the last link)
is the tool frame. This makes MuJoCo's kinematics equal to :func:`planners.fkine` exactly.

Collision bits (so contacts can be told apart by geom, and link 1 may stand on the floor), from
:mod:`planners.geometry`, which the planner's collision model reads too:

=================  =======  ===========
geom               contype  conaffinity
=================  =======  ===========
robot collision    1        7 (robot, floor, obstacles)
link1 collision    1        5 (robot, obstacles; it is bolted to the floor)
floor              2        0
obstacle_<k>       4        0
visual (group 2)   0        0
=================  =======  ===========

Servos: ``position`` actuators with ``kp = M_jj w^2`` and ``kv = 2 zeta M_jj w`` where M_jj is the
joint-space inertia (armature included) at ``home``, ``w = 2 pi SERVO_HZ`` and ``zeta = 1``:
every joint is a critically damped 2nd-order servo of natural frequency SERVO_HZ. Gravity is
compensated on every link (``gravcomp="1"``, a counterbalance), so the servos need no steady
error to hold the arm. Timestep 1 ms, ``implicitfast`` integrator.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from planners.dynamics import link_inertias
from planners.geometry import (
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    arm_capsules,
    excluded_link_pairs,
    link_collision_bits,
)
from planners.robots import Robot
from planners.transforms import matrix_to_quat

TIMESTEP = 0.001  # [s]
SERVO_HZ = 10.0  # servo natural frequency [Hz]
SERVO_DAMPING_RATIO = 1.0
ASSETS = Path(__file__).resolve().parent.parent / "assets"

LINK_RGBA = ((0.80, 0.80, 0.82, 1.0), (0.95, 0.55, 0.15, 1.0))
JOINT_RGBA = (0.15, 0.15, 0.18, 1.0)


def _fmt(x) -> list[float]:
    return [0.0 if abs(float(v)) < 1e-15 else float(v) for v in np.ravel(x)]


def link_body_name(link: int) -> str:
    """The MJCF body of 1-based link ``link`` (its joint turns it)."""
    return f"link{link}"


def _add_robot(root: mjcf.RootElement, robot: Robot) -> None:
    main = root.default.add("default", dclass=robot.name)
    main.joint.set_attributes(type="hinge", axis=[0, 0, 1])
    visual = main.add("default", dclass="visual")
    visual.geom.set_attributes(contype=0, conaffinity=0, group=2, mass=0)
    collision = main.add("default", dclass="collision")
    collision.geom.set_attributes(
        type="capsule",
        group=3,
        contype=ROBOT_CONTYPE,
        conaffinity=ROBOT_CONAFFINITY,
        density=robot.density,
        rgba=[0.3, 0.5, 0.9, 0.4],
    )

    caps = arm_capsules(robot)
    # Link i+1's body frame in link i's (link i's joint turns the body): the same chain the
    # planner's kinematics use (Rz(offset_i) F_i, for a DH link A_i at q_i = 0).
    fixed = robot.body_transforms()
    parent = root.worldbody
    for i in range(robot.n):
        T_parent = robot.base if i == 0 else fixed[i - 1]
        body = parent.add(
            "body",
            name=link_body_name(i + 1),
            pos=_fmt(T_parent[:3, 3]),
            quat=_fmt(matrix_to_quat(T_parent[:3, :3])),
            gravcomp=1,
        )
        if i == 0:
            body.childclass = robot.name
        arm = 0.0 if robot.armature is None else float(robot.armature[i])
        body.add("joint", name=robot.joint_names[i], range=_fmt(robot.qlim[i]), armature=arm)
        r = float(robot.link_radii[i])
        body.add(
            "geom",
            dclass=visual,
            name=f"link{i + 1}_motor",
            type="cylinder",
            size=[1.15 * r, 1.15 * r],
            rgba=JOINT_RGBA,
        )
        for cap in (c for c in caps if c.link == i + 1):
            fromto = _fmt([*cap.local_from, *cap.local_to])
            body.add(
                "geom",
                dclass=collision,
                name=f"{cap.name}_collision",
                fromto=fromto,
                size=[cap.radius],
                conaffinity=None
                if link_collision_bits(i + 1)[1] == ROBOT_CONAFFINITY
                else link_collision_bits(i + 1)[1],
            )
            body.add(
                "geom",
                dclass=visual,
                name=f"{cap.name}_visual",
                type="capsule",
                fromto=fromto,
                size=[cap.radius],
                rgba=LINK_RGBA[i % 2],
            )
        if robot.link_mass is not None:
            T_i = fixed[i]
            # The numbers planners.dynamics computes with: MuJoCo needs a positive mass on a
            # moving body (the toolbox's m1 = 0 becomes 1 g) and a physical inertia.
            mass, com, inertia = link_inertias(robot)
            I = inertia[i]
            if np.count_nonzero(I - np.diag(np.diag(I))):  # a full tensor, in the body's axes
                Ib = T_i[:3, :3] @ I @ T_i[:3, :3].T
                shape = {
                    "fullinertia": _fmt(
                        [Ib[0, 0], Ib[1, 1], Ib[2, 2], Ib[0, 1], Ib[0, 2], Ib[1, 2]]
                    )
                }
            else:
                shape = {"quat": _fmt(matrix_to_quat(T_i[:3, :3])), "diaginertia": _fmt(np.diag(I))}
            body.add(
                "inertial",
                pos=_fmt(T_i[:3, :3] @ com[i] + T_i[:3, 3]),
                mass=float(mass[i]),
                **shape,
            )
        elif not any(c.link == i + 1 for c in caps):
            # A pure wrist link has no capsule to take mass from: a small sphere's worth.
            mass = float(robot.density * 4.0 / 3.0 * math.pi * r**3)
            body.add("inertial", pos=[0, 0, 0], mass=mass, diaginertia=[0.4 * mass * r * r] * 3)
        parent = body
    T_tool = fixed[robot.n - 1] @ robot.tool
    parent.add(
        "site",
        name="attachment_site",
        pos=_fmt(T_tool[:3, 3]),
        quat=_fmt(matrix_to_quat(T_tool[:3, :3])),
        size=[0.01],
        group=5,
    )
    parent.add(
        "geom",
        dclass=visual,
        name="tool_visual",
        type="sphere",
        pos=_fmt(T_tool[:3, 3]),
        size=[0.6 * float(robot.link_radii[-1])],
        rgba=[0.1, 0.7, 0.3, 1.0],
    )
    for i, j in excluded_link_pairs(robot):  # the planner keeps every other pair apart
        root.contact.add("exclude", body1=f"link{i}", body2=f"link{j}")


def servo_gains(model: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """kp [N m/rad] and kv [N m s/rad] per dof (unrounded) of a SERVO_HZ servo with damping
    ratio SERVO_DAMPING_RATIO on the joint-space inertia (armature included) at ``q``: the one
    servo rule of the generated models, the shipped ones and the servos added to an import."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    w = 2.0 * math.pi * SERVO_HZ
    m_jj = np.diag(M)
    return m_jj * w * w, 2.0 * SERVO_DAMPING_RATIO * m_jj * w


def round4(x: np.ndarray) -> np.ndarray:
    """To 4 significant digits (the gains as written into a model file)."""
    return np.vectorize(lambda v: float(f"{v:.4g}"))(x)


def _servo_gains(root: mjcf.RootElement, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """kp [N m/rad] and kv [N m s/rad] per joint from the joint-space inertia at home."""
    kp, kv = servo_gains(mujoco.MjModel.from_xml_string(root.to_xml_string()), robot.home)
    return round4(kp), round4(kv)


def robot_root(robot: Robot) -> mjcf.RootElement:
    """The arm alone (Menagerie's ``<robot>.xml``): bodies, joints, geoms, servos, home key."""
    root = mjcf.RootElement(model=robot.name)
    root.compiler.set_attributes(angle="radian", autolimits=True)
    root.option.set_attributes(timestep=TIMESTEP, integrator="implicitfast")
    # MJCF has no velocity limits: written where sim.robot_import reads them back.
    root.custom.add("numeric", name="armsim_max_velocity", data=_fmt(robot.max_velocity))
    root.custom.add("numeric", name="armsim_max_acceleration", data=_fmt(robot.max_acceleration))
    _add_robot(root, robot)
    kp, kv = _servo_gains(root, robot)
    for i in range(robot.n):
        root.actuator.add(
            "position",
            name=f"actuator{i + 1}",
            joint=robot.joint_names[i],
            kp=kp[i],
            kv=kv[i],
            ctrlrange=_fmt(robot.qlim[i]),
            forcerange=None
            if robot.force_limit is None
            else [-robot.force_limit[i], robot.force_limit[i]],
        )
    home = _fmt(robot.home)
    root.keyframe.add("key", name="home", qpos=home, ctrl=home)
    return root


_FLOAT = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?")


def to_xml(root: mjcf.RootElement) -> str:
    """MJCF text in which every float round-trips exactly (shortest repr of the 17-digit value)."""
    text = root.to_xml_string(precision=17)
    return _FLOAT.sub(lambda m: repr(float(m.group())), text)


_ROBOT_XML: dict[str, str] = {}  # robot_xml's texts by Robot.digest, the last few arms


def robot_xml(robot: Robot) -> str:
    """MJCF text of :func:`robot_root`, kept per process by the arm's content
    (:attr:`Robot.digest`): building it with dm_control takes 20-40 ms, which every run of a
    sweep paid for the same arm again."""
    key = robot.digest
    text = _ROBOT_XML.get(key)
    if text is None:
        text = to_xml(robot_root(robot))
        if len(_ROBOT_XML) >= 16:
            _ROBOT_XML.pop(next(iter(_ROBOT_XML)))
        _ROBOT_XML[key] = text
    return text


def asset_path(robot_name: str) -> Path:
    """Where the committed MJCF of a built-in robot lives."""
    return ASSETS / "robots" / f"{robot_name}.xml"
