"""The not-a-knot cubic spline: SciPy's ``CubicSpline`` to the bit, without its imports."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.interpolate import CubicSpline as Reference

from planners.spline import CubicSpline


def _grids(rng):
    """Knots as the planners make them (uneven down to 1e-6, as a halved IK grid; dense and
    even, as a re-parametrisation) and at random, 2 to 60 of them, with 1-D and 2-D values."""
    for trial in range(90):
        m = int(rng.integers(2, 60)) if trial > 2 else trial + 2
        if trial % 3 == 0:
            x = np.cumsum(10.0 ** rng.uniform(-6, 0, m))
        elif trial % 3 == 1:
            x = np.linspace(0.0, 1.0, m)
        else:
            x = np.unique(rng.uniform(-2, 3, m))
        yield x, rng.normal(size=[(len(x),), (len(x), 6), (len(x), 5)][trial % 3])


def test_values_and_derivatives_are_scipys_bit_for_bit():
    rng = np.random.default_rng(7)
    cases = 0
    for x, y in _grids(rng):
        if len(x) < 2:
            continue
        ours, ref = CubicSpline(x, y), Reference(x, y, axis=0)
        # knots, points between and past them in any order, and in order (each piece from the
        # one before, some a few pieces on)
        wide = rng.uniform(x[0] - 0.2, x[-1] + 0.2, 100)
        at = np.concatenate([x, wide, np.sort(wide), np.sort(rng.uniform(x[0], x[-1], 7 * len(x)))])
        for nu in range(4):
            np.testing.assert_array_equal(ours(at, nu), ref(at, nu), err_msg=f"m={len(x)} nu={nu}")
            cases += 1
        assert ours(0.5 * (x[0] + x[-1])).shape == y.shape[1:]
        assert ours(at[:100].reshape(4, -1)).shape == (4, 25) + y.shape[1:]
    assert cases > 300


def test_it_interpolates_and_is_exact_on_cubics():
    """Not-a-knot ends reproduce a cubic exactly (a closed form, not SciPy)."""
    x = np.array([0.0, 0.1, 0.35, 0.4, 0.9, 1.0])
    f = lambda t: 2 * t**3 - t**2 + 0.5 * t - 3  # noqa: E731
    s = CubicSpline(x, f(x))
    t = np.linspace(-0.5, 1.5, 41)
    np.testing.assert_allclose(s(t), f(t), atol=1e-12)
    np.testing.assert_allclose(s(t, 1), 6 * t**2 - 2 * t + 0.5, atol=1e-11)
    np.testing.assert_allclose(s(t, 2), 12 * t - 2, atol=1e-10)
    np.testing.assert_allclose(s(t, 3), 12.0, atol=1e-9)


@pytest.mark.parametrize(
    "x, y, message",
    [([0.0], [1.0], "m >= 2"), ([0.0, 1.0], [1.0], "m >= 2"), ([[0.0, 1.0]], [[1.0, 2.0]], "m >= 2"),
     ([0.0, 1.0, 1.0], [1.0, 2.0, 3.0], "strictly increasing"),
     ([1.0, 0.0], [1.0, 2.0], "strictly increasing")],
)  # fmt: skip
def test_bad_knots_are_refused(x, y, message):
    with pytest.raises(ValueError, match=message):
        CubicSpline(x, y)
    with pytest.raises(ValueError, match="nu must be"):
        CubicSpline([0.0, 1.0], [0.0, 1.0])(0.5, 4)


def test_a_run_of_the_demos_imports_neither_scipy_interpolate_nor_scipy_spatial():
    """What a worker imports and a demo's plan (Cartesian lines, position-only waypoints) uses
    leave out the SciPy subpackages this module and the lazy rotations avoid (0.36-0.38 s a
    process). Run twice: compiling a kernel (a cold cache) imports scipy.linalg for numba's
    LAPACK bindings, a later run loads the kernels without it."""
    code = (
        "import sys, sim.app.job, sim.app.plots, planners.warmup\n"
        "from planners.plan import plan\n"
        "from planners.scenario import demo_scenarios, load_scenario\n"
        "plan(load_scenario(demo_scenarios()[0]))\n"
        "print(sorted(m for m in sys.modules if m.startswith(('scipy.interpolate', 'scipy.spatial',"
        " 'scipy.optimize', 'scipy.linalg'))))"
    )
    for _ in range(2):
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]", res.stdout
