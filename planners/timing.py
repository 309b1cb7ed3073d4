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
  uniformly until every checked sample is within the limits (typically by < 0.1 %), then by
  BETWEEN_CHECKS more.
* ``quintic`` on a Cartesian line whose quintic in the demand coordinate may exceed twice the
  time-optimal duration (more than 1.9x the velocity-only lower bound): also the quintic in the
  time-optimal law's own time (:class:`QuinticOptimalLaw`), and the faster one is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.errors import TrajectoryError

METHODS = ("quintic", "time_optimal")
GRID = 401  # toppra grid points per path
CHECK = 4001  # dense samples of the check (and 8 + 1 in every interval of toppra's grid)
# Between checked samples a peak can rise by O(spacing^2): measured up to 7e-4 (relative, of an
# acceleration) on a joint path with a tanh swing 0.004 wide; every law is slowed by this much
# beyond its check (its accelerations by twice that), so a check 50x denser finds no overshoot.
BETWEEN_CHECKS = 1e-3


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
    dQ,
    ddQ,
    max_velocity: np.ndarray,
    max_acceleration: np.ndarray,
    spline=None,
    knots=None,
    margin: float = BETWEEN_CHECKS,
) -> OptimalTimeLaw:
    """The time-optimal law along a path given by ``spline`` (a scipy CubicSpline Q(s), or any
    callable ``Q(s, nu)``), rest to rest, within the limits (checked densely).

    Args:
        dQ, ddQ: callables s (N,) -> (N, n) of the path's first and second derivatives.
        knots: optional path fractions (a spline's knots) added to the uniform grid, so the
            grid is dense where the path is (an IK-tracked line near a singularity).
        margin: the extra slow-down beyond the check (BETWEEN_CHECKS); 0 for a straight joint
            line, whose joint velocities are linear and accelerations constant between grid
            points, so its checked samples hold its peaks exactly.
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
    tau = _check_times(law)
    s, s1, s2 = law(tau)
    d1, d2 = dQ(s), ddQ(s)
    v = np.abs(d1 * s1[:, None]).max(axis=0) / max_velocity
    a = np.abs(d2 * (s1 * s1)[:, None] + d1 * s2[:, None]).max(axis=0) / max_acceleration
    stretch = max(1.0, float(v.max()), float(np.sqrt(a.max())))
    return OptimalTimeLaw(grid, sd, law.t, stretch * (1.0 + margin))


def _check_times(law: OptimalTimeLaw, per_interval: int = 8) -> np.ndarray:
    """Times [s] at which a law is checked: CHECK uniform ones, and ``per_interval`` + 1 in
    every interval between its grid points, its ends included (the path's own knots are grid points, so a sharp spot of
    the path is sampled as finely as the path itself)."""
    # s_ddot jumps at grid points: both sides are checked (the end of each interval just inside).
    f = np.append(np.arange(per_interval) / per_interval, 1.0 - 1e-9)
    inner = (law.t[:-1, None] + f[None, :] * np.diff(law.t)[:, None]).ravel() * law.stretch
    return np.union1d(np.linspace(0.0, law.duration, CHECK), np.append(inner, law.duration))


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


@dataclass(frozen=True, eq=False)
class QuinticOptimalLaw:
    """A rest-to-rest quintic in the time-optimal law's own time: ``s(t) = optimal(T* q5(t /
    T))`` with q5(u) = 10u^3 - 15u^4 + 6u^5 and T* the optimal duration. The path velocity
    follows the time-optimal profile (slow where the path demands it), scaled by the quintic's
    rise and fall, so it starts and stops smoothly as the paper's quintic does. With u = t / T:
    ``s_dot = sd*(tau*) T* q5'(u) / T`` and ``s_ddot = sdd*(tau*) (T* q5'/T)^2 + sd*(tau*) T*
    q5''/T^2``, so joint velocities scale as 1/T and accelerations as 1/T^2 at fixed u: the
    duration is exact from one dense evaluation."""

    optimal: OptimalTimeLaw
    duration: float

    def __call__(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, s_dot, s_ddot at local times tau (N,) [s]."""
        u = np.clip(np.asarray(tau, float) / self.duration, 0.0, 1.0)
        T_opt, T = self.optimal.duration, self.duration
        q5, d5, dd5 = _quintic(u)
        s, sd, sdd = self.optimal(T_opt * q5)
        rate = T_opt * d5 / T
        return s, sd * rate, sdd * rate * rate + sd * T_opt * dd5 / (T * T)


def _quintic(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q5(u) = 10u^3 - 15u^4 + 6u^5 and its first two derivatives."""
    return (
        u**3 * (10 - 15 * u + 6 * u * u),
        30 * u**2 * (1 - u) ** 2,
        60 * u * (1 - u) * (1 - 2 * u),
    )


def quintic_optimal_law(
    optimal: OptimalTimeLaw, dQ, ddQ, max_velocity: np.ndarray, max_acceleration: np.ndarray
) -> QuinticOptimalLaw:
    """The shortest :class:`QuinticOptimalLaw` over ``optimal`` within the limits, checked on
    CHECK x 5 values of u plus :func:`_check_times` of the optimal law."""
    u = np.linspace(0.0, 1.0, 5 * CHECK)
    q5 = _quintic(u)[0]
    u = np.union1d(u, np.interp(_check_times(optimal) / optimal.duration, q5, u))
    probe = QuinticOptimalLaw(optimal, optimal.duration)  # T = T*: the scale factor c = 1
    s, s1, s2 = probe(u * optimal.duration)
    d1, d2 = dQ(s), ddQ(s)
    v = float((np.abs(d1 * s1[:, None]) / max_velocity).max())
    a = float((np.abs(d2 * (s1 * s1)[:, None] + d1 * s2[:, None]) / max_acceleration).max())
    return QuinticOptimalLaw(optimal, optimal.duration * max(v, np.sqrt(a)) * (1.0 + BETWEEN_CHECKS))
