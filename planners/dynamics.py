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

from dataclasses import dataclass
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


@dataclass(frozen=True, eq=False)
class LinkBodies:
    """What the recursion needs of each link besides the chain: mass (n,) [kg], COM (n, 3) [m]
    in frame X_i, inertia (n, 3, 3) [kg m^2] about the COM in X_i's axes, gravcomp (n,),
    armature (n,) [kg m^2] and damping (n,) [N m s/rad]. :func:`link_bodies` gives a robot's
    own; the simulator reads them from its compiled model (:mod:`sim.simulate`)."""

    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravcomp: np.ndarray
    armature: np.ndarray
    damping: np.ndarray


def link_bodies(robot: Robot) -> LinkBodies:
    """The robot file's mass properties (:func:`link_inertias`), gravcomp, armature and damping."""
    mass, com, inertia = link_inertias(robot)
    zero = np.zeros(robot.n)
    return LinkBodies(
        mass, com, inertia, np.asarray(robot.gravcomp, float),
        zero if robot.armature is None else np.asarray(robot.armature, float),
        zero if robot.damping is None else np.asarray(robot.damping, float),
    )  # fmt: skip


def inverse_dynamics(
    robot: Robot,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    gravity: np.ndarray = GRAVITY,
    bodies: LinkBodies | None = None,
) -> np.ndarray:
    """Joint torques (m, n) [N m] for configurations, velocities and accelerations (m, n)
    (module docstring), with the robot's own mass properties or ``bodies``."""
    q, qd, qdd = (np.atleast_2d(np.asarray(x, float)) for x in (q, qd, qdd))
    m, n = q.shape
    b = link_bodies(robot) if bodies is None else bodies
    mass, com, inertia = b.mass, b.com, b.inertia
    gravity = np.asarray(gravity, float)
    X = kchain.all_frames(robot.chain, as_input(q))  # (m, n + 1, 4, 4): X_0 ... X_n, world
    # Samples last ((..., m) arrays, vectors (3, m)): every operation below is a few
    # contiguous rows of m numbers, not m tiny 3x3 products (numpy's matmul, einsum and cross
    # on those cost 5-10 us a sample, as much as MuJoCo's mj_inverse called once per sample).
    T = np.ascontiguousarray(X.reshape(m, -1).T).reshape(n + 1, 4, 4, m)  # (a 2-D transpose: 4x faster)
    z = T[:-1, :3, 2]  # (n, 3, m) joint i's axis (z of X_{i-1})
    o = T[:, :3, 3]  # (n + 1, 3, m) frame origins
    R = T[1:, :3, :3]  # (n, 3, 3, m) link i's frame
    c = o[1:] + (R * com[:, None, :, None]).sum(axis=2)  # (n, 3, m) COMs, world
    qd, qdd = qd.T, qdd.T  # (n, m)
    prismatic = np.asarray(robot.prismatic, bool)
    gc = b.gravcomp

    w = np.zeros((3, m))
    wd = np.zeros((3, m))
    a_joint = np.zeros((3, m))  # acceleration of joint i's origin, as a point of link i-1
    W, WD, AC = (np.empty((n, 3, m)) for _ in range(3))
    for i in range(n):
        zi, r_c = z[i], c[i] - o[i]
        if prismatic[i]:
            slide_v, slide_a = qd[i] * zi, qdd[i] * zi
        else:
            wd = wd + qdd[i] * zi + _cross(w, qd[i] * zi)
            w = w + qd[i] * zi
            slide_v = slide_a = 0.0
        # a point p of link i: a_o + wd x r + w x (w x r) (+ the slide's own and Coriolis terms)
        extra = slide_a + 2.0 * _cross(w, slide_v) if prismatic[i] else 0.0
        AC[i] = a_joint + _cross(wd, r_c) + _cross(w, _cross(w, r_c)) + extra
        r_next = o[i + 1] - o[i]
        a_joint = a_joint + _cross(wd, r_next) + _cross(w, _cross(w, r_next)) + extra
        W[i], WD[i] = w, wd

    tau = np.empty((n, m))
    f = np.zeros((3, m))  # force link i+1 takes from link i
    moment = np.zeros((3, m))  # its moment about o_{i+1}
    for i in range(n - 1, -1, -1):
        F = mass[i] * (AC[i] - (1.0 - gc[i]) * gravity[:, None])
        # I_world u = R (I_i (R^T u)), I_i the inertia in X_i's axes
        # (elementwise, not BLAS: the same bits on every CPU kernel and no BLAS threads)
        Iwd = _matvec(R[i], _matvec(inertia[i][:, :, None], _matvec(R[i], WD[i], True)))
        Iw = _matvec(R[i], _matvec(inertia[i][:, :, None], _matvec(R[i], W[i], True)))
        N = Iwd + _cross(W[i], Iw)
        moment = N + _cross(c[i] - o[i], F) + moment + _cross(o[i + 1] - o[i], f)
        f = F + f
        tau[i] = ((f if prismatic[i] else moment) * z[i]).sum(axis=0)
    return (tau + b.armature[:, None] * qdd + b.damping[:, None] * qd).T


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (3, m) vectors."""
    return np.stack((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]))  # fmt: skip


def _matvec(A: np.ndarray, v: np.ndarray, transpose: bool = False) -> np.ndarray:
    """(3, 3, m) or (3, 3, 1) matrices times (3, m) vectors (A^T v with ``transpose``)."""
    return (A * v[:, None]).sum(axis=0) if transpose else (A * v[None]).sum(axis=1)
