"""A run judges itself by its own simulation: the verdict of one simulated path.

A path is *clean* when the simulation found none of these faults:

* ``robot-obstacle`` contact (not a fault on the shortest path, which ignores obstacles by
  definition: the paper's contrast), ``robot-floor`` contact, ``robot-self`` contact;
* ``tracking``: a joint's tracking error while the trajectory runs exceeds the stated bound
  (:func:`tracking_bound`);
* ``joint-limit``: a simulated joint passed its range (MuJoCo's limit constraint then acted);

(on the shortest path, tracking and the range are judged up to its first robot-obstacle
contact: what follows an expected contact is expected too);
* ``planned-range``: a planned sample lies outside the joint range (by more than 1e-9 rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planners.robots import Robot
from planners.trajectory import Trajectory
from planners.validity import JOINT_RANGE_TOL, range_excess
from sim.mjcf import SERVO_HZ
from sim.simulate import CONTACT_KINDS, ROBOT_FLOOR, ROBOT_OBSTACLE, ROBOT_SELF, SimResult

FAULT_KINDS = (
    "robot-obstacle",
    "robot-floor",
    "robot-self",
    "tracking",
    "joint-limit",
    "planned-range",
    "actuator-saturation",
)


def tracking_bound(robot: Robot, sim: SimResult | None = None) -> np.ndarray:
    """The stated bound of the tracking error per joint [rad] while a trajectory runs.

    A PD servo of natural frequency w with velocity feed-forward lags its reference by about
    qdd / w^2 (at most a_max / w^2); through the mass matrix the other joints' accelerations
    (and the Coriolis terms) add the reference's own torque over the servo stiffness,
    max_t |tau_ref_j(t)| / kp_j (MuJoCo's inverse dynamics of the reference, recorded by the
    simulator). The bound is twice their sum; without a run, twice the first alone.
    """
    w = 2.0 * math.pi * SERVO_HZ
    own = robot.max_acceleration / w**2
    if sim is None:
        return 2.0 * own
    moving = sim.t <= sim.duration + 1e-12
    coupled = np.abs(sim.reference_torque[moving]).max(axis=0) / sim.kp
    return 2.0 * (own + coupled)


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` (one of FAULT_KINDS), a one-line ``message`` and its figures."""

    kind: str
    message: str
    details: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"kind": self.kind, "message": self.message, **self.details}


@dataclass(frozen=True)
class Verdict:
    """``clean`` iff there are no ``faults``."""

    faults: tuple[Fault, ...] = ()

    @property
    def clean(self) -> bool:
        return not self.faults

    def as_dict(self) -> dict:
        return {"clean": self.clean, "faults": [f.as_dict() for f in self.faults]}


def judge(
    path_name: str,
    sim: SimResult,
    planned: Trajectory,
    robot: Robot,
    obstacle_names=(),
) -> Verdict:
    """The faults of one simulated path (see the module docstring)."""
    faults = []
    kinds = (
        [ROBOT_FLOOR, ROBOT_SELF]
        if path_name == "shortest"
        else [ROBOT_OBSTACLE, ROBOT_FLOOR, ROBOT_SELF]
    )
    for kind in kinds:
        s = sim.contacts.summary(kind, obstacle_names)
        if s["count"]:
            where = s["first_link"] + (f" / {s['first_obstacle']}" if s["first_obstacle"] else "")
            faults.append(
                Fault(
                    CONTACT_KINDS[kind],
                    f"{CONTACT_KINDS[kind]} contact from t = {s['first_time']:.3f} s ({where}): "
                    f"{s['steps']} steps, {s['max_penetration'] * 1000:.2f} mm deep",
                    {
                        "first_time": s["first_time"],
                        "steps": s["steps"],
                        "where": where,
                        "max_penetration": s["max_penetration"],
                    },
                )
            )
    # On the shortest path, contacts with obstacles are expected, and so is what follows them
    # (the arm stopped or pushed aside): tracking and the joint range are judged until then.
    until = sim.duration
    if path_name == "shortest":
        first = sim.contacts.summary(ROBOT_OBSTACLE)["first_time"]
        until = until if first is None else min(until, first)
    moving = sim.t <= until + 1e-12
    err = np.abs(sim.q_ref - sim.qpos)[moving].max(axis=0)
    bound = tracking_bound(robot, sim)
    over = np.flatnonzero(err > bound)
    if over.size:
        j = int(over[np.argmax(err[over] / bound[over])])
        faults.append(
            Fault(
                "tracking",
                f"tracking error {err[j]:.3g} rad on {robot.joint_names[j]} exceeds its bound "
                f"{bound[j]:.3g} rad ({over.size} joint(s) over)",
                {
                    "joints": [robot.joint_names[i] for i in over],
                    "max_rad": err[j].item(),
                    "bound_rad": bound[j].item(),
                },
            )
        )
    saturated = (np.abs(sim.actuator_force) >= sim.force_limit * (1.0 - 1e-9)) & moving[:, None]
    if saturated.any():
        steps = saturated.sum(axis=0)
        j = int(np.argmax(steps))
        first = int(np.flatnonzero(saturated[:, j])[0])
        faults.append(
            Fault(
                "actuator-saturation",
                f"{robot.joint_names[j]}'s actuator held at its force limit "
                f"{sim.force_limit[j]:.4g} for {steps[j]} steps from t = {sim.t[first]:.3f} s "
                f"({int((steps > 0).sum())} joint(s) saturated)",
                {
                    "joints": [robot.joint_names[i] for i in np.flatnonzero(steps)],
                    "steps": int(steps[j]),
                    "first_time": float(sim.t[first]),
                    "limit": float(sim.force_limit[j]),
                },
            )
        )
    past = range_excess(sim.qpos, robot.qlim)  # > 0 beyond the range
    if path_name == "shortest":  # the range too is judged until its first obstacle contact
        past[sim.t > until + 1e-12] = 0.0
    if np.any(past > 0):
        k, j = np.unravel_index(np.argmax(past), past.shape)
        first = int(np.flatnonzero((past > 0).any(axis=1))[0])
        faults.append(
            Fault(
                "joint-limit",
                f"{robot.joint_names[j]} passed its range by {past[k, j]:.3g} rad (first at "
                f"t = {sim.t[first]:.3f} s)",
                {
                    "joint": robot.joint_names[j],
                    "max_rad": past[k, j].item(),
                    "first_time": float(sim.t[first]),
                },
            )
        )
    planned_past = range_excess(planned.q, robot.qlim)
    if np.any(planned_past > JOINT_RANGE_TOL):
        k, j = np.unravel_index(np.argmax(planned_past), planned_past.shape)
        faults.append(
            Fault(
                "planned-range",
                f"the plan puts {robot.joint_names[j]} {planned_past[k, j]:.3g} rad outside its "
                f"range at t = {planned.t[k]:.3f} s",
                {"joint": robot.joint_names[j], "max_rad": planned_past[k, j].item()},
            )
        )
    return Verdict(tuple(faults))
