import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import TrajectoryError, fkine, get_robot
from planners.kinematics import tool_positions
from planners.limits import Limits
from planners.path import ctraj
from planners.quintic import (
    A_PEAK,
    V_PEAK,
    quintic_coefficients,
    quintic_scaling,
    rest_to_rest_duration,
)
from planners.segments import CartesianSegment, QuinticSegment
from planners.trajectory import (
    assemble,
    cartesian_trajectory,
    concatenate,
    joint_trajectory,
    jtraj,
    path_length,
    unsampled,
)
from planners.transforms import matrix_to_quat, quat_to_matrix, slerp

finite = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(finite, finite, finite, finite, finite, finite, st.floats(0.1, 5.0))
def test_boundary_conditions(q0, q1, v0, v1, a0, a1, T):
    seg = QuinticSegment.make(q0, q1, T, v0, v1, a0, a1)
    q, qd, qdd = seg.evaluate(np.array([0.0, T]))
    # 1e-12 relative to each quantity's own scale (rad, rad/s, rad/s^2 over this segment).
    scale_q = max(1.0, abs(q0), abs(q1), abs(v0) * T, abs(v1) * T, abs(a0) * T * T, abs(a1) * T * T)
    np.testing.assert_allclose(q[:, 0], [q0, q1], atol=1e-12 * scale_q, rtol=0)
    np.testing.assert_allclose(qd[:, 0], [v0, v1], atol=1e-12 * scale_q / T, rtol=0)
    np.testing.assert_allclose(qdd[:, 0], [a0, a1], atol=1e-12 * scale_q / T**2, rtol=0)
    # The paper's Eq. 3 coefficients describe the same polynomial.
    c = quintic_coefficients(q0, q1, T, v0, v1, a0, a1)
    assert np.polyval(c[::-1, 0], T) == pytest.approx(q1, abs=1e-9)


def test_derivatives_are_finite_differences():
    seg = QuinticSegment.make(
        [0.2, -1.0], [1.5, 0.3], 1.3, [0.1, 0.0], [-0.2, 0.4], [0.5, 0], [0, 1]
    )
    t = np.linspace(0.01, 1.29, 50)
    h = 1e-6
    qp, qdp, qddp = seg.evaluate(t + h)
    qm, qdm, qddm = seg.evaluate(t - h)
    _, qd, qdd = seg.evaluate(t)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-7)
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-6)
    np.testing.assert_allclose((qddp - qddm) / (2 * h), seg.jerk(t), atol=1e-5)


def test_rest_to_rest_peaks_closed_form():
    dq, T = 0.8, 1.7
    seg = QuinticSegment.make([0.0], [dq], T)
    pv, pa = seg.peaks()
    assert pv[0] == pytest.approx(V_PEAK * dq / T, rel=1e-12)
    assert pa[0] == pytest.approx(A_PEAK * dq / T**2, rel=1e-12)


def test_matches_robotics_toolbox_jtraj():
    rtb = pytest.importorskip("roboticstoolbox")
    q0, q1 = np.array([0.1, -0.5, 1.0]), np.array([1.2, 0.4, -0.3])
    t = np.linspace(0, 2.0, 101)
    ours = jtraj(q0, q1, t)
    theirs = rtb.jtraj(q0, q1, t)
    np.testing.assert_allclose(ours.q, theirs.q, atol=1e-12)
    np.testing.assert_allclose(ours.qd, theirs.qd, atol=1e-12)
    np.testing.assert_allclose(ours.qdd, theirs.qdd, atol=1e-12)


def test_jtraj_closed_form():
    # q(t) = q0 + dq (10 u^3 - 15 u^4 + 6 u^5), u = t / T: the same polynomial as quintic_scaling.
    t = np.linspace(0, 2.0, 11)
    out = jtraj([0.0], [2.0], t)
    s, ds, dds = quintic_scaling(t / 2.0)
    np.testing.assert_allclose(out.q[:, 0], 2.0 * s, atol=1e-14)
    np.testing.assert_allclose(out.qd[:, 0], 2.0 * ds / 2.0, atol=1e-14)
    np.testing.assert_allclose(out.qdd[:, 0], 2.0 * dds / 4.0, atol=1e-13)


waypoints = st.lists(st.lists(st.floats(-2.5, 2.5), min_size=3, max_size=3), min_size=2, max_size=5)
limits = st.lists(st.floats(0.2, 5.0), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(waypoints, limits, limits)
def test_stop_mode_tight_and_within_limits(W, vmax, amax):
    W, vmax, amax = np.array(W), np.array(vmax), np.array(amax)
    tr = joint_trajectory(W, Limits(vmax, amax), via="stop", dt=0.001)
    for k, seg in enumerate(tr.segments):
        t = np.linspace(0.0, seg.duration, 2001)
        _, qd, qdd = seg.evaluate(t)
        pv, pa = np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)
        assert np.all(pv <= vmax * (1 + 1e-9)) and np.all(pa <= amax * (1 + 1e-9))
        if np.max(np.abs(W[k + 1] - W[k])) > 1e-6:
            ratio = np.maximum(pv / vmax, pa / amax)
            assert ratio.max() >= 0.99  # the time is tight, not padded
    assert Limits(vmax, amax).within(*tr.peaks(), rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(waypoints, limits, limits)
def test_continuous_mode_within_limits(W, vmax, amax):
    W, vmax, amax = np.array(W), np.array(vmax), np.array(amax)
    tr = joint_trajectory(W, Limits(vmax, amax), via="continuous", dt=0.001)
    pv, pa = tr.peaks()
    assert Limits(vmax, amax).within(pv, pa, rel=1e-9), (pv / vmax, pa / amax)
    q, _, _ = tr.at(tr.node_times)
    np.testing.assert_allclose(q, W, atol=1e-9)


def test_continuous_is_faster_through_monotone_vias():
    W = np.array([[0.0, 0.0], [0.5, 0.3], [1.0, 0.6], [1.5, 0.9]])
    stop = joint_trajectory(W, Limits([1.0, 1.0], [2.0, 2.0]), via="stop")
    cont = joint_trajectory(W, Limits([1.0, 1.0], [2.0, 2.0]), via="continuous")
    assert cont.duration < 0.9 * stop.duration
    assert np.abs(cont.qd[np.searchsorted(cont.t, cont.node_times[1])]).max() > 0.1


def test_trajectory_fields_and_sampling():
    r = get_robot("puma560")
    W = np.array([r.home, r.home + 0.3, r.home - 0.2])
    tr = joint_trajectory(W, r.limits)
    assert tr.segment_durations.shape == (2,)
    np.testing.assert_allclose(
        tr.node_times, [0, tr.segment_durations[0], tr.segment_durations.sum()]
    )
    np.testing.assert_allclose(tr.angular_displacement(), [[0.3] * 6, [-0.5] * 6])
    assert tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(tr.duration)
    assert np.all(np.diff(tr.t) > 0)
    s = tr.sample(0.01)  # every 10 ms from 0, the end included, through the waypoints
    np.testing.assert_allclose(np.diff(s.t)[:-1], 0.01, atol=1e-12)
    assert s.t[-1] == pytest.approx(tr.duration, abs=1e-12) and np.diff(s.t)[-1] <= 0.01 + 1e-12
    np.testing.assert_allclose(s.q[-1], W[-1], atol=1e-12)
    np.testing.assert_allclose(tr.at(tr.node_times)[0], W, atol=1e-12)
    # Each segment's duration is the rest-to-rest formula.
    assert tr.segment_durations[0] == pytest.approx(
        rest_to_rest_duration(W[1] - W[0], r.limits)
    )
    ee = tool_positions(r, tr.q)
    assert ee.shape == (len(tr.t), 3) and path_length(ee) > 0
    # Times in any order (and outside the ends, clamped) give each time's own samples, the same
    # bits as in order: the ordered times take the segments' runs as slices, the rest masks.
    t = np.random.default_rng(0).permutation(np.append(tr.t[::7], [-1.0, tr.duration + 1.0]))
    order = np.argsort(t, kind="stable")
    for a, b in zip(tr.at(t), tr.at(t[order]), strict=True):
        assert np.array_equal(a[order], b)
    np.testing.assert_allclose(tr.at(t[order])[0][[0, -1]], W[[0, -1]], atol=1e-12)


def test_round_to_control_step():
    tr = joint_trajectory([[0.0], [1.0]], Limits([1.0], [1.0]), round_to=0.01)
    assert abs(tr.duration / 0.01 - round(tr.duration / 0.01)) < 1e-9


@pytest.mark.parametrize(
    "W, via, match",
    [
        ([[0.0, 0.0]], "stop", r"nodes: expected \(K\+1 >= 2, n\)"),
        ([[0.0, np.nan], [1.0, 1.0]], "stop", "finite"),
        ([[0.0, 0.0], [1.0, 1.0]], "smooth", "via"),
    ],
)
def test_bad_inputs(W, via, match):
    with pytest.raises(TrajectoryError, match=match):
        joint_trajectory(W, Limits([1.0, 1.0], [1.0, 1.0]), via=via)


def _line_distance(p, a, b):
    d = (b - a) / np.linalg.norm(b - a)
    v = p - a
    return np.linalg.norm(v - np.outer(v @ d, d), axis=1)


def test_cartesian_straight_line_6dof_with_slerp_orientation():
    r = get_robot("puma560")
    T0 = fkine(r, r.home)
    T1 = T0.copy()
    T1[:3, 3] += [-0.05, 0.25, 0.1]
    Rz = quat_to_matrix(np.array([np.cos(0.3), 0, 0, np.sin(0.3)]))
    T1[:3, :3] = Rz @ T0[:3, :3]
    tr = cartesian_trajectory(r, r.home, [T1], r.limits)
    T = fkine(r, tr.q)
    assert _line_distance(T[:, :3, 3], T0[:3, 3], T1[:3, 3]).max() < 1e-6
    # Orientation follows the slerp of the path fraction reached.
    s = np.linalg.norm(T[:, :3, 3] - T0[:3, 3], axis=1) / np.linalg.norm(T1[:3, 3] - T0[:3, 3])
    expect = quat_to_matrix(slerp(matrix_to_quat(T0[:3, :3]), matrix_to_quat(T1[:3, :3]), s))
    R_err = np.swapaxes(expect, 1, 2) @ T[:, :3, :3]
    angle = np.arccos(np.clip((np.trace(R_err, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert angle.max() < 1e-6
    assert r.limits.within(*tr.peaks(), rel=1e-9)
    np.testing.assert_allclose(T[-1], T1, atol=1e-6)


def test_cartesian_straight_line_5dof_free_about_approach():
    # The 5-DOF arm cannot follow an arbitrary orientation: its IK weights drop the rotation
    # about the approach axis (tool z), so the approach axis follows the slerp (here it stays
    # pointing down) while the roll about it is free.
    from planners.ik import solve_ik
    from planners.transforms import pose

    r = get_robot("vx300")
    start = solve_ik(r, pose([0.35, 0.05, 0.15], [0.0, np.pi, 0.0]), seed=0)  # pointing down
    assert start.success
    q_start = start.q
    T0 = fkine(r, q_start)
    T1 = ctraj(T0, T0, [1.0])[0]
    T1[:3, 3] += [0.08, 0.12, -0.05]
    tr = cartesian_trajectory(r, q_start, [T1], r.limits)
    T = fkine(r, tr.q)
    assert _line_distance(T[:, :3, 3], T0[:3, 3], T1[:3, 3]).max() < 1e-6
    cos = np.clip(T[:, :3, 2] @ T0[:3, 2], -1, 1)
    assert np.arccos(cos).max() < 1e-6
    assert r.limits.within(*tr.peaks(), rel=1e-9)


def test_cartesian_unreachable_line_is_an_error():
    r = get_robot("vx300")
    T0 = fkine(r, r.home)
    T1 = T0.copy()
    T1[:3, 3] = [1.5, 0.0, 0.4]
    with pytest.raises(TrajectoryError, match="segment 1"):
        cartesian_trajectory(r, r.home, [T1], r.limits)


def test_cartesian_ee_velocity_eq7():
    """Eq. (7): on a line the tool velocity is dp/ds s_dot, along the line; through the
    Jacobian, J(q) qd, it matches finite differences of the tool positions."""
    from planners.kinematics import jacobian

    r = get_robot("puma560")
    T0 = fkine(r, r.home)
    T1 = T0.copy()
    T1[:3, 3] += [0.0, 0.2, 0.0]
    tr = cartesian_trajectory(r, r.home, [T1], r.limits)
    seg = tr.segments[0]
    tau = tr.t
    _, sd, _ = seg.law(tau)
    v = np.einsum("nij,nj->ni", jacobian(r, tr.q)[:, :3], tr.qd)
    np.testing.assert_allclose(v, sd[:, None] * (T1[:3, 3] - T0[:3, 3]), atol=1e-6)
    ee = tool_positions(r, tr.q)
    fd = np.gradient(ee, tau, axis=0)
    np.testing.assert_allclose(fd[2:-2], v[2:-2], atol=2e-5)


def test_continuous_falls_back_towards_stop_where_no_duration_fits(monkeypatch):
    import planners.trajectory as tr

    real = tr.tight_duration
    calls = []

    def picky(q0, q1, v0, v1, limits, step):
        calls.append((np.abs(v0).max(), np.abs(v1).max()))
        if max(np.abs(v0).max(), np.abs(v1).max()) > 0.15:  # pretend: no duration fits these
            raise TrajectoryError("no duration keeps this segment within the limits")
        return real(q0, q1, v0, v1, limits, step)

    monkeypatch.setattr(tr, "tight_duration", picky)
    W = np.array([[0.0, 0.0], [0.5, 0.3], [1.0, 0.6], [1.5, 0.9]])
    traj = joint_trajectory(W, Limits([1.0, 1.0], [2.0, 2.0]), via="continuous")
    _, qd, _ = traj.at(traj.node_times)
    assert np.abs(qd).max() <= 0.15  # the via velocities were halved until they fitted
    assert np.abs(qd[1:-1]).max() > 0  # but not all the way to a stop
    assert Limits([1.0, 1.0], [2.0, 2.0]).within(*traj.peaks(), rel=1e-9)
    q, _, _ = traj.at(traj.node_times)
    np.testing.assert_allclose(q, W, atol=1e-12)


def test_cartesian_fallback_is_reported():
    robot = get_robot("vx300")
    far = fkine(robot, robot.home)
    far[:3, 3] = [0.9, 0.0, 0.3]  # beyond reach along the line
    q_end = robot.home + 0.3
    traj = cartesian_trajectory(
        robot, robot.home, [far], Limits(robot.max_velocity, robot.max_acceleration), fallback_q=[q_end]
    )
    assert traj.kind == "mixed" and "joint interpolation used for segment 1" in traj.notes[0]
    np.testing.assert_allclose(traj.q[-1], q_end, atol=1e-12)


@pytest.mark.parametrize("timing", ["quintic", "time_optimal"])
def test_a_repeated_pose_is_a_rest_of_one_step(timing, caplog):
    """A zero-length line (the same waypoint twice) is a 1 ms rest, in Cartesian and in joint
    interpolation and under either time law: no line tracked, nothing divided by its length,
    no library warning."""
    r = get_robot("puma560")
    q1 = r.home + np.array([0.3, -0.2, 0.2, 0.1, 0.3, 0.0])
    T1 = fkine(r, q1)
    with np.errstate(all="raise"), caplog.at_level("DEBUG"):
        tr = cartesian_trajectory(r, r.home, [T1, T1, T1], r.limits, timing=timing)
        joint = joint_trajectory([r.home, q1, q1, q1], r.limits, timing=timing)
    for t in (tr, joint):
        assert t.segment_durations[1] == t.segment_durations[2] == pytest.approx(1e-3)
        assert t.segment_durations[0] > 0.1
        np.testing.assert_array_equal(t.nodes[1], t.nodes[2])
        rest = (t.t > t.node_times[1] + 1e-9) & (t.t < t.node_times[3] - 1e-9)
        assert np.all(t.qd[rest] == 0.0) and np.all(t.q[rest] == t.nodes[1])
    assert not [rec for rec in caplog.records if rec.levelno >= 30], caplog.text
    assert tr.kind == "cartesian"  # a rest is no fallback


def test_pieces_join_unsampled_into_the_same_trajectory():
    """The avoiding path's kept segments join unsampled (concatenate samples the whole once):
    the same bits as joining sampled pieces, a Cartesian line among them; an unsampled piece
    holds no samples but samples itself on demand."""
    r = get_robot("puma560")
    line = cartesian_trajectory(r, r.home, [fkine(r, r.home), fkine(r, r.home + 0.15)], r.limits)
    assert any(isinstance(seg, CartesianSegment) for seg in line.segments)
    quintic = joint_trajectory(np.stack([line.nodes[-1], r.home - 0.1]), r.limits)
    parts = [(line.segments, line.nodes, "cartesian"), (quintic.segments, quintic.nodes, "joint")]
    sampled = concatenate([assemble(s, n, 0.001, k) for s, n, k in parts])
    joined = concatenate([unsampled(s, n, 0.001, k) for s, n, k in parts])
    for name in ("t", "q", "qd", "qdd", "node_times"):
        assert np.array_equal(getattr(joined, name), getattr(sampled, name)), name
    assert joined.kind == sampled.kind == "mixed"
    piece = unsampled(*parts[0][:2], 0.001, "cartesian")
    assert piece.t.size == 0 and np.array_equal(piece.sample(0.001).q, line.q)
