"""Forward kinematics and the geometric Jacobian of DH arms, vectorised over configurations.

Frames: ``world_T_base = robot.base``; DH frame i is ``base_T_i = A_1 ... A_i``; the tool
frame (MuJoCo's ``attachment_site``) is ``world_T_base @ base_T_n @ robot.tool``.
"""

from __future__ import annotations

import numpy as np

from planners import kernels
from planners.robots import Robot
from planners.transforms import rotation_angle


def _as_batch(robot: Robot, q) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q2 = q.reshape(1, -1) if single else q.reshape(-1, q.shape[-1])
    if q2.shape[-1] != robot.n:
        raise ValueError(f"{robot.name} has {robot.n} joints, got q of shape {q.shape}")
    return q2, single


def link_transforms(robot: Robot, q: np.ndarray) -> np.ndarray:
    """DH link transforms ``A_i`` (Eq. 1) for q (m, n) [rad] -> (m, n, 4, 4)."""
    q2 = np.asarray(q, dtype=float).reshape(-1, robot.n)
    A = kernels.link_transforms(q2 + robot.offset, robot.a, robot.alpha, robot.d)
    return A.reshape(np.shape(q) + (4, 4))


def fkine_all(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Every DH frame in the world: q (m, n) -> (m, n + 1, 4, 4).

    Index 0 is the base frame, index i the frame at the end of link i (index n = flange,
    without the tool transform). Compiled (:func:`planners.kernels.dh_frames`).
    """
    q2, _ = _as_batch(robot, q)
    return kernels.dh_frames(q2, robot.offset, robot.a, robot.alpha, robot.d, robot.base)


def fkine(robot: Robot, q: np.ndarray, all_frames: bool = False) -> np.ndarray:
    """Forward kinematics.

    Args:
        robot: the arm.
        q: (n,) or (m, n) joint angles [rad].
        all_frames: return every DH frame (see :func:`fkine_all`) instead of the tool pose.

    Returns:
        world_T_tool (4, 4) or (m, 4, 4); with ``all_frames`` (n + 1, 4, 4) or (m, n + 1, 4, 4).
    """
    q2, single = _as_batch(robot, q)
    frames = fkine_all(robot, q2)
    out = frames if all_frames else frames[:, -1] @ robot.tool
    return out[0] if single else out


def jacobian(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Geometric Jacobian of the tool frame in the world frame.

    Rows are ``[v_x, v_y, v_z, w_x, w_y, w_z]``: ``v = J[:3] @ qd`` [m/s] is the tool origin's
    velocity and ``w = J[3:] @ qd`` [rad/s] its angular velocity. q (n,) or (m, n) -> (6, n) or
    (m, 6, n). Compiled (:func:`planners.kernels.jacobians`; the IK's error Jacobian is built
    on the same rule).
    """
    q2, single = _as_batch(robot, q)
    J = kernels.jacobians(q2, robot.offset, robot.a, robot.alpha, robot.d, robot.base, robot.tool)
    return J[0] if single else J


def reach(robot: Robot) -> float:
    """An upper bound [m] of the tool's distance from the base origin over every configuration:
    each DH link moves its frame by |(a cos, a sin, d)| = sqrt(a^2 + d^2), the tool by its own
    offset."""
    return float(np.sum(np.hypot(robot.a, robot.d)) + np.linalg.norm(robot.tool[:3, 3]))


def position_error(T_a: np.ndarray, T_b: np.ndarray) -> np.ndarray:
    """Distance [m] between the origins of poses (..., 4, 4)."""
    return np.linalg.norm(np.asarray(T_a)[..., :3, 3] - np.asarray(T_b)[..., :3, 3], axis=-1)


def orientation_error(T_a: np.ndarray, T_b: np.ndarray) -> np.ndarray:
    """Geodesic angle [rad] between the orientations of poses (..., 4, 4), in [0, pi]."""
    Ra = np.asarray(T_a)[..., :3, :3]
    Rb = np.asarray(T_b)[..., :3, :3]
    return rotation_angle(np.swapaxes(Ra, -1, -2) @ Rb)
