"""The compiled time-optimal parameterisation (planners.kernels.topp) against toppra's, the
closed form of a bang-bang move, and its own constraints at the grid points."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from planners import get_robot
from planners.errors import TrajectoryError
from planners.kernels import topp
from planners.limits import Limits
from planners.timing import GRID, optimal_velocities, time_optimal_law


class SplinePath:
    """A random smooth joint path Q(s), s in [0, 1], through ``points`` (K, n)."""

    knots = None

    def __init__(self, points):
        self.spline = CubicSpline(np.linspace(0.0, 1.0, len(points)), points, bc_type="clamped")

    def __call__(self, s, order=0):
        return self.spline(np.atleast_1d(np.asarray(s, float)), order)


def _random_case(rng, n):
    points = np.cumsum(rng.normal(0.0, 0.6, (rng.integers(2, 7), n)), axis=0)
    limits = Limits(rng.uniform(0.5, 3.0, n), rng.uniform(1.0, 8.0, n))
    return SplinePath(points), limits


@pytest.mark.parametrize("seed", range(12))
def test_durations_are_toppras_on_random_paths(seed):
    rng = np.random.default_rng(seed)
    path, limits = _random_case(rng, int(rng.integers(1, 8)))
    ours = time_optimal_law(path, limits)
    theirs = time_optimal_law(path, limits, solver="toppra")
    assert ours.duration == pytest.approx(theirs.duration, rel=1e-4)


def test_durations_are_toppras_under_a_torque_limit():
    robot = get_robot("puma560")
    torque = np.array([5.0, 6.0, 2.0, 0.5, 0.5, 0.5])  # below what the acceleration limits need
    limits = robot.with_limits(max_torque=torque).limits
    path = SplinePath(np.stack([robot.home, robot.home + [1.2, -0.5, 0.8, 0.3, -0.4, 0.9]]))
    ours = time_optimal_law(path, limits)
    theirs = time_optimal_law(path, limits, solver="toppra")
    assert ours.duration == pytest.approx(theirs.duration, rel=1e-4)
    # The torque binds: the law without it is faster.
    free = time_optimal_law(path, Limits(robot.max_velocity, robot.max_acceleration))
    assert free.duration < 0.99 * ours.duration


def test_a_bang_bang_move_is_the_closed_form():
    """One joint, acceleration-limited: x = s_dot^2 rises as 2 a s / L and falls back."""
    s = np.linspace(0.0, 1.0, 101)
    L, acc = 0.5, 2.0
    d1 = np.full((s.size, 1), L)
    x = topp.reachability(s, np.full(s.size, np.inf), d1, np.zeros_like(d1), np.zeros_like(d1),
                          np.full_like(d1, -acc), np.full_like(d1, acc), np.ones(1, bool))  # fmt: skip
    np.testing.assert_allclose(x, 2.0 * acc / L * np.minimum(s, 1.0 - s), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_every_constraint_holds_at_the_grid_points_and_some_binds(seed):
    rng = np.random.default_rng(100 + seed)
    path, limits = _random_case(rng, 3)
    grid = np.linspace(0.0, 1.0, GRID)
    sd = optimal_velocities(path, limits, grid)
    x = sd * sd
    u = np.diff(x) / (2.0 * np.diff(grid))  # constant on each interval
    d1, d2 = path(grid, 1), path(grid, 2)
    qd = d1 * sd[:, None]
    assert np.all(np.abs(qd) <= limits.velocity * (1 + 1e-9))
    # Interpolated: the acceleration holds at both ends of each interval with its u.
    for end in (0, 1):
        k = slice(end, GRID - 1 + end)
        qdd = d1[k] * u[:, None] + d2[k] * x[k, None]
        assert np.all(np.abs(qdd) <= limits.acceleration * (1 + 1e-9) + 1e-12)
    # Time-optimal: at every inner grid point a velocity or an acceleration limit binds.
    ratio = np.maximum((np.abs(qd) / limits.velocity).max(axis=1),
                       (np.abs(d1[:-1] * u[:, None] + d2[:-1] * x[:-1, None])
                        / limits.acceleration).max(axis=1).tolist() + [0.0])  # fmt: skip
    assert np.median(ratio[1:-1]) > 0.999


def test_a_torque_below_the_static_load_has_no_law():
    def inverse_dynamics(q, qd, qdd):  # a unit inertia under a constant load of 2 N m
        return qdd + 2.0

    limits = Limits(np.ones(2), np.ones(2), np.ones(2), inverse_dynamics)
    path = SplinePath(np.array([[0.0, 0.0], [0.5, -0.3]]))
    assert optimal_velocities(path, limits, np.linspace(0.0, 1.0, 51)) is None
    with pytest.raises(TrajectoryError, match="armsim found none"):
        time_optimal_law(path, limits)


def test_an_unknown_solver_is_named():
    robot = get_robot("puma560")
    path = SplinePath(np.stack([robot.home, robot.home + 0.3]))
    with pytest.raises(TrajectoryError, match="solver must be one of"):
        time_optimal_law(path, robot.limits, solver="fast")
