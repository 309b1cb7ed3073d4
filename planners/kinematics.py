"""Forward kinematics and the geometric Jacobian of DH arms, vectorised over configurations.

Frames: ``world_T_base = robot.base``; DH frame i is ``base_T_i = A_1 ... A_i``; the tool
frame (MuJoCo's ``attachment_site``) is ``world_T_base @ base_T_n @ robot.tool``.
"""

from __future__ import annotations

import numpy as np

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
    theta = q + robot.offset
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(robot.alpha), np.sin(robot.alpha)
    A = np.zeros(q.shape + (4, 4))
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = robot.a * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = robot.a * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = robot.d
    A[..., 3, 3] = 1.0
    return A


_IDENTITY = np.eye(4)


def _is_identity(T: np.ndarray) -> bool:
    return T is _IDENTITY or bool(np.array_equal(T, _IDENTITY))


def fkine_all(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Every DH frame in the world: q (m, n) -> (m, n + 1, 4, 4).

    Index 0 is the base frame, index i the frame at the end of link i (index n = flange,
    without the tool transform).
    """
    q2, _ = _as_batch(robot, q)
    A = link_transforms(robot, q2)
    m = q2.shape[0]
    frames = np.empty((m, robot.n + 1, 4, 4))
    frames[:, 0] = robot.base
    T = A[:, 0] if _is_identity(robot.base) else robot.base @ A[:, 0]
    frames[:, 1] = T
    for i in range(1, robot.n):  # loop over joints (n <= 7), never over configurations
        T = T @ A[:, i]
        frames[:, i + 1] = T
    return frames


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
    (m, 6, n).
    """
    q2, single = _as_batch(robot, q)
    frames = fkine_all(robot, q2)
    p_tool = (frames[:, -1] @ robot.tool)[:, :3, 3]
    z = frames[:, :-1, :3, 2]  # joint i turns about z of frame i-1
    o = frames[:, :-1, :3, 3]
    J = np.empty((q2.shape[0], 6, robot.n))
    J[:, :3] = np.swapaxes(np.cross(z, p_tool[:, None, :] - o), 1, 2)
    J[:, 3:] = np.swapaxes(z, 1, 2)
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
