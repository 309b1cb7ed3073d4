"""Homogeneous transforms, rotations and quaternions (batched numpy).

Conventions: transforms are (..., 4, 4); rotations (..., 3, 3); quaternions are
scalar-first ``[w, x, y, z]`` as in MuJoCo; ``rpy`` is roll-pitch-yaw [rad],
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` as in the Robotics Toolbox's ``rpy2r``.

Euler angles and roll-pitch-yaw become matrices here as SciPy's ``Rotation.from_euler(...)
.as_matrix()`` makes them, bit for bit (elementary quaternions composed, then the matrix; the
test holds them equal), without importing ``scipy.spatial`` (0.38 s of a fresh process's imports,
which every run that turns an obstacle would pay). The other conversions (quaternions, matrix to
roll-pitch-yaw) import SciPy's ``Rotation`` where they are first used: robot files and the scene
generator.
"""

from __future__ import annotations

import numpy as np

from planners.kernels import rotation as krotation


def _rotation():
    from scipy.spatial.transform import Rotation

    return Rotation


def _axis_quat(axis: int, angle: np.ndarray) -> np.ndarray:
    """(..., 4) [x, y, z, w] quaternions of turns by ``angle`` [rad] (...) about axis 0, 1, 2."""
    q = np.zeros(angle.shape + (4,))
    q[..., 3] = np.cos(angle / 2.0)
    q[..., axis] = np.sin(angle / 2.0)
    return q


def _compose(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The product p q of [x, y, z, w] quaternions (..., 4), in SciPy's order of operations."""
    cross = np.cross(p[..., :3], q[..., :3])
    xyz = [p[..., 3] * q[..., k] + q[..., 3] * p[..., k] + cross[..., k] for k in range(3)]
    w = p[..., 3] * q[..., 3] - p[..., 0] * q[..., 0] - p[..., 1] * q[..., 1] - p[..., 2] * q[..., 2]
    return np.stack([*xyz, w], axis=-1)


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    """[x, y, z, w] quaternions (..., 4), unit or near it -> (..., 3, 3), as SciPy's ``as_matrix``."""
    x, y, z, w = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    rows = [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw),
            2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw),
            2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]  # fmt: skip
    return np.stack(rows, axis=-1).reshape(quat.shape[:-1] + (3, 3))


def _euler_matrix(angles: np.ndarray, intrinsic: bool) -> np.ndarray:
    """Turns about x, y, z by ``angles`` (..., 3) [rad]: about the moving axes (``intrinsic``,
    R = Rx Ry Rz) or the fixed ones (R = Rz Ry Rx) -> (..., 3, 3)."""
    q = _axis_quat(0, angles[..., 0])
    for axis in (1, 2):
        turn = _axis_quat(axis, angles[..., axis])
        q = _compose(q, turn) if intrinsic else _compose(turn, q)
    return _quat_matrix(q)


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw [rad] (..., 3) -> rotation matrix (..., 3, 3), R = Rz(y) Ry(p) Rx(r)."""
    rpy = np.asarray(rpy, dtype=float)
    if rpy.shape[-1:] != (3,):
        raise ValueError(f"roll-pitch-yaw must be (..., 3), got {rpy.shape}")
    return _euler_matrix(rpy, intrinsic=False)


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (..., 3, 3) -> roll-pitch-yaw [rad] (..., 3)."""
    R = np.asarray(R, dtype=float)
    return _rotation().from_matrix(R.reshape(-1, 3, 3)).as_euler("xyz").reshape(R.shape[:-2] + (3,))


def euler_to_matrix(euler: np.ndarray) -> np.ndarray:
    """MuJoCo's default ``euler`` (eulerseq="xyz", axes moving with the frame) (..., 3) [rad]
    -> (..., 3, 3), R = Rx Ry Rz."""
    euler = np.asarray(euler, dtype=float)
    if euler.shape[-1:] != (3,):
        raise ValueError(f"euler must be (..., 3), got {euler.shape}")
    return _euler_matrix(euler, intrinsic=True)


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
        _rotation().from_quat(q.reshape(-1, 4), scalar_first=True)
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
