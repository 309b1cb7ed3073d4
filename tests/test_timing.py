"""Time laws: the time-optimal method against closed forms and its limits, densely checked."""

from dataclasses import replace

import numpy as np
import pytest

from planners import fkine, get_robot
from planners.limits import Limits
from planners.quintic import quintic_scaling
from planners.scenario import demo_scenarios, load_scenario
from planners.segments import TimedLineSegment, cartesian_segment
from planners.timing import (
    demand_reparametrisation,
    path_scaling,
    quintic_optimal_law,
    time_optimal_law,
)
from planners.trajectory import joint_trajectory
from planners.transforms import pose


@pytest.mark.parametrize(
    "dq, v, a",
    [
        ([1.0, 2.0], [1.0, 1.0], [2.0, 2.0]),  # velocity-limited: cruise at 1 rad/s on joint 2
        ([0.1, 0.05], [1.0, 1.0], [2.0, 2.0]),  # acceleration-limited: bang-bang
        ([0.3, -0.9, 0.2], [1.0, 3.0, 1.0], [4.0, 2.0, 4.0]),
    ],
)
def test_time_optimal_line_is_the_closed_form(dq, v, a):
    dq, v, a = np.array(dq), np.array(v), np.array(a)
    seg = TimedLineSegment.make(np.zeros_like(dq), dq, Limits(v, a))
    # The slowest joint sets the path's limits: s_dot <= min v/|dq|, s_ddot <= min a/|dq|.
    sd, sdd = np.min(v / np.abs(dq)), np.min(a / np.abs(dq))
    expected = 1 / sd + sd / sdd if sd * sd / sdd < 1 else 2 * np.sqrt(1 / sdd)
    assert seg.duration == pytest.approx(expected, rel=1e-6)
    t = np.linspace(0, seg.duration, 20001)
    q, qd, qdd = seg.evaluate(t)
    assert np.all(np.abs(qd).max(0) <= v * (1 + 1e-9)) and np.all(
        np.abs(qdd).max(0) <= a * (1 + 1e-9)
    )
    np.testing.assert_allclose(q[-1], dq, atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0, atol=1e-9)
    fd = np.gradient(q, t, axis=0)
    np.testing.assert_allclose(fd[1:-1], qd[1:-1], atol=2e-3 * np.abs(qd).max())


def test_time_optimal_cartesian_line_beats_the_quintic_within_the_limits():
    robot = get_robot("puma560")
    q0 = np.array([0.2, 0.6, -2.6, 0.1, 0.7, 0.0])
    from planners import fkine

    T0 = fkine(robot, q0)
    T1 = pose(T0[:3, 3] + [0.0, 0.25, -0.1])
    T1[:3, :3] = T0[:3, :3]
    kw = dict(weights=np.ones(6), limits=robot.limits)
    quintic = cartesian_segment(robot, q0, T1, **kw)
    optimal = cartesian_segment(robot, q0, T1, timing="time_optimal", **kw)
    assert optimal.duration < quintic.duration
    t = np.linspace(0, optimal.duration, 6001)
    q, qd, qdd = optimal.evaluate(t)
    assert np.all(np.abs(qd).max(0) <= robot.max_velocity * (1 + 1e-6))
    assert np.all(np.abs(qdd).max(0) <= robot.max_acceleration * (1 + 1e-6))
    # Time-optimal: some limit is active nearly all the way (a law with slack anywhere for a
    # stretch of the line could go faster there); the quintic rides a limit only near its peak.
    ratio = robot.limits.ratio(qd, qdd)
    assert np.mean(ratio > 0.97) > 0.9
    _, qd5, qdd5 = quintic.evaluate(np.linspace(0, quintic.duration, 6001))
    assert np.mean(robot.limits.ratio(qd5, qdd5) > 0.97) < 0.5
    ee = fkine(robot, q)[:, :3, 3]  # still on the straight line
    d = T1[:3, 3] - T0[:3, 3]
    off = (ee - T0[:3, 3]) - ((ee - T0[:3, 3]) @ d / (d @ d))[:, None] * d
    assert np.abs(off).max() < 1e-6


def test_time_optimal_demo_is_clean_and_faster(demo_plans):
    from sim.evaluate import evaluate

    path = next(p for p in demo_scenarios() if p.stem == "vx300_table")
    sc = replace(load_scenario(path), timing="time_optimal")
    ev = evaluate(sc)
    m = ev.metrics()
    assert m["clean"] and m["scenario"]["timing_method"] == "time_optimal"
    quintic = demo_plans["vx300_table"][1]
    assert ev.result.shortest.total_time < 0.95 * quintic.shortest.total_time
    for name in ("shortest", "avoiding"):
        p = m["paths"][name]
        assert np.all(
            np.asarray(p["peak_velocity_rad_s"]["planned"])
            <= np.asarray(p["peak_velocity_rad_s"]["limit"]) * (1 + 1e-6)
        )
        assert np.all(
            np.asarray(p["peak_acceleration_rad_s2"]["planned"])
            <= np.asarray(p["peak_acceleration_rad_s2"]["limit"]) * (1 + 1e-6)
        )
    stop = joint_trajectory(
        np.array([sc.robot.home, sc.robot.home + 0.3]),
        Limits(sc.robot.max_velocity, sc.robot.max_acceleration),
        timing="time_optimal",
        via="continuous",
    )
    assert stop.via == "stop" and stop.notes == ("time_optimal rests at every node",)



class SplinePath:
    """A joint path Q(s) as a cubic spline through samples: a GeometricPath with knots."""

    def __init__(self, s, Q):
        from scipy.interpolate import CubicSpline

        self.spline, self.knots = CubicSpline(s, Q, axis=0), s

    def __call__(self, s, order=0):
        return self.spline(s, order)


def _assert_within_limits(law, path, v, a):
    """A time law's joint velocities and accelerations on 200,001 samples are within the
    limits v, a (1e-9 relative); returns s, s_dot, s_ddot there."""
    x, xd, xdd = law(np.linspace(0.0, law.duration, 200_001))
    qd = path(x, 1) * xd[:, None]
    qdd = path(x, 2) * (xd * xd)[:, None] + path(x, 1) * xdd[:, None]
    assert np.all(np.abs(qd).max(axis=0) <= v * (1 + 1e-9))
    assert np.all(np.abs(qdd).max(axis=0) <= a * (1 + 1e-9))
    return x, xd, xdd

def test_quintic_in_optimal_time_follows_a_sharp_spot_within_twice_optimal():
    """A joint path with one sharp spot (joint 2 swings through a steep tanh at s = 0.5): a
    quintic in the demand coordinate is held hostage by it (> 2x the time-optimal duration);
    the quintic in the time-optimal law's own time is within 2x, rests smoothly at both ends and
    keeps the limits on a dense check (1e-9 relative)."""
    from planners.timing import (
        QuinticOptimalLaw,
        demand_reparametrisation,
        path_duration,
        quintic_optimal_law,
        time_optimal_law,
        velocity_bound,
    )

    s = np.linspace(0.0, 1.0, 801)
    Q = np.stack([s, 0.4 * np.tanh((s - 0.5) / 0.004)], axis=1)
    path = SplinePath(s, Q)
    v, a = np.array([1.0, 1.0]), np.array([2.0, 2.0])
    limits = Limits(v, a)
    optimal = time_optimal_law(path, limits, knots=s)
    demand = path_duration(path, demand_reparametrisation(path, limits), limits)
    assert demand > 2.0 * optimal.duration  # the case this law exists for
    law = quintic_optimal_law(optimal, path, limits)
    assert optimal.duration <= law.duration <= 2.0 * optimal.duration
    assert law.duration > 1.5 * velocity_bound(path, limits)
    x, xd, xdd = _assert_within_limits(law, path, v, a)
    assert x[0] == 0.0 and x[-1] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose([xd[0], xd[-1], xdd[0], xdd[-1]], 0.0, atol=1e-9)
    # At a fixed fraction of the run, doubling T halves the path velocity and quarters the
    # path-acceleration (the property the duration is computed from).
    slow = QuinticOptimalLaw(optimal, 2.0 * law.duration)
    u = np.array([0.1, 0.37, 0.5, 0.8])
    _, sd1, _ = law(u * law.duration)
    _, sd2, _ = slow(u * slow.duration)
    np.testing.assert_allclose(sd2, 0.5 * sd1, rtol=1e-12)


def test_time_optimal_refines_its_grid_where_a_limit_breaks_between_grid_points(monkeypatch):
    """A sharp spot narrower than toppra's grid spacing (a tanh swing 0.001 wide, no knots
    given): toppra keeps the limits only at its grid points, so a uniform slow-down would slow
    the whole path. The law splits the grid intervals where the dense check finds a limit
    broken and solves again: within 1 % of toppra on a grid 25x as dense (itself slowed to keep
    the limits on the same check), within the limits on a 200,001-sample check, and far faster
    than the law without refinement."""
    import planners.timing as timing

    s = np.linspace(0.0, 1.0, 4001)
    Q = np.stack([s, 0.3 * np.tanh((s - 0.4123) / 0.001)], axis=1)
    path = SplinePath(s, Q)
    v, a = np.array([1.0, 1.5]), np.array([2.0, 3.0])
    limits = Limits(v, a)
    law = timing.time_optimal_law(path, limits)
    _assert_within_limits(law, path, v, a)
    monkeypatch.setattr(timing, "GRID", 25 * (timing.GRID - 1) + 1)
    monkeypatch.setattr(timing, "REFINE_ROUNDS", 0)
    dense = timing.time_optimal_law(path, limits, margin=0.0)
    assert law.duration <= 1.01 * dense.duration
    monkeypatch.setattr(timing, "GRID", 401)
    coarse = timing.time_optimal_law(path, limits)
    assert coarse.duration > 1.2 * law.duration


def test_demand_reparametrisation_slows_only_at_the_sharp_spot():
    """A joint path with one sharp turn: a quintic in s is held hostage by it for the whole
    line; a quintic in the demand coordinate slows down there only, within the limits."""
    from planners.timing import demand_reparametrisation, path_duration, path_scaling

    s = np.linspace(0, 1, 801)
    Q = np.stack([2.0 * s, 0.3 * np.tanh((s - 0.5) / 0.01)], axis=1)
    path = SplinePath(s, Q)
    vmax, amax = np.array([1.0, 1.0]), np.array([2.0, 2.0])
    limits = Limits(vmax, amax)
    plain = path_duration(path, None, limits)
    reparam = demand_reparametrisation(path, limits)
    fast = path_duration(path, reparam, limits)
    assert fast < 0.5 * plain
    u = np.linspace(0, 1, 20001)  # denser than the duration's own grid
    ss, sd, sdd = path_scaling(reparam, u, fast)
    qd = path(ss, 1) * sd[:, None]
    qdd = path(ss, 2) * (sd * sd)[:, None] + path(ss, 1) * sdd[:, None]
    assert np.all(np.abs(qd).max(0) <= vmax * (1 + 1e-3))
    assert np.all(np.abs(qdd).max(0) <= amax * (1 + 1e-3))
    assert np.all(np.diff(ss) >= 0) and ss[0] == 0 and ss[-1] == pytest.approx(1)


@pytest.mark.parametrize(
    "dq, v, a",
    [([1.0, 2.0], [1.0, 1.0], [2.0, 2.0]), ([0.1, 0.05], [1.0, 1.0], [2.0, 2.0]),
     ([0.3, -0.9, 0.2], [1.0, 3.0, 1.0], [4.0, 2.0, 4.0])],
)  # fmt: skip
def test_the_time_bound_of_a_joint_line_is_its_optimum(dq, v, a):
    """On a straight joint line the bound is the slowest joint's bang-bang time: the closed form
    of the time-optimal duration (test_time_optimal_line_is_the_closed_form)."""
    from planners.timing import time_bound, velocity_bound

    dq, v, a = np.array(dq), np.array(v), np.array(a)
    s = np.linspace(0.0, 1.0, 11)
    path = SplinePath(s, s[:, None] * dq)
    sd, sdd = np.min(v / np.abs(dq)), np.min(a / np.abs(dq))
    expected = 1 / sd + sd / sdd if sd * sd / sdd < 1 else 2 * np.sqrt(1 / sdd)
    assert time_bound(path, Limits(v, a)) == pytest.approx(expected, rel=1e-9)
    assert velocity_bound(path, Limits(v, a)) < expected


def test_the_time_bound_lies_under_the_time_optimal_duration():
    """On random winding joint paths (each joint turning several times) the bound is at most
    the time-optimal duration, at least the velocity-only bound, and far above it where the
    joints turn (each turn a rest of that joint)."""
    from planners.timing import time_bound, time_optimal_law, velocity_bound

    rng = np.random.default_rng(8)
    s = np.linspace(0.0, 1.0, 401)
    gains = []
    for _ in range(12):
        n = int(rng.integers(2, 7))
        amp, freq, phase = rng.uniform(0.05, 1.0, n), rng.uniform(0.5, 4.0, n), rng.uniform(0, 6, n)
        Q = amp * np.sin(2 * np.pi * freq * s[:, None] + phase) + rng.normal(0, 0.5, n) * s[:, None]
        path = SplinePath(s, Q)
        limits = Limits(rng.uniform(0.5, 3.0, n), rng.uniform(1.0, 6.0, n))
        optimal = time_optimal_law(path, limits, knots=s).duration
        bound, velocity = time_bound(path, limits), velocity_bound(path, limits)
        assert velocity <= bound * (1 + 1e-12) and bound <= optimal * (1 + 1e-6)
        gains.append(bound / velocity)
    assert max(gains) > 1.5


@pytest.mark.parametrize("width", [3, 4, 100, 101])
def test_the_demand_filters_are_scipys(width):
    """The running maximum and the Gaussian smoothing of the demand coordinate equal
    scipy.ndimage's maximum_filter1d and gaussian_filter1d (mode "nearest"), which they replace
    so that a fresh process does not import scipy.ndimage for them."""
    from scipy.ndimage import gaussian_filter1d, maximum_filter1d

    from planners.timing import gaussian_smooth, running_max

    x = np.random.default_rng(width).lognormal(0.0, 1.0, 2001)
    x[700:705] = 50.0  # a sharp spot
    np.testing.assert_array_equal(running_max(x, width), maximum_filter1d(x, width, mode="nearest"))
    np.testing.assert_allclose(gaussian_smooth(x, width / 2),
                               gaussian_filter1d(x, width / 2, mode="nearest"), rtol=1e-12)  # fmt: skip


def test_limit_ratio_is_the_largest_scaled_demand_per_sample():
    """Limits.ratio against its definition, max_j max(|qd_j| / v_j, sqrt(|qdd_j| / a_j)), for
    one sample, a batch and a batch of batches (its joint-by-joint maximum must give the same
    values as NumPy's reduction)."""
    rng = np.random.default_rng(3)
    limits = Limits(velocity=rng.uniform(0.5, 3.0, 6), acceleration=rng.uniform(1.0, 9.0, 6))
    for shape in [(6,), (50, 6), (4, 7, 6)]:
        qd, qdd = rng.normal(size=shape), rng.normal(size=shape)
        expected = np.maximum((np.abs(qd) / limits.velocity).max(axis=-1),
                              np.sqrt((np.abs(qdd) / limits.acceleration).max(axis=-1)))  # fmt: skip
        got = limits.ratio(qd, qdd)
        assert np.shape(got) == shape[:-1]
        assert np.array_equal(got, expected)


def test_the_compiled_chain_rule_ratio_is_the_numpy_one_to_the_bit():
    """Limits.chain_ratio (one compiled pass) equals Limits.ratio of the chain rule's products,
    bit for bit, on random samples with zeros, NaN and infinities among them, one joint or
    six, one sample or thousands."""
    rng = np.random.default_rng(31)
    for name in ("puma560", "vx300"):
        limits = get_robot(name).limits
        for N in (1, 2, 5000):
            n = limits.velocity.size
            d1, d2 = rng.normal(0.0, 2.0, (N, n)), rng.normal(0.0, 50.0, (N, n))
            s1, s2 = rng.normal(0.0, 1.0, N), rng.normal(0.0, 3.0, N)
            d1[rng.random((N, n)) < 0.05] = 0.0
            if N > 2:
                d1[3, 1], d2[7, 0], s1[11], s2[13] = np.nan, np.inf, -np.inf, np.nan
            numpy = limits.ratio(d1 * s1[:, None], d2 * (s1 * s1)[:, None] + d1 * s2[:, None])
            compiled = limits.chain_ratio(d1, d2, s1, s2)
            assert np.array_equal(numpy.view(np.int64), compiled.view(np.int64)), (name, N)
    one = replace(limits, velocity=limits.velocity[:1], acceleration=limits.acceleration[:1])
    d1, d2 = rng.normal(size=(9, 1)), rng.normal(size=(9, 1))
    s1, s2 = rng.normal(size=9), rng.normal(size=9)
    assert np.array_equal(one.chain_ratio(d1, d2, s1, s2),
                          one.ratio(d1 * s1[:, None], d2 * (s1 * s1)[:, None] + d1 * s2[:, None]))


def _optimal_numpy(law, tau):
    """OptimalTimeLaw.__call__ as it was written in NumPy (the compiled law's reference)."""
    k = law.stretch
    tt = np.clip(np.asarray(tau, float) / k, 0.0, law.t[-1])
    i = np.clip(np.searchsorted(law.t, tt, side="right") - 1, 0, len(law.t) - 2)
    ds = law.s[i + 1] - law.s[i]
    sdd = (law.sd[i + 1] ** 2 - law.sd[i] ** 2) / (2.0 * ds)
    h = tt - law.t[i]
    s = law.s[i] + law.sd[i] * h + 0.5 * sdd * h * h
    return np.clip(s, 0.0, 1.0), (law.sd[i] + sdd * h) / k, sdd / (k * k)


def _quintic_optimal_numpy(law, tau):
    u = np.clip(np.asarray(tau, float) / law.duration, 0.0, 1.0)
    T_opt, T = law.optimal.duration, law.duration
    q5, d5, dd5 = quintic_scaling(u)
    s, sd, sdd = _optimal_numpy(law.optimal, T_opt * q5)
    rate = T_opt * d5 / T
    return s, sd * rate, sdd * rate * rate + sd * T_opt * dd5 / (T * T)


def _path_scaling_numpy(reparam, u, T):
    sig, dsig, ddsig = quintic_scaling(u)
    if reparam is None:
        return sig, dsig / T, ddsig / T**2
    s, s1, s2 = reparam(sig), reparam(sig, 1), reparam(sig, 2)
    return np.clip(s, 0.0, 1.0), s1 * dsig / T, (s2 * dsig * dsig + s1 * ddsig) / T**2


def test_the_compiled_time_laws_are_their_numpy_forms_to_the_bit():
    """The time-optimal law, the quintic in its time and the quintic in a path coordinate
    (planners.kernels.laws) give NumPy's bits at times before, inside and after the law, in
    order and shuffled, at the grid's own arrival times, and at NaN; any shape of times."""
    robot = get_robot("vx300")
    T0 = fkine(robot, robot.home)
    path = cartesian_segment(robot, robot.home, pose(T0[:3, 3] + [0.08, -0.25, 0.05]),
                             weights=np.r_[1.0, 1, 1, 0, 0, 0], limits=robot.limits).path  # fmt: skip
    optimal = time_optimal_law(path, robot.limits, knots=path.knots)
    quintic = quintic_optimal_law(optimal, path, robot.limits)
    reparam = demand_reparametrisation(path, robot.limits)
    rng = np.random.default_rng(5)
    for law, reference, T in ((optimal, _optimal_numpy, optimal.duration),
                              (quintic, _quintic_optimal_numpy, quintic.duration)):  # fmt: skip
        tau = np.concatenate([np.linspace(-0.1 * T, 1.1 * T, 30001), optimal.t * optimal.stretch,
                              rng.uniform(-T, 2 * T, 3000), [np.nan, 0.0, T]])  # fmt: skip
        for times in (tau, rng.permutation(tau), tau[:12].reshape(3, 4)):
            for got, want in zip(law(times), reference(law, times), strict=True):
                assert got.shape == want.shape and np.array_equal(got, want, equal_nan=True)
    u = np.concatenate([np.linspace(0.0, 1.0, 20001), rng.uniform(0.0, 1.0, 2000)])
    for rp in (reparam, None):
        for T in (1.0, 0.37):
            for got, want in zip(path_scaling(rp, u, T), _path_scaling_numpy(rp, u, T), strict=True):
                assert np.array_equal(got, want)
