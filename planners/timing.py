"""Time laws: when a geometric path's configurations are reached.

A geometric path is ``Q(s)`` for s in [0, 1] with derivatives ``Q'(s)``, ``Q''(s)`` (a joint
line, or a Cartesian line's IK-tracked joint path). A time law says s(t). Two methods
(``[timing] method`` of a scenario):

* ``quintic`` (the paper's, the default): a rest-to-rest quintic in a path coordinate (see
  :func:`planners.trajectory.demand_reparametrisation`); for a joint line the paper's closed
  form (:func:`planners.trajectory.rest_to_rest_duration`).
* ``time_optimal``: the time-optimal parameterisation under the joint velocity and acceleration
  limits, at rest at both ends, by TOPP-RA (toppra, Pham & Pham 2018: a well-kept library made
  for exactly this). Its profile has constant s_ddot between grid points, so s(t) is piecewise
  quadratic and evaluated exactly here; toppra enforces the limits at its grid points, and the
  law is then densely checked and, where a peak between grid points overshoots, slowed
  uniformly until every checked sample is within the limits (typically by < 0.1 %).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.errors import TrajectoryError

METHODS = ("quintic", "time_optimal")
GRID = 401  # toppra grid points per path
CHECK = 4001  # dense samples of the check


@dataclass(frozen=True, eq=False)
class OptimalTimeLaw:
    """s(t) piecewise quadratic through toppra's grid: ``s`` (G,), ``sd`` (G,) path
    velocities, ``t`` (G,) arrival times [s]; ``stretch`` >= 1 the uniform slow-down applied."""

    s: np.ndarray
    sd: np.ndarray
    t: np.ndarray
    stretch: float = 1.0

    @property
    def duration(self) -> float:
        return float(self.t[-1] * self.stretch)

    def __call__(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, s_dot, s_ddot at local times tau (N,) [s]."""
        k = self.stretch
        tt = np.clip(np.asarray(tau, float) / k, 0.0, self.t[-1])
        i = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, len(self.t) - 2)
        ds = self.s[i + 1] - self.s[i]
        sdd = (self.sd[i + 1] ** 2 - self.sd[i] ** 2) / (2.0 * ds)
        h = tt - self.t[i]
        s = self.s[i] + self.sd[i] * h + 0.5 * sdd * h * h
        return np.clip(s, 0.0, 1.0), (self.sd[i] + sdd * h) / k, sdd / (k * k)


def time_optimal_law(
    dQ, ddQ, max_velocity: np.ndarray, max_acceleration: np.ndarray, spline=None, knots=None
) -> OptimalTimeLaw:
    """The time-optimal law along a path given by ``spline`` (a scipy CubicSpline Q(s), or any
    callable ``Q(s, nu)``), rest to rest, within the limits (checked densely).

    Args:
        dQ, ddQ: callables s (N,) -> (N, n) of the path's first and second derivatives.
        knots: optional path fractions (a spline's knots) added to the uniform grid, so the
            grid is dense where the path is (an IK-tracked line near a singularity).
    """
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    grid = np.linspace(0.0, 1.0, GRID)
    if knots is not None:
        grid = np.unique(np.concatenate([grid, np.clip(np.asarray(knots, float), 0.0, 1.0)]))
        grid = grid[np.concatenate([[True], np.diff(grid) > 1e-9])]
    vlim = np.stack([-max_velocity, max_velocity], axis=1)
    alim = np.stack([-max_acceleration, max_acceleration], axis=1)
    path = _Path(dQ, ddQ, spline)
    inst = algo.TOPPRA(
        [constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim)],
        path,
        gridpoints=grid,
    )
    _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        raise TrajectoryError("time-optimal parameterisation failed (toppra found none)")
    sd = np.maximum(sd, 0.0)
    dt = 2.0 * np.diff(grid) / np.maximum(sd[1:] + sd[:-1], 1e-300)
    law = OptimalTimeLaw(grid, sd, np.concatenate([[0.0], np.cumsum(dt)]))
    # Dense check: the limits hold at toppra's grid points; between them a peak may overshoot.
    tau = np.linspace(0.0, law.duration, CHECK)
    s, s1, s2 = law(tau)
    d1, d2 = dQ(s), ddQ(s)
    v = np.abs(d1 * s1[:, None]).max(axis=0) / max_velocity
    a = np.abs(d2 * (s1 * s1)[:, None] + d1 * s2[:, None]).max(axis=0) / max_acceleration
    stretch = max(1.0, float(v.max()), float(np.sqrt(a.max())))
    return OptimalTimeLaw(grid, sd, law.t, stretch * (1.0 + 1e-9))


class _Path:
    """The minimal toppra path interface over our derivative callables."""

    def __init__(self, dQ, ddQ, spline):
        self.dQ, self.ddQ, self.spline = dQ, ddQ, spline
        self.dof = dQ(np.zeros(1)).shape[1]
        self.path_interval = np.array([0.0, 1.0])
        self.duration = 1.0

    def __call__(self, s, order=0):
        s = np.atleast_1d(np.asarray(s, float))
        if order == 1:
            return self.dQ(s)
        if order == 2:
            return self.ddQ(s)
        return self.spline(s)
