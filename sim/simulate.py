"""Run a planned :class:`~planners.trajectory.Trajectory` in MuJoCo under the position servos.

:class:`Simulator` is the one door to physics: it alone steps ``MjData`` on the scene's
``MjModel`` (the renderer draws recorded states on its own copy of the model). Control: every physics step
(1 ms, so the control rate is 1 kHz) the servo target is the reference, with velocity
feed-forward by default: a position actuator applies ``kp (ctrl - q) - kv qd``, so
``ctrl = q_ref + (kv / kp) qd_ref`` gives ``kp (q_ref - q) + kv (qd_ref - qd)``, a PD servo on
the reference position and velocity (clipped to ``ctrlrange``).

Recorded per step (all at the state the step started from): time, qpos, qvel, qacc (MuJoCo's,
from that step's forward pass), the reference, ctrl, actuator forces, the tool site position,
and every active contact, classified as robot-obstacle (which link, which obstacle),
robot-floor or robot-self, with its penetration depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from planners.dynamics import LinkBodies, inverse_dynamics
from planners.errors import SimulationError
from planners.kernels import as_input
from planners.kernels.chain import all_frames
from planners.robots import Robot
from planners.trajectory import Trajectory
from planners.validity import range_violation
from sim.robot_import import link_inertias_of
from sim.scene import SceneGeoms

ROBOT_OBSTACLE, ROBOT_FLOOR, ROBOT_SELF, OTHER = 0, 1, 2, 3
CONTACT_KINDS = ("robot-obstacle", "robot-floor", "robot-self", "other")


@dataclass(frozen=True, eq=False)
class ContactLog:
    """Every contact of the run (one row per contact per step).

    ``step`` (C,) int, ``time`` (C,) [s], ``kind`` (C,) int (index into CONTACT_KINDS),
    ``link`` (C,) 1-based robot link (for self contacts: the lower link), ``other_link`` (C,)
    (self contacts; else 0), ``obstacle`` (C,) obstacle index (-1 if none), ``depth`` (C,)
    penetration [m] (= -dist, > 0 overlapping).
    """

    step: np.ndarray
    time: np.ndarray
    kind: np.ndarray
    link: np.ndarray
    other_link: np.ndarray
    obstacle: np.ndarray
    depth: np.ndarray

    def of_kind(self, kind: int) -> np.ndarray:
        return self.kind == kind

    def summary(
        self, kind: int = ROBOT_OBSTACLE, obstacle_names=(), end_time: float = math.inf
    ) -> dict:
        """Counts, first contact and max penetration of one kind of contact up to end_time [s]."""
        sel = (self.kind == kind) & (self.time <= end_time + 1e-12)
        out = {
            "count": int(sel.sum()),
            "steps": int(np.unique(self.step[sel]).size),
            "first_time": None,
            "first_link": None,
            "first_obstacle": None,
            "max_penetration": 0.0,
        }
        if out["count"]:
            i = int(np.flatnonzero(sel)[0])
            out["first_time"] = float(self.time[i])
            out["first_link"] = f"link{int(self.link[i])}"
            if self.obstacle[i] >= 0:
                names = list(obstacle_names)
                k = int(self.obstacle[i])
                out["first_obstacle"] = names[k] if k < len(names) else f"obstacle_{k}"
            elif kind == ROBOT_SELF:
                out["first_obstacle"] = f"link{int(self.other_link[i])}"
            out["max_penetration"] = float(max(0.0, self.depth[sel].max()))
        return out


@dataclass(frozen=True, eq=False)
class SimResult:
    """A simulated run; arrays (N, n) unless said otherwise; ``t`` (N,) [s]."""

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray  # MuJoCo's d.qacc of each step's forward pass
    qdd: np.ndarray  # realised acceleration (qvel[k+1] - qvel[k]) / dt (the tracked one)
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    ctrl: np.ndarray
    actuator_force: np.ndarray
    ee: np.ndarray  # (N, 3) attachment_site position [m]
    contacts: ContactLog
    duration: float  # trajectory duration [s] (the run may settle longer)
    timestep: float
    kp: np.ndarray  # (n,) servo stiffness [N m / rad]
    force_limit: np.ndarray  # (n,) the actuators' force limits [N m] (inf: unlimited)
    reference_torque: np.ndarray  # (N, n) inverse dynamics of the reference, gravity compensated


_RNEA_BLOCK = 20_000  # samples per call of the recursion (its arrays: ~1 kB a sample)


def model_bodies(model: mujoco.MjModel, robot: Robot) -> LinkBodies | None:
    """Each link's mass, COM and inertia as the compiled model has them (every body welded to
    the link's joint body merged into it), in the planner's frame X_i (read at ``home``, where
    the link's bodies and X_i are placed by MuJoCo and by the planner's chain), with the model's
    gravcomp, armature and damping: what ``mj_inverse`` computes with, for
    :func:`planners.dynamics.inverse_dynamics`. None where the recursion does not cover the
    model: a joint other than one hinge or slide per body, springs, tendons, fluid forces,
    gravity compensated through actuators, passive forces or gravity switched off, or bodies of
    one link with different gravcomp."""
    n = robot.n
    joint_body = model.jnt_bodyid
    if (model.njnt != n or model.nv != n or model.ntendon
            or len(set(joint_body.tolist())) != n
            or not np.all(np.isin(model.jnt_type, [mujoco.mjtJoint.mjJNT_HINGE,
                                                     mujoco.mjtJoint.mjJNT_SLIDE]))
            or np.any(model.jnt_stiffness) or np.any(getattr(model, "jnt_actgravcomp", 0))
            or model.opt.density or model.opt.viscosity
            or model.opt.disableflags & (mujoco.mjtDisableBit.mjDSBL_GRAVITY
                                         | mujoco.mjtDisableBit.mjDSBL_SPRING
                                         | mujoco.mjtDisableBit.mjDSBL_DAMPER)):  # fmt: skip
        return None
    weld = model.body_weldid
    gravcomp = np.empty(n)
    for i in range(n):
        bodies = np.flatnonzero(weld == weld[joint_body[i]])
        if np.ptp(model.body_gravcomp[bodies]) > 0 or model.body_mass[bodies].sum() <= 0:
            return None
        gravcomp[i] = model.body_gravcomp[bodies[0]]
    data = mujoco.MjData(model)
    data.qpos[:] = robot.home
    mujoco.mj_kinematics(model, data)
    X = all_frames(robot.chain, as_input(np.asarray(robot.home, float)[None]))[0]  # (n + 1, 4, 4)
    mass, com, inertia = link_inertias_of(model, data, weld[joint_body], X)
    return LinkBodies(mass, com, inertia, gravcomp, model.dof_armature.copy(),
                      model.dof_damping.copy())  # fmt: skip


class Simulator:
    """A compiled scene and its data: the only place that steps MuJoCo.

    Args:
        model: the compiled scene (see :func:`sim.scene.scene_model`).
        robot: the robot it was built from (joint order = MJCF joint order).
    """

    def __init__(self, model: mujoco.MjModel, robot: Robot):
        self.model = model
        self.data = mujoco.MjData(model)
        self.robot = robot
        n = robot.n
        if model.nu != n or model.nq != n:
            raise SimulationError(
                f"scene has nq={model.nq}, nu={model.nu}; {robot.name} has {n} joints"
            )
        self.kp = model.actuator_gainprm[:, 0].copy()
        self.kv = -model.actuator_biasprm[:, 2].copy()
        limited = model.actuator_forcelimited.astype(bool)
        self.force_limit = np.where(limited, np.abs(model.actuator_forcerange).max(axis=1), np.inf)
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "attachment_site")
        self.site = site if site >= 0 else None
        # Without the site (an imported arm): link n's body frame is X_n, the tool robot.tool.
        self.tool_body = int(model.jnt_bodyid[n - 1])
        self.speed_bound = np.maximum(25.0 * np.asarray(robot.max_velocity, float), 50.0)
        self.geoms = SceneGeoms.of(model)
        self.bodies = model_bodies(model, robot)

    def run(self, traj: Trajectory, *, feedforward: bool = True, settle: float = 0.3) -> SimResult:
        """Simulate the trajectory from rest at its start, then hold the end for ``settle`` [s].

        Raises SimulationError on NaN or any MuJoCo warning (e.g. bad qacc), naming the time.
        """
        m, d = self.model, self.data
        dt = m.opt.timestep
        N = int(math.ceil((traj.duration + settle) / dt)) + 1
        t = np.arange(N) * dt
        q_ref, qd_ref, qdd_ref = traj.at(t)
        after = t > traj.duration
        qd_ref[after] = 0.0
        qdd_ref[after] = 0.0
        ctrl = q_ref + (self.kv / self.kp) * qd_ref if feedforward else q_ref.copy()
        limited = m.actuator_ctrllimited.astype(bool)
        lo = np.where(limited, m.actuator_ctrlrange[:, 0], -np.inf)
        hi = np.where(limited, m.actuator_ctrlrange[:, 1], np.inf)
        ctrl = np.clip(ctrl, lo, hi)

        mujoco.mj_resetData(m, d)
        d.qpos[:] = q_ref[0]
        d.ctrl[:] = ctrl[0]
        mujoco.mj_forward(m, d)
        n = self.robot.n
        qpos, qvel, qacc, force = (np.empty((N, n)) for _ in range(4))
        ee = np.empty((N, 3))
        c_step, c_g1, c_g2, c_dist = [], [], [], []
        # The loop's names bound once (MjData's arrays are views that MuJoCo updates in place):
        # a step's Python bookkeeping is about as long as mj_step itself.
        step, copyto = mujoco.mj_step, np.copyto
        d_qpos, d_qvel, d_qacc, d_force, d_ctrl = d.qpos, d.qvel, d.qacc, d.actuator_force, d.ctrl
        site = None if self.site is None else d.site_xpos[self.site]
        for k in range(N):
            qpos[k] = d_qpos
            qvel[k] = d_qvel
            ee[k] = site if site is not None else self._tool_position()
            copyto(d_ctrl, ctrl[k])
            step(m, d)
            qacc[k] = d_qacc
            force[k] = d_force
            if d.ncon:
                geoms = d.contact.geom
                c_step.append(np.full(d.ncon, k))
                c_g1.append(geoms[:, 0].copy())
                c_g2.append(geoms[:, 1].copy())
                c_dist.append(d.contact.dist.copy())
            if k % 100 == 0 or k == N - 1:
                self._check(k * dt)
        contacts = self._contact_log(c_step, c_g1, c_g2, c_dist, dt)
        tau_ref = self._reference_torque(q_ref, qd_ref, qdd_ref)
        # With the implicit integrator the velocity update includes the servo damping
        # implicitly, so MuJoCo's qacc (explicit) differs from the acceleration the arm really
        # had; the realised one is what "tracked acceleration" means here.
        qdd = np.empty_like(qvel)
        qdd[:-1] = np.diff(qvel, axis=0) / dt
        qdd[-1] = (d.qvel - qvel[-1]) / dt
        return SimResult(
            t,
            qpos,
            qvel,
            qacc,
            qdd,
            q_ref,
            qd_ref,
            qdd_ref,
            ctrl,
            force,
            ee,
            contacts,
            traj.duration,
            dt,
            self.kp,
            self.force_limit,
            tau_ref,
        )

    def _tool_position(self) -> np.ndarray:
        d = self.data
        if self.site is not None:
            return d.site_xpos[self.site]
        R = d.xmat[self.tool_body].reshape(3, 3)
        return d.xpos[self.tool_body] + R @ self.robot.tool[:3, 3]

    def _reference_torque(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques (N, n) [N m] the reference itself needs, M(q) qdd + c(q, qd) (gravity is
        compensated), as MuJoCo's inverse dynamics without contacts or limits computes them:
        what the servos, which feed forward velocity only, must produce from position error.
        By the vectorised recursion with this model's own mass properties (:func:`model_bodies`)
        where it covers the model, else ``mj_inverse`` step by step (5-6 us a sample: a third of
        a run's simulation time; the recursion takes ~1 us)."""
        if self.bodies is not None:
            out = np.empty_like(q)
            for a in range(0, len(q), _RNEA_BLOCK):
                b = slice(a, a + _RNEA_BLOCK)
                out[b] = inverse_dynamics(self.robot, q[b], qd[b], qdd[b],
                                          gravity=self.model.opt.gravity, bodies=self.bodies)  # fmt: skip
            return out
        m = self.model
        d = mujoco.MjData(m)
        saved = m.opt.disableflags
        m.opt.disableflags = saved | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        out = np.empty_like(q)
        inverse, copyto = mujoco.mj_inverse, np.copyto
        d_qpos, d_qvel, d_qacc, d_tau = d.qpos, d.qvel, d.qacc, d.qfrc_inverse
        try:
            for k in range(len(q)):
                copyto(d_qpos, q[k])
                copyto(d_qvel, qd[k])
                copyto(d_qacc, qdd[k])
                inverse(m, d)
                out[k] = d_tau
        finally:
            m.opt.disableflags = saved
        return out

    def _check(self, time: float) -> None:
        """NaN, any MuJoCo warning, a joint 20 deg past its range or faster than its speed
        bound (25x its velocity limit, at least 50 rad/s) all mean the integration has blown up
        (the servos cannot do that; a light wrist without armature knocked by an obstacle on
        the shortest path spins at 57 rad/s, 18x its limit, and that is physics)."""
        d, m = self.data, self.model
        warned = {
            mujoco.mjtWarning(i).name: d.warning[i].number
            for i in range(len(d.warning))
            if d.warning[i].number
        }
        finite = bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
        past = float(range_violation(d.qpos, m.jnt_range)) if finite else math.inf
        speed = float(np.max(np.abs(d.qvel) / self.speed_bound)) if finite else math.inf
        if warned or not finite or past > math.radians(20) or speed > 1.0:
            raise SimulationError(
                f"simulation diverged by t = {time:.3f} s (MuJoCo warnings: {warned or 'none'}; "
                f"finite: {finite}; worst joint {past:.3g} rad past its range; peak speed "
                f"{speed:.3g}x its bound); no result is reported"
            )

    def _contact_log(self, steps, g1, g2, dist, dt) -> ContactLog:
        if not steps:
            empty = np.empty(0, dtype=int)
            return ContactLog(empty, np.empty(0), empty, empty, empty, empty, np.empty(0))
        step = np.concatenate(steps)
        a, b = np.concatenate(g1), np.concatenate(g2)
        depth = -np.concatenate(dist)
        G = self.geoms
        la, lb = G.link[a], G.link[b]
        oa, ob = G.obstacle[a], G.obstacle[b]
        fa, fb = G.floor[a], G.floor[b]
        kind = np.full(step.shape, OTHER)
        robot_a, robot_b = la > 0, lb > 0
        kind[(robot_a & (ob >= 0)) | (robot_b & (oa >= 0))] = ROBOT_OBSTACLE
        kind[(robot_a & fb) | (robot_b & fa)] = ROBOT_FLOOR
        kind[robot_a & robot_b] = ROBOT_SELF
        link = np.where(robot_a, la, lb)
        other = np.where(robot_a & robot_b, np.maximum(la, lb), 0)
        link = np.where(robot_a & robot_b, np.minimum(la, lb), link)
        obstacle = np.where(oa >= 0, oa, ob)
        return ContactLog(step, step * dt, kind, link, other, obstacle, depth)
