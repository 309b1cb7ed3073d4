"""Forward kinematics and the geometric Jacobian of serial arms, vectorised over configurations.

Frames (:mod:`planners.kernels.chain`): ``X_0`` is the base (``world_T_base = robot.base``),
``X_i`` the frame at the end of link i (for a DH table, DH frame i: ``base_T_i = A_1 ... A_i``);
the tool frame (MuJoCo's ``attachment_site``) is ``X_n @ robot.tool``.
"""

from __future__ import annotations

import numpy as np

from planners.kernels import as_input
from planners.kernels import chain as kchain
from planners.robots import Robot
from planners.transforms import rotation_angle


def _as_batch(robot: Robot, q) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q2 = as_input(q.reshape(1, -1) if single else q.reshape(-1, q.shape[-1]))
    if q2.shape[-1] != robot.n:
        raise ValueError(f"{robot.name} has {robot.n} joints, got q of shape {q.shape}")
    return q2, single


def fkine_all(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Every DH frame in the world: q (m, n) -> (m, n + 1, 4, 4).

    Index 0 is the base frame, index i the frame at the end of link i (index n = flange,
    without the tool transform). Compiled (:func:`planners.kernels.chain.all_frames`).
    """
    q2, _ = _as_batch(robot, q)
    return kchain.all_frames(robot.chain, q2)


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
    out = fkine_all(robot, q2) if all_frames else kchain.tool_poses(robot.chain, q2)
    return out[0] if single else out


def tool_positions(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The tool positions (m, 3) [m] of configurations q (m, n) (compiled, no full poses)."""
    q2, _ = _as_batch(robot, q)
    return kchain.tool_positions(robot.chain, q2)


def jacobian(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Geometric Jacobian of the tool frame in the world frame.

    Rows are ``[v_x, v_y, v_z, w_x, w_y, w_z]``: ``v = J[:3] @ qd`` [m/s] is the tool origin's
    velocity and ``w = J[3:] @ qd`` [rad/s] its angular velocity. q (n,) or (m, n) -> (6, n) or
    (m, 6, n). Compiled (:func:`planners.kernels.chain.jacobians`; the IK's error Jacobian is built
    on the same rule).
    """
    q2, single = _as_batch(robot, q)
    J = kchain.jacobians(robot.chain, q2)
    return J[0] if single else J


def reach(robot: Robot) -> float:
    """An upper bound [m] of the tool's distance from the base origin over every configuration:
    each link moves the next joint's frame by the length of its fixed translation (for a DH
    link |(a cos, a sin, d)| = sqrt(a^2 + d^2)), the tool by its own offset."""
    links = np.linalg.norm(robot.chain.fixed[:, :3, 3], axis=1).sum()
    return float(links + np.linalg.norm(robot.tool[:3, 3]))


def position_error(T_a: np.ndarray, T_b: np.ndarray) -> np.ndarray:
    """Distance [m] between the origins of poses (..., 4, 4)."""
    return np.linalg.norm(np.asarray(T_a)[..., :3, 3] - np.asarray(T_b)[..., :3, 3], axis=-1)


def orientation_error(T_a: np.ndarray, T_b: np.ndarray) -> np.ndarray:
    """Geodesic angle [rad] between the orientations of poses (..., 4, 4), in [0, pi]."""
    Ra = np.asarray(T_a)[..., :3, :3]
    Rb = np.asarray(T_b)[..., :3, :3]
    return rotation_angle(np.swapaxes(Ra, -1, -2) @ Rb)
