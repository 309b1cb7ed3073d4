"""Inverse dynamics of the chain: the recursive Newton-Euler algorithm (RNEA), vectorised over
configurations.

``tau = M(q) qdd + C(q, qd) qd + (1 - gravcomp) g(q) + armature qdd + damping qd``: the joint
torques [N m] (forces [N] for a slide) the actuators must give, with each link's share of
gravity reduced by its ``gravcomp`` (MuJoCo's counterbalance), rotor inertia (``armature``)
and viscous joint damping, as MuJoCo's ``mj_inverse`` computes them without contacts or
limits. Recursion in world coordinates (Craig, *Introduction to Robotics*, 3rd ed., 6.5;
Featherstone's RNEA): outwards, link i's angular velocity and acceleration, and the linear
acceleration of its joint's origin (a point fixed in link i-1); inwards, the force and moment
each link's parent exerts on it, projected on the joint axis.

Mass properties (:func:`link_inertias`): the robot's ``link_mass``, ``link_com`` (frame X_i)
and ``link_inertia`` (about the COM, X_i's axes), made physical exactly as the generated MJCF
makes them (:mod:`sim.mjcf` writes these same numbers), so the two agree to rounding.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planners.errors import TrajectoryError
from planners.kernels import as_input
from planners.kernels import chain as kchain

if TYPE_CHECKING:  # planners.robots builds its torque limit from this module
    from planners.robots import Robot

GRAVITY = np.array([0.0, 0.0, -9.81])  # [m/s^2] MuJoCo's default
MIN_MASS = 1e-3  # [kg] a moving body's least mass (MuJoCo refuses a massless one)
MIN_MOMENT = 1e-6  # [kg m^2]


def physical_moments(moments: np.ndarray) -> np.ndarray:
    """Principal moments (3,) raised just enough to satisfy A + B >= C (a real body): each at
    least MIN_MOMENT, and where two sum to less than the third, both raised to half of it (the
    Puma's link 1 gives only its moment about the joint axis, [0, 0.35, 0]: the other two
    become 0.175, a thin disc, which changes nothing about that joint's dynamics)."""
    moments = np.maximum(np.asarray(moments, float), MIN_MOMENT)
    for k in range(3):
        others = [j for j in range(3) if j != k]
        if moments[others].sum() < moments[k]:
            moments[others] = np.maximum(moments[others], moments[k] / 2.0)
    return moments


def link_inertias(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mass (n,) [kg], COM (n, 3) [m] in X_i, inertia (n, 3, 3) [kg m^2] about the COM in
    X_i's axes), made physical (module docstring). Raises TrajectoryError for an arm without
    ``link_mass`` (its mass would come from its capsules, on the simulator's side only)."""
    if robot.link_mass is None:
        raise TrajectoryError(
            f"{robot.name}: inverse dynamics needs link_mass (and link_com, link_inertia) in the "
            "robot file; this arm's masses come from its capsules' volume"
        )
    mass = np.maximum(np.asarray(robot.link_mass, float), MIN_MASS)
    com = np.asarray(robot.link_com, float)
    raw = np.asarray(robot.link_inertia, float)
    inertia = np.empty((robot.n, 3, 3))
    for i in range(robot.n):
        inertia[i] = raw[i] if raw[i].ndim == 2 else np.diag(physical_moments(raw[i]))
    return mass, com, inertia


def inverse_dynamics(
    robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, gravity: np.ndarray = GRAVITY
) -> np.ndarray:
    """Joint torques (m, n) [N m] for configurations, velocities and accelerations (m, n)
    (module docstring)."""
    q, qd, qdd = (np.atleast_2d(np.asarray(x, float)) for x in (q, qd, qdd))
    m, n = q.shape
    mass, com, inertia = link_inertias(robot)
    X = kchain.all_frames(robot.chain, as_input(q))  # (m, n + 1, 4, 4): X_0 ... X_n, world
    z = X[:, :-1, :3, 2]  # (m, n, 3) joint i's axis (z of X_{i-1})
    o = X[:, :, :3, 3]  # (m, n + 1, 3) frame origins
    R = X[:, 1:, :3, :3]  # (m, n, 3, 3) link i's frame
    c = o[:, 1:] + np.einsum("mnij,nj->mni", R, com)  # (m, n, 3) COMs, world
    I = np.einsum("mnij,njk,mnlk->mnil", R, inertia, R)  # world axes, about the COM
    prismatic = np.asarray(robot.prismatic, bool)
    gc = np.asarray(robot.gravcomp, float)

    w = np.zeros((m, 3))
    wd = np.zeros((m, 3))
    a_joint = np.zeros((m, 3))  # acceleration of joint i's origin, as a point of link i-1
    W, WD, AC, AO = (np.empty((m, n, 3)) for _ in range(4))
    for i in range(n):
        zi, r_c = z[:, i], c[:, i] - o[:, i]
        if prismatic[i]:
            slide_v, slide_a = qd[:, i, None] * zi, qdd[:, i, None] * zi
        else:
            wd = wd + qdd[:, i, None] * zi + np.cross(w, qd[:, i, None] * zi)
            w = w + qd[:, i, None] * zi
            slide_v = slide_a = 0.0
        # a point p of link i: a_o + wd x r + w x (w x r) (+ the slide's own and Coriolis terms)
        extra = slide_a + 2.0 * np.cross(w, slide_v) if prismatic[i] else 0.0
        AC[:, i] = a_joint + np.cross(wd, r_c) + np.cross(w, np.cross(w, r_c)) + extra
        r_next = o[:, i + 1] - o[:, i]
        AO[:, i] = a_joint + np.cross(wd, r_next) + np.cross(w, np.cross(w, r_next)) + extra
        a_joint = AO[:, i]
        W[:, i], WD[:, i] = w, wd

    tau = np.empty((m, n))
    f = np.zeros((m, 3))  # force link i+1 takes from link i
    moment = np.zeros((m, 3))  # its moment about o_{i+1}
    for i in range(n - 1, -1, -1):
        F = mass[i] * (AC[:, i] - (1.0 - gc[i]) * gravity)
        N = np.einsum("mij,mj->mi", I[:, i], WD[:, i]) + np.cross(
            W[:, i], np.einsum("mij,mj->mi", I[:, i], W[:, i])
        )
        moment = (N + np.cross(c[:, i] - o[:, i], F) + moment
                  + np.cross(o[:, i + 1] - o[:, i], f))  # fmt: skip
        f = F + f
        tau[:, i] = np.einsum("mi,mi->m", f if prismatic[i] else moment, z[:, i])
    if robot.armature is not None:
        tau += np.asarray(robot.armature, float) * qdd
    if robot.damping is not None:
        tau += np.asarray(robot.damping, float) * qd
    return tau
