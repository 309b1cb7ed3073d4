"""Geometric paths: a tracked Cartesian line's configurations lie on the exact line."""

import numpy as np
import pytest

from planners import TrajectoryError, fkine, get_robot
from planners.ik import track_ik
from planners.path import ctraj, line_ik, track_cartesian_line
from planners.transforms import pose


@pytest.mark.parametrize("name, weights", [("puma560", np.ones(6)), ("vx300", [1, 1, 1, 0, 0, 0])])
def test_the_path_at_any_fraction_is_on_the_exact_line(name, weights):
    """At fractions between the IK grid's points (not only at them), at() gives configurations
    whose tool position is the line's within 1e-6 m, and a Q'(s) that is the derivative of
    those same configurations (finite differences of at() itself: one truth, not two)."""
    robot = get_robot(name)
    q0 = robot.home
    T0 = fkine(robot, q0)
    T1 = pose(T0[:3, 3] + [0.05, 0.2, -0.08])
    T1[:3, :3] = T0[:3, :3]
    path = track_cartesian_line(robot, q0, T1, weights=np.asarray(weights, float))
    s = np.sort(np.random.default_rng(0).uniform(0.01, 0.99, 400))
    q, dQ, ddQ = path.at(s)
    err = np.linalg.norm(fkine(robot, q)[:, :3, 3] - ctraj(T0, T1, s)[:, :3, 3], axis=1)
    assert err.max() <= 1e-6
    h = 1e-5
    fd = (path.at(s + h)[0] - path.at(s - h)[0]) / (2 * h)
    np.testing.assert_allclose(dQ, fd, rtol=1e-3, atol=1e-3)
    assert path.s_grid[0] == 0.0 and path.s_grid[-1] == 1.0 and np.all(np.diff(path.s_grid) > 0)


@pytest.mark.parametrize("name, weights", [("puma560", np.ones(6)), ("vx300", [1, 1, 1, 0, 0, 0]),
                                           ("puma560", [1, 1, 1, 0.5, 0.5, 0])])  # fmt: skip
def test_the_compiled_line_ik_is_track_ik_of_the_line_poses(name, weights):
    """line_ik (one compiled pass: poses, inverses and the polish) gives the bits of track_ik on
    ctraj's poses (with each guess's own tool rotation where the gains leave it free), from
    guesses near the line, far from it (LM runs out of iterations) and outside the joint range
    (clipped), in blocks large enough for threads."""
    robot = get_robot(name)
    w = np.asarray(weights, float)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q0 = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1]) * 0.5
        q1 = q0 + rng.normal(0.0, 0.3, robot.n)
        T0, T1 = fkine(robot, q0), fkine(robot, q1)
        s = np.sort(rng.uniform(0.0, 1.0, 700))
        guess = q0 + s[:, None] * (q1 - q0) + rng.normal(0.0, 0.02, (700, robot.n))
        guess[::7] += rng.normal(0.0, 1.0, (100, robot.n))  # far: LM may not get there
        guess[::11, 0] = robot.qlim[0, 1] + 0.5  # outside the range
        poses = ctraj(T0, T1, s)
        if not np.any(w[3:]):
            poses[:, :3, :3] = fkine(robot, guess)[:, :3, :3]
        expected = track_ik(robot, poses, guess, weights=w, iterations=10)
        got = line_ik(robot, T0, T1, s, guess, w)
        for a, b in zip(got, expected, strict=True):
            np.testing.assert_array_equal(a, b)
        assert (expected[1] > 1e-6).any() and (expected[1] <= 1e-6).any()  # both kinds met


def test_a_line_out_of_reach_names_the_segment():
    robot = get_robot("vx300")
    T0 = fkine(robot, robot.home)
    with pytest.raises(TrajectoryError, match="segment 3: the straight line leaves the arm's reach"):
        track_cartesian_line(
            robot, robot.home, pose(T0[:3, 3] + [1.5, 0.0, 0.0]), weights=np.r_[1.0, 1, 1, 0, 0, 0],
            label="segment 3",
        )  # fmt: skip


def test_a_line_into_a_joint_limit_says_which_joint():
    """Joint 1 starts 0.05 rad below its upper limit and the line's end needs it 0.3 rad beyond:
    the tracker stops at the limit and the error names the joint, not the reach."""
    robot = get_robot("puma560")
    q0 = robot.home.copy()
    q0[0] = robot.qlim[0, 1] - 0.05
    q1 = q0.copy()
    q1[0] += 0.35
    T1 = fkine(robot, q1)
    with pytest.raises(TrajectoryError, match="runs into the limit of joint 1 at s"):
        track_cartesian_line(robot, q0, T1, weights=np.r_[1.0, 1, 1, 0, 0, 0], label="segment 1")


def test_the_path_derivative_is_that_of_its_configurations_where_a_joint_takes_its_limit():
    """A random vx300 scene (position-only lines: two redundant joints) whose line drives a
    joint onto its limit part-way: the exact-line configurations turn a corner there, which the
    grid's spline rounded, so qd = Q'(s) s_dot was up to 0.028 rad/s off the configurations'
    own derivative (10 % for a millisecond). With the grid refined until the spline follows
    the exact line within SPLINE_TOL, the two agree at the simulation's 1 ms (0.0018 rad/s)."""
    from planners.generate import SuiteOptions, generate_suite
    from planners.plan import plan
    from planners.scenario import scenario_from_dict

    table = generate_suite(SuiteOptions(robot="vx300"), 2, seed=402)[1]
    result = plan(scenario_from_dict(table))
    lines = [s for s in result.shortest.trajectory.segments if hasattr(s, "path")]
    assert lines
    worst = 0.0
    for segment in lines:
        tau = np.arange(0.0, segment.duration, 1e-3)
        q, qd, _ = segment.evaluate(tau)
        worst = max(worst, np.abs(np.gradient(q, tau, axis=0) - qd)[2:-2].max())
    assert worst <= 0.005
