"""Homogeneous transforms, rotations and quaternions (batched numpy).

Conventions: transforms are (..., 4, 4); rotations (..., 3, 3); quaternions are
scalar-first ``[w, x, y, z]`` as in MuJoCo; ``rpy`` is roll-pitch-yaw [rad],
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` as in the Robotics Toolbox's ``rpy2r``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from planners.kernels import rotation as krotation


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw [rad] (..., 3) -> rotation matrix (..., 3, 3), R = Rz(y) Ry(p) Rx(r)."""
    rpy = np.asarray(rpy, dtype=float)
    return (
        Rotation.from_euler("xyz", rpy.reshape(-1, 3)).as_matrix().reshape(rpy.shape[:-1] + (3, 3))
    )


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (..., 3, 3) -> roll-pitch-yaw [rad] (..., 3)."""
    R = np.asarray(R, dtype=float)
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_euler("xyz").reshape(R.shape[:-2] + (3,))


def euler_to_matrix(euler: np.ndarray) -> np.ndarray:
    """MuJoCo's default ``euler`` (eulerseq="xyz", axes moving with the frame) -> (3, 3)."""
    return Rotation.from_euler("XYZ", np.asarray(euler, dtype=float)).as_matrix()


def make_transform(
    position: np.ndarray | None = None, rotation: np.ndarray | None = None
) -> np.ndarray:
    """Position (3,) [m] and rotation (3, 3) -> homogeneous transform (4, 4)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if position is not None:
        T[:3, 3] = position
    return T


def pose(position, rpy=None) -> np.ndarray:
    """A (4, 4) pose from a position [m] and optional roll-pitch-yaw [rad]."""
    return make_transform(np.asarray(position, float), None if rpy is None else rpy_to_matrix(rpy))


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4), without a general matrix inverse."""
    T = np.asarray(T, dtype=float)
    R = T[..., :3, :3]
    p = T[..., :3, 3]
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    Ti[..., :3, :3] = Rt
    Ti[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, p)
    Ti[..., 3, 3] = 1.0
    return Ti


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation (..., 3, 3) -> unit quaternion [w, x, y, z] (..., 4), w >= 0.

    Shepperd's method, as SciPy's ``Rotation.from_matrix``: from the largest of the trace and
    the three diagonal entries, so that no component is found by dividing by a small one; the
    result normalised: SciPy's bits (tests/test_kinematics.py), in 0.05 ms a matrix against its
    0.125 ms (a straight line's two end orientations are converted each time it is built or
    tracked)."""
    R = np.asarray(R, dtype=float)
    m = R.reshape(-1, 9).T  # m[3 * r + c]: entry (r, c) of every matrix
    trace = m[0] + m[4] + m[8]
    # The quaternion [x, y, z, w] (SciPy's order while it is built) found from each candidate
    # (the diagonal entries, then the trace), as rows: the largest candidate's is taken.
    both = [m[3] + m[1], m[6] + m[2], m[7] + m[5]]  # (1,0)+(0,1), (2,0)+(0,2), (2,1)+(1,2)
    diff = [m[7] - m[5], m[2] - m[6], m[3] - m[1]]  # (2,1)-(1,2), (0,2)-(2,0), (1,0)-(0,1)
    rows = np.array([
        [1.0 - trace + 2.0 * m[0], both[0], both[1], diff[0]],
        [both[0], 1.0 - trace + 2.0 * m[4], both[2], diff[1]],
        [both[1], both[2], 1.0 - trace + 2.0 * m[8], diff[2]],
        [diff[0], diff[1], diff[2], 1.0 + trace],
    ])  # (candidate, component, matrix)
    choice = np.argmax(np.stack([m[0], m[4], m[8], trace]), axis=0)
    q = rows[choice, :, np.arange(len(trace))]  # (matrix, component)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q = q[:, [3, 0, 1, 2]]
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape(R.shape[:-2] + (4,))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Quaternion [w, x, y, z] (..., 4) -> rotation (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    return (
        Rotation.from_quat(q.reshape(-1, 4), scalar_first=True)
        .as_matrix()
        .reshape(q.shape[:-1] + (3, 3))
    )


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Log map of rotations (..., 3, 3) -> rotation vectors (..., 3) [rad] (axis x angle, angle
    in [0, pi]); robust near 0 and pi (:func:`planners.kernels.rotation.rotation_log`)."""
    R = np.asarray(R, dtype=float)
    flat = np.ascontiguousarray(R.reshape(-1, 3, 3))
    return krotation.rotation_logs(flat).reshape(R.shape[:-2] + (3,))


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Geodesic angle [rad] of rotations (..., 3, 3), in [0, pi]: |:func:`rotation_log`|."""
    return np.linalg.norm(rotation_log(R), axis=-1)


def slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Spherical interpolation of quaternions [w, x, y, z] at fractions s (N,) -> (N, 4).

    Takes the short way round (q1 is flipped if q0 . q1 < 0).
    """
    q0 = np.asarray(q0, float) / np.linalg.norm(q0)
    q1 = np.asarray(q1, float) / np.linalg.norm(q1)
    s = np.atleast_1d(np.asarray(s, float))[:, None]
    dot = float(q0 @ q1)
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 1.0 - 1e-12:
        out = q0 + s * (q1 - q0)
        return out / np.linalg.norm(out, axis=-1, keepdims=True)
    theta = np.arccos(dot)
    return (np.sin((1.0 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)
