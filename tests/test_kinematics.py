import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import fkine, get_robot, jacobian
from planners.kinematics import orientation_error, position_error
from planners.transforms import rotation_angle

ROBOTS = [get_robot("puma560"), get_robot("vx300")]


def _random_q(robot, m, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(m, robot.n))


def test_batch_equals_single():
    for r in ROBOTS:
        q = _random_q(r, 20)
        batch = fkine(r, q)
        for k in range(20):
            np.testing.assert_array_equal(batch[k], fkine(r, q[k]))


def test_all_frames_last_is_flange():
    for r in ROBOTS:
        q = _random_q(r, 5)
        frames = fkine(r, q, all_frames=True)
        assert frames.shape == (5, r.n + 1, 4, 4)
        np.testing.assert_allclose(frames[:, -1] @ r.tool, fkine(r, q), atol=1e-15)
        np.testing.assert_allclose(frames[:, 0], np.broadcast_to(r.base, (5, 4, 4)))


def test_rotations_orthonormal():
    for r in ROBOTS:
        R = fkine(r, _random_q(r, 100))[:, :3, :3]
        np.testing.assert_allclose(
            R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_jacobian_matches_finite_differences():
    h = 1e-6
    for r in ROBOTS:
        for q in _random_q(r, 20, seed=3):
            J = jacobian(r, q)
            T0 = fkine(r, q)
            for j in range(r.n):
                dq = np.zeros(r.n)
                dq[j] = h
                Tp, Tm = fkine(r, q + dq), fkine(r, q - dq)
                v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
                dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
                w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
                np.testing.assert_allclose(J[:3, j], v, atol=1e-8)
                np.testing.assert_allclose(J[3:, j], w, atol=1e-8)


def test_jacobian_batch_shape():
    r = ROBOTS[0]
    q = _random_q(r, 7)
    J = jacobian(r, q)
    assert J.shape == (7, 6, 6)
    np.testing.assert_allclose(J[3], jacobian(r, q[3]))


@settings(max_examples=50, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-0.5, 0.5))
def test_first_joint_rotates_tool_about_base_z(q1, dz):
    r = ROBOTS[0]
    q = r.home.copy()
    T0 = fkine(r, q)
    q[0] += q1
    T1 = fkine(r, q)
    c, s = np.cos(q1), np.sin(q1)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(T1[:3, 3], Rz @ T0[:3, 3], atol=1e-12)
    assert abs(orientation_error(T0, T1) - abs(np.arctan2(s, c))) < 1e-9


def test_pose_errors():
    T = np.eye(4)
    T2 = np.eye(4)
    T2[:3, 3] = [0.3, 0.4, 0.0]
    assert position_error(T, T2) == 0.5
    a = 0.7
    T2[:3, :3] = [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]
    assert abs(orientation_error(T, T2) - a) < 1e-12
    assert abs(rotation_angle(np.diag([1.0, -1.0, -1.0])) - np.pi) < 1e-12


def test_matrix_to_quat_is_scipys_shepperd_bit_for_bit():
    """The written-out conversion against SciPy's ``Rotation.from_matrix`` (the independent
    source), on random rotations and on the half turns where three of Shepperd's four
    candidates vanish and a wrong choice loses every digit; any leading shape."""
    from scipy.spatial.transform import Rotation

    from planners.transforms import matrix_to_quat, quat_to_matrix

    R = Rotation.random(5000, random_state=7).as_matrix()
    half = [np.diag(d) for d in ([1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0])]
    near = Rotation.from_rotvec(np.array([[np.pi - 1e-9, 0, 0], [0, np.pi, 1e-7], [1, 1, 1.0]])
                                / np.array([[1], [1], [np.sqrt(3) / np.pi]])).as_matrix()  # fmt: skip
    R = np.concatenate([R, np.eye(3)[None], np.array(half), near])
    expected = Rotation.from_matrix(R).as_quat(scalar_first=True)
    expected = np.where(expected[:, :1] < 0, -expected, expected)
    got = matrix_to_quat(R)
    assert np.array_equal(got, expected)
    np.testing.assert_allclose(quat_to_matrix(got), R, atol=1e-12)
    assert matrix_to_quat(R[:6].reshape(2, 3, 3, 3)).shape == (2, 3, 4)
    assert np.array_equal(matrix_to_quat(R[3]), got[3])


def test_euler_and_rpy_matrices_are_scipys_bit_for_bit():
    """MuJoCo's euler (moving axes) and roll-pitch-yaw (fixed axes) against SciPy's
    ``from_euler(...).as_matrix()``: random angles over several turns, the quarter and half
    turns, zero; any leading shape. And each is its product of axis turns (a closed form)."""
    from scipy.spatial.transform import Rotation

    from planners.transforms import euler_to_matrix, rpy_to_matrix

    rng = np.random.default_rng(11)
    special = np.array(np.meshgrid(*[[0.0, np.pi / 2, -np.pi / 2, np.pi, -np.pi]] * 3)).reshape(3, -1).T
    angles = np.concatenate([rng.uniform(-7.0, 7.0, (5000, 3)), special])
    assert np.array_equal(euler_to_matrix(angles), Rotation.from_euler("XYZ", angles).as_matrix())
    assert np.array_equal(rpy_to_matrix(angles), Rotation.from_euler("xyz", angles).as_matrix())
    assert euler_to_matrix(angles[:6].reshape(2, 3, 3)).shape == (2, 3, 3, 3)

    def turn(axis, a):
        c, s = np.cos(a), np.sin(a)
        R = np.eye(3)
        i, j = (axis + 1) % 3, (axis + 2) % 3  # cyclic: about y, z turns to x
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    a, b, c = angles[0]
    np.testing.assert_allclose(euler_to_matrix(angles[0]), turn(0, a) @ turn(1, b) @ turn(2, c), atol=1e-14)
    np.testing.assert_allclose(rpy_to_matrix(angles[0]), turn(2, c) @ turn(1, b) @ turn(0, a), atol=1e-14)
