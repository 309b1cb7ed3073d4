"""Cubic splines through samples with not-a-knot ends: SciPy's ``CubicSpline(x, y, axis=0)``
(its default ends), bit for bit, without importing ``scipy.interpolate``.

Every Cartesian line is tracked by IK on a grid and followed by a spline through it
(:mod:`planners.path`), and its time law re-parametrises the path by another
(:mod:`planners.timing`). ``scipy.interpolate`` brings ``scipy.optimize``, ``scipy.special``,
``scipy.linalg``, ``scipy.sparse`` and ``scipy.spatial`` with it: 0.36 s of each fresh process's
1.5 s of imports (``python -X importtime``), paid by ``armsim run``'s parent and by each of its
workers on every run. This module computes what SciPy computes, in its order: the slopes at the
knots from the same tridiagonal system, solved as LAPACK's ``dgtsv`` (SciPy's
``solve_banded((1, 1), ...)`` calls it; :mod:`planners.kernels.spline`), the same Hermite
coefficients, and ``PPoly``'s evaluation (each point's interval, the local power sum with its
derivative factors, in its order of operations). The test holds the results equal to SciPy's to the bit, values and
derivatives, inside and outside the knots.
"""

from __future__ import annotations

import numpy as np

from planners.kernels import as_input
from planners.kernels import spline as kspline


class CubicSpline:
    """The not-a-knot cubic spline through (``x`` (m,) strictly increasing, ``y`` (m, ...)),
    m >= 2 (two points: the line; three: the parabola), extrapolated past the ends by the end
    pieces. ``spline(x, nu)``: the value (nu = 0) or the nu-th derivative (nu = 1, 2, 3) at
    ``x`` (any shape), shaped ``x.shape + y.shape[1:]``.

    Attributes:
        x: (m,) the knots.
        c: (4, m - 1, ...) each piece's coefficients, highest power first, in ``x - x[i]``.
    """

    def __init__(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.ndim != 1 or len(x) < 2 or len(y) != len(x):
            raise ValueError(f"a spline needs x (m,) with m >= 2 and y (m, ...), got x {x.shape}, y {y.shape}")
        dx = np.diff(x)
        if not np.all(dx > 0):
            raise ValueError("a spline's x must be strictly increasing")
        dxr = dx.reshape((len(dx),) + (1,) * (y.ndim - 1))
        slope = np.diff(y, axis=0) / dxr
        s = _knot_slopes(x, dx, dxr, y, slope)
        t = (s[:-1] + s[1:] - 2 * slope) / dxr
        self.x = as_input(x)
        self.c = np.stack((t / dxr, (slope - s[:-1]) / dxr - t, s[:-1], y[:-1]))
        self._c = as_input(self.c.reshape(4, len(x) - 1, -1))  # (4, m - 1, k) for the kernel
        self._shape = y.shape[1:]

    @property
    def pieces(self) -> np.ndarray:
        """The coefficients as the kernels take them: (4, m - 1, k), k the values per knot."""
        return self._c

    def __call__(self, x, nu: int = 0) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if nu not in (0, 1, 2, 3):
            raise ValueError(f"nu must be 0, 1, 2 or 3, got {nu}")
        flat = as_input(x.ravel())
        out = np.empty((len(flat), self.c[0, 0].size))
        kspline.evaluate(self._c, self.x, flat, nu, out)
        return out.reshape(x.shape + self._shape)


def _knot_slopes(x, dx, dxr, y, slope) -> np.ndarray:
    """The spline's first derivative at each knot (m, ...), as SciPy's ``CubicSpline``."""
    n = len(x)
    if n == 2:  # the line
        return np.broadcast_to(slope[0], y.shape).copy()
    if n == 3:  # both not-a-knot conditions are one: the parabola through the points
        A = np.array([[1.0, 1.0, 0.0], [dx[1], 2 * (dx[0] + dx[1]), dx[0]], [0.0, 1.0, 1.0]])
        b = np.empty(y.shape)
        b[0] = 2 * slope[0]
        b[1] = 3 * (dxr[0] * slope[1] + dxr[1] * slope[0])
        b[2] = 2 * slope[1]
        return np.linalg.solve(A, b.reshape(3, -1)).reshape(y.shape)
    d = np.empty(n)
    d[1:-1] = 2 * (dx[:-1] + dx[1:])
    du = np.empty(n - 1)
    du[1:] = dx[:-1]
    dl = np.empty(n - 1)
    dl[:-1] = dx[1:]
    b = np.empty(y.shape)
    b[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
    # not-a-knot: the third derivative continuous across the second and the last-but-one knot
    d[0], du[0] = dx[1], x[2] - x[0]
    w = x[2] - x[0]
    b[0] = ((dxr[0] + 2 * w) * dxr[1] * slope[0] + dxr[0] ** 2 * slope[1]) / w
    d[-1], dl[-1] = dx[-2], x[-1] - x[-3]
    w = x[-1] - x[-3]
    b[-1] = (dxr[-1] ** 2 * slope[-2] + (2 * w + dxr[-1]) * dxr[-2] * slope[-1]) / w
    rhs = as_input(b.reshape(n, -1))
    if kspline.gtsv(dl, d, du, np.empty(n), rhs):
        raise ValueError("the spline's system is singular")  # not for increasing x
    return rhs.reshape(y.shape)
