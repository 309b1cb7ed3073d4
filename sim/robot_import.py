"""Robots from URDF and MJCF files, read by MuJoCo's compiler and handed to the planners as
plain arrays (:class:`planners.robots.Robot`).

Importing this module registers the readers with :func:`planners.robot_files.register_reader`
(armsim's commands import it), so ``load_robot("panda.xml")`` and ``robot = "ur5e.urdf"`` in a
scenario work. A URDF is first converted to MJCF (:mod:`sim.urdf`); then both are read the same
way, from the compiled model:

* **The chain.** The model's joints (hinges or slides, one per body, each body below the
  last) in order; at the reference pose (``qpos0``) joint i has anchor p_i and axis a_i, and
  ``X_{i-1} = Tr(p_i) R(a_i)`` (R turning z onto a_i), so the planner's joint i turns about
  z of X_{i-1} exactly as MuJoCo's hinge turns; ``F_i = X_{i-1}^-1 X_i`` and X_n is link n's
  body frame; ``offset_i = -qpos0_i``. The tool is the ``attachment_site`` site if the model
  has one, else the tool body's frame (a URDF's last fixed link, an MJCF's last link).
* **Limits.** Joint ranges are the model's; velocity and acceleration limits an MJCF's
  ``<custom><numeric name="armsim_max_velocity" data="..."/>`` (and
  ``armsim_max_acceleration``), a URDF's ``<limit velocity>``, else 1 rad/s (m/s) and 2x the
  velocity limit per second (a note; a scenario's ``[limits]`` overrides them).
* **Collision capsules** (:mod:`planners.capsules`): one per collision geom (``contype`` or
  ``conaffinity`` not 0) of each link and the bodies welded to it, the smallest capsule that
  encloses it: primitives directly, meshes by their vertices (:func:`~planners.capsules.
  enclosing_capsule`). Geoms of the base (welded to the world) are not the planner's.
* **Self pairs.** Link pairs MuJoCo never collides (parent and child, ``<exclude>``, bits that
  never meet) are the planner's excluded pairs; every other pair is checked (a note where
  their enclosing capsules nearly touch at home: the planner is then cautious there).
* **Servos.** A model's own actuators are simulated as written; one position actuator per
  joint, in joint order, is required. A model without actuators gets position servos (a
  note) of natural frequency :data:`sim.mjcf.SERVO_HZ`, critically damped at home.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from planners.capsules import LinkCapsule, enclosing_capsule, primitive_capsule
from planners.choices import PlannerSettings
from planners.collision import CollisionModel, segment_segment_distance
from planners.errors import RobotFileError
from planners.robot_files import register_reader
from planners.robots import Robot, _axis_frame, frozen
from sim.mjcf import SERVO_HZ, servo_gains
from sim.urdf import convert_urdf

DEFAULT_VELOCITY = 1.0  # [rad/s or m/s] when the file gives none
ACCELERATION_PER_VELOCITY = 2.0  # [1/s] max acceleration = this x max velocity
SITE = "attachment_site"
CTRL_SLACK = 0.25  # [rad or m] an added servo's control range past its joint's range
_GEOM_SHAPES = {
    mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
    mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule",
    mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder",
    mujoco.mjtGeom.mjGEOM_BOX: "box",
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: "ellipsoid",
}


def _compile(path: Path, xml: str | None = None) -> mujoco.MjModel:
    try:
        if xml is None:
            return mujoco.MjModel.from_xml_path(str(path))
        return mujoco.MjModel.from_xml_string(xml)
    except (ValueError, mujoco.FatalError) as exc:
        first = str(exc).strip().splitlines()
        raise RobotFileError(f"{path}: MuJoCo cannot compile it: {' '.join(first)[:300]}") from None


def _transform(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(mat).reshape(3, 3)
    T[:3, 3] = pos
    return T


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _chain_joints(model: mujoco.MjModel, path: Path) -> np.ndarray:
    """The joint ids (n,), checked to form one serial chain of hinges and slides."""
    types = model.jnt_type
    arm_types = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    bad = [j for j in range(model.njnt) if int(types[j]) not in arm_types]
    if bad:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, bad[0]) or f"#{bad[0]}"
        raise RobotFileError(
            f"{path}: joint {name!r} is not a hinge or a slide; an arm has only those"
        )
    if model.njnt == 0:
        raise RobotFileError(f"{path}: the model has no joints")
    joints = np.arange(model.njnt)
    bodies = model.jnt_bodyid[joints]
    if len(set(bodies.tolist())) != len(bodies):
        raise RobotFileError(f"{path}: a body has more than one joint; an arm has one per link")
    for i in range(1, len(joints)):
        b = bodies[i]
        while b not in (0, bodies[i - 1]):
            b = model.body_parentid[b]
        if b != bodies[i - 1]:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joints[i]) or f"#{i}"
            raise RobotFileError(
                f"{path}: joint {name!r} is not below the joint before it: the model is not one "
                "serial chain (remove grippers' fingers or other branches)"
            )
    return joints


def _capsules(model, data, bodies, X, path, notes) -> list[LinkCapsule]:
    """Enclosing capsules of every collision geom of each link (module docstring)."""
    link_of_body = {int(b): i + 1 for i, b in enumerate(bodies)}
    caps = []
    for g in range(model.ngeom):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        link = link_of_body.get(int(model.body_weldid[model.geom_bodyid[g]]))
        if link is None:
            continue
        kind = mujoco.mjtGeom(int(model.geom_type[g]))
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            m = model.geom_dataid[g]
            verts = model.mesh_vert[
                model.mesh_vertadr[m] : model.mesh_vertadr[m] + model.mesh_vertnum[m]
            ]
            a, b, r = enclosing_capsule(verts)
        elif kind in _GEOM_SHAPES:
            a, b, r = primitive_capsule(_GEOM_SHAPES[kind], model.geom_size[g])
        else:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
            notes.append(
                f"geom {name!r} ({mujoco.mjtGeom(kind).name}) has no capsule: not planned around"
            )
            continue
        G = _transform(data.geom_xpos[g], data.geom_xmat[g])
        ends = [G[:3, :3] @ p + G[:3, 3] for p in (a, b)]  # world, at the reference pose
        in_x = [_inv(X[link])[:3] @ np.append(p, 1.0) for p in ends]
        body = _transform(data.xpos[bodies[link - 1]], data.xmat[bodies[link - 1]])
        in_body = [_inv(body)[:3] @ np.append(p, 1.0) for p in ends]
        label = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        caps.append(LinkCapsule(
            link, label, float(r), tuple(map(float, in_body[0])), tuple(map(float, in_body[1])),
            (link, link), (tuple(map(float, in_x[0])), tuple(map(float, in_x[1]))),
        ))  # fmt: skip
    return caps


def link_inertias_of(model, data, bodies, X) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per link, the bodies welded to its joint's body taken together: mass (n,) [kg], COM
    (n, 3) in X_i and the inertia (n, 3, 3) about it in X_i's axes (at the reference pose)."""
    n = len(bodies)
    mass, com, inertia = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    weld = model.body_weldid
    for i, b in enumerate(bodies):
        members = np.flatnonzero(weld == b)
        m = model.body_mass[members]
        total = float(m.sum())
        c = (m[:, None] * data.xipos[members]).sum(axis=0) / max(total, 1e-300)
        I = np.zeros((3, 3))
        for k, body in enumerate(members):
            Rb = data.ximat[body].reshape(3, 3)
            d = data.xipos[body] - c
            I += Rb @ np.diag(model.body_inertia[body]) @ Rb.T + m[k] * (
                d @ d * np.eye(3) - np.outer(d, d)
            )
        Rx = X[i + 1, :3, :3]
        mass[i], com[i] = total, Rx.T @ (c - X[i + 1, :3, 3])
        inertia[i] = Rx.T @ I @ Rx
    return mass, com, inertia


def _never_collide(model: mujoco.MjModel, bodies: np.ndarray) -> list[tuple[int, int]]:
    """1-based link pairs MuJoCo never collides: parent and child, excluded, or bits apart."""
    weld = model.body_weldid
    excluded = set(model.exclude_signature.tolist()) if model.nexclude else set()
    geoms = [np.flatnonzero((weld[model.geom_bodyid] == b) & ((model.geom_contype | model.geom_conaffinity) > 0))
             for b in bodies]  # fmt: skip
    pairs = []
    filterparent = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    for i in range(len(bodies)):
        for j in range(i + 1, len(bodies)):
            bi, bj = int(bodies[i]), int(bodies[j])
            parent = filterparent and int(weld[model.body_parentid[bj]]) == bi
            signature = (min(bi, bj) << 16) + max(bi, bj)
            ct, ca = model.geom_contype, model.geom_conaffinity
            bits = any(
                (ct[a] & ca[b]) or (ct[b] & ca[a])
                for a in geoms[i] for b in geoms[j]
            )  # fmt: skip
            if parent or signature in excluded or not bits:
                pairs.append((i + 1, j + 1))
    return pairs


def robot_from_model(
    model: mujoco.MjModel,
    path: Path,
    name: str,
    *,
    tool_body: str | None = None,
    velocity: np.ndarray | None = None,
    model_xml: str | None = None,
    notes: list[str] | None = None,
) -> Robot:
    """The planners' :class:`Robot` of a compiled arm (module docstring). ``path``: the file
    it came from (for messages and ``Robot.model_file``); ``velocity``: per-joint limits the
    file gave (NaN: none); ``model_xml``: the MJCF text when it was converted."""
    notes = list(notes or [])
    joints = _chain_joints(model, path)
    n = len(joints)
    bodies = model.jnt_bodyid[joints]
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    X = np.empty((n + 1, 4, 4))
    for i, j in enumerate(joints):
        X[i] = _transform(data.xanchor[j], _axis_frame(data.xaxis[j]))
    X[n] = _transform(data.xpos[bodies[-1]], data.xmat[bodies[-1]])
    fixed = np.stack([_inv(X[i]) @ X[i + 1] for i in range(n)])
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, SITE)
    if site >= 0:
        tool_world = _transform(data.site_xpos[site], data.site_xmat[site])
    else:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool_body) if tool_body else -1
        if b < 0:
            b = int(bodies[-1])
            label = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
            notes.append(f"no site named {SITE!r}: the tool is body {label!r}'s frame")
        tool_world = _transform(data.xpos[b], data.xmat[b])
    prismatic = model.jnt_type[joints] == int(mujoco.mjtJoint.mjJNT_SLIDE)
    qlim = model.jnt_range[joints].copy()
    unlimited = ~model.jnt_limited[joints].astype(bool)
    if unlimited.any():
        qlim[unlimited] = [-2 * math.pi, 2 * math.pi]
        notes.append(
            f"joints {np.flatnonzero(unlimited) + 1} have no range: planned within [-2 pi, 2 pi]"
        )
    vel = _custom(model, "armsim_max_velocity", n, path)
    if velocity is not None:
        vel = np.where(np.isnan(vel), np.asarray(velocity, dtype=float), vel)
    if np.isnan(vel).any():
        notes.append(
            f"no velocity limit for joints {np.flatnonzero(np.isnan(vel)) + 1}: {DEFAULT_VELOCITY} assumed"
        )
        vel = np.where(np.isnan(vel), DEFAULT_VELOCITY, vel)
    acc = _custom(model, "armsim_max_acceleration", n, path)
    if np.isnan(acc).any():
        notes.append(
            f"no acceleration limits: {ACCELERATION_PER_VELOCITY} x the velocity limits per second"
        )
        acc = np.where(np.isnan(acc), ACCELERATION_PER_VELOCITY * vel, acc)
    home = _home(model, qlim)
    labels = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{k + 1}"
                   for k, j in enumerate(joints))  # fmt: skip
    links = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"link{k + 1}"
                  for k, b in enumerate(bodies))  # fmt: skip
    caps = _capsules(model, data, bodies, X, path, notes)
    radii = np.array(
        [max([c.radius for c in caps if c.link == i + 1], default=0.03) for i in range(n)]
    )
    force = None
    if model.nu == n and model.actuator_forcelimited.all():
        force = frozen(np.abs(model.actuator_forcerange).max(axis=1))
    mass, com, inertia = link_inertias_of(model, data, bodies, X)
    robot = Robot(
        name=name, qlim=frozen(qlim), max_velocity=frozen(vel),
        max_acceleration=frozen(acc), link_radii=frozen(radii),
        fixed=frozen(fixed), joint_offset=frozen(-model.qpos0[model.jnt_qposadr[joints]]),
        prismatic=prismatic, base=frozen(X[0]), tool=frozen(_inv(X[n]) @ tool_world),
        configurations={"home": frozen(home)}, link_mass=frozen(mass), link_com=frozen(com),
        link_inertia=frozen(inertia),
        armature=frozen(model.dof_armature[model.jnt_dofadr[joints]]),
        damping=frozen(model.dof_damping[model.jnt_dofadr[joints]]), force_limit=force,
        gravcomp=frozen(model.body_gravcomp[bodies]), capsules=tuple(caps),
        excluded_pairs=tuple(_never_collide(model, bodies)), joint_labels=labels,
        link_labels=links, model_file=str(Path(path).resolve()), model_xml=model_xml,
        description=f"read from {path}",
    )  # fmt: skip
    robot.prismatic.setflags(write=False)
    return _note_close_at_home(robot, notes)


def _custom(model: mujoco.MjModel, name: str, n: int, path: Path) -> np.ndarray:
    """A ``<custom><numeric name=... data="n values"/></custom>`` (all NaN when absent)."""
    k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if k < 0:
        return np.full(n, np.nan)
    adr, size = model.numeric_adr[k], model.numeric_size[k]
    values = model.numeric_data[adr : adr + size].copy()
    if size != n or not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise RobotFileError(
            f"{path}: custom numeric {name!r}: expected {n} values > 0, got {values.tolist()}"
        )
    return values


def _home(model: mujoco.MjModel, qlim: np.ndarray) -> np.ndarray:
    """The ``home`` keyframe, else 0 where inside the range and the range's middle elsewhere."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        q = model.key_qpos[key].copy()
    else:
        q = np.where((qlim[:, 0] < 0) & (qlim[:, 1] > 0), 0.0, qlim.mean(axis=1))
    return np.clip(q, qlim[:, 0], qlim[:, 1])


def _note_close_at_home(robot: Robot, notes: list[str]) -> Robot:
    """Every link pair MuJoCo collides is checked by the planner too; where their enclosing
    capsules come within the self margin at home, a note says that configurations near home
    may be refused. (Excluding such pairs, as a first version did, let a Panda read from its
    URDF plan its links 5 and 7 into each other in 11 of 52 generated scenes.)"""
    from dataclasses import replace

    cm = CollisionModel.make(robot, (), floor=False)
    pairs = cm.self_pairs
    if pairs.size:
        p0, p1, r = cm.capsule_segments(robot.home)
        a, b = pairs[:, 0], pairs[:, 1]
        d = segment_segment_distance(p0[0, a], p1[0, a], p0[0, b], p1[0, b]) - r[a] - r[b]
        close = sorted({(int(cm.cap_links[i]), int(cm.cap_links[j]))
                        for i, j in pairs[d < PlannerSettings().self_margin]})  # fmt: skip
        if close:
            notes.append(
                f"link pairs {close} nearly touch at home as enclosing capsules: configurations "
                "near home may be refused"
            )
    return replace(robot, notes=tuple(notes))


def read_mjcf(path: Path) -> Robot:
    """A robot from an MJCF file, simulated as written (module docstring)."""
    path = Path(path)
    model = _compile(path)
    root = ET.parse(path).getroot()
    name = root.get("model") or path.stem
    name = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    if model.nu and model.nu != model.njnt:
        raise RobotFileError(
            f"{path}: {model.nu} actuators for {model.njnt} joints; give one per joint or none"
        )
    if model.nu:
        trn = model.actuator_trnid[:, 0]
        if not np.array_equal(trn, np.arange(model.njnt)) or np.any(
            model.actuator_trntype != int(mujoco.mjtTrn.mjTRN_JOINT)
        ):
            raise RobotFileError(f"{path}: actuator k must drive joint k, in the joints' order")
        kp = model.actuator_gainprm[:, 0]
        if np.any(kp <= 0) or not np.allclose(model.actuator_biasprm[:, 1], -kp):
            raise RobotFileError(
                f"{path}: the actuators must be position servos (gain kp, bias -kp q - kv qd)"
            )
        notes = []
    else:
        notes = [
            f"no actuators: position servos of {SERVO_HZ:g} Hz, critically damped at home, added"
        ]
    return robot_from_model(model, path, name, notes=notes)


def servo_actuators(model: mujoco.MjModel, force_limit: np.ndarray | None = None) -> str:
    """An ``<actuator>`` element (MJCF text) of one position servo per joint of ``model``:
    ``kp = M_jj w^2``, ``kv = 2 M_jj w`` at home (w = 2 pi SERVO_HZ, as :mod:`sim.mjcf`'s),
    with ``force_limit`` (n,) [N m] as the force range where given (not NaN). The control
    range is the joint's widened by CTRL_SLACK: the velocity feed-forward (:mod:`sim.simulate`,
    (kv/kp) qd = 2 qd / w, 0.1 rad at pi rad/s) asks a little past a joint's range while the
    joint stays inside it, and a target clipped there drops the feed-forward."""
    home = _home(model, np.where(model.jnt_limited[:, None].astype(bool), model.jnt_range,
                                 [-2 * math.pi, 2 * math.pi]))  # fmt: skip
    kp, kv = servo_gains(model, home)
    lines = ["<actuator>"]
    for j in range(model.njnt):
        dof = model.jnt_dofadr[j]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        if not name:
            raise RobotFileError(f"joint #{j} has no name: a servo added to it needs one")
        f = lambda x: repr(float(x))  # noqa: E731
        attrs = f'name="servo_{name}" joint="{name}" kp="{f(kp[dof])}" kv="{f(kv[dof])}"'
        if model.jnt_limited[j]:
            lo, hi = model.jnt_range[j] + [-CTRL_SLACK, CTRL_SLACK]
            attrs += f' ctrlrange="{f(lo)} {f(hi)}"'
        if force_limit is not None and np.isfinite(force_limit[j]) and force_limit[j] > 0:
            attrs += f' forcerange="{f(-force_limit[j])} {f(force_limit[j])}"'
        lines.append(f"  <position {attrs}/>")
    lines.append("</actuator>")
    return "\n".join(lines)


def read_urdf(path: Path) -> Robot:
    """A robot from a URDF, converted to MJCF (:mod:`sim.urdf`) with position servos."""
    path = Path(path)
    converted = convert_urdf(path)
    model = _compile(path, converted.xml)
    if (
        list(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt))
        != converted.joints
    ):
        raise RobotFileError(f"{path}: the converted model's joints differ from the URDF's chain")
    xml = converted.xml.replace(
        "</mujoco>", servo_actuators(model, converted.effort) + "\n</mujoco>"
    )
    model = _compile(path, xml)
    return robot_from_model(
        model, path, converted.name, tool_body=converted.tool_body, velocity=converted.velocity,
        model_xml=xml, notes=converted.notes,
    )  # fmt: skip


register_reader((".xml",), read_mjcf)
register_reader((".urdf",), read_urdf)
