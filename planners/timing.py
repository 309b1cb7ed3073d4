"""Time laws: when a geometric path's configurations are reached.

A geometric path (:class:`planners.path.GeometricPath`, toppra's ``AbstractGeometricPath``) is
``Q(s)`` for s in [0, 1], evaluated with its derivatives as ``path(s, order)`` (a joint line, or
a Cartesian line's IK-tracked joint path). A time law (:class:`TimeLaw`) says s(t): its
``duration`` and ``law(tau) -> (s, s_dot, s_ddot)``; every law is checked against the joint
limits by their one limit-ratio rule (:meth:`planners.limits.Limits.ratio`). Two methods
(``[timing] method`` of a scenario):

* ``quintic`` (the paper's, the default): a rest-to-rest quintic in a path coordinate (see
  :func:`demand_reparametrisation`); for a joint line the paper's closed
  form (:func:`rest_to_rest_duration`).
* ``time_optimal``: the time-optimal parameterisation under the joint velocity and acceleration
  limits (and torque limits where asked), at rest at both ends, by TOPP-RA (Pham & Pham 2018)
  in compiled code (:mod:`planners.kernels.topp`, toppra's algorithm and discretisation; the
  tests hold its durations to toppra's own within 1e-4, and ``solver="toppra"`` runs toppra).
  Its profile has constant s_ddot between grid points, so s(t) is piecewise quadratic and
  evaluated exactly here; the solver enforces the limits at its grid points, and the law is
  then densely checked: where a peak between grid points overshoots (a sharp spot of the path
  narrower than the grid), those grid intervals and their neighbours are split in four and
  the solver runs again (up to REFINE_ROUNDS times), so the law slows down only where the path
  needs it; what is left (typically < 0.2 %) is removed by a uniform slow-down, then
  BETWEEN_CHECKS more.
* ``quintic`` on a Cartesian line whose quintic in the demand coordinate may exceed twice the
  time-optimal duration (more than 1.9x a lower bound of it, :func:`time_bound`): also the
  quintic in the time-optimal law's own time (:class:`QuinticOptimalLaw`), and the faster one
  is used.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planners._toppra import toppra as _toppra
from planners.errors import TrajectoryError
from planners.kernels import as_input
from planners.kernels import laws as klaws
from planners.kernels import topp as ktopp
from planners.limits import Limits, scaled_max
from planners.quintic import quintic_scaling, round_up
from planners.spline import CubicSpline


def _per_sample(law, tau, *args):
    """A compiled law (:mod:`planners.kernels.laws`, times first) at times tau of any shape
    -> s, s_dot, s_ddot of that shape."""
    tau = np.asarray(tau, float)
    return tuple(x.reshape(tau.shape) for x in law(as_input(tau.ravel()), *args))


_NO_KNOTS = (np.empty((4, 0, 1)), np.empty(0))  # path_scaling without a reparametrisation


class TimeLaw(Protocol):
    """s(t) along a geometric path: ``duration`` [s] and ``law(tau) -> (s, s_dot, s_ddot)`` at
    local times tau (N,) [s]."""

    @property
    def duration(self) -> float: ...

    def __call__(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

GRID = 401  # grid points per path of the time-optimal law
CHECK = 4001  # dense samples of the check (and 8 + 1 in every interval of the grid)
# Between checked samples a peak can rise by O(spacing^2): measured up to 7e-4 (relative, of an
# acceleration) on a joint path with a tanh swing 0.004 wide; every law is slowed by this much
# beyond its check (its accelerations by twice that), so a check 50x denser finds no overshoot.
BETWEEN_CHECKS = 1e-3
# Where the check finds a limit broken between grid points by more than REFINED (relative),
# those grid intervals are split and the solver runs again, up to REFINE_ROUNDS times; what is
# left is removed by a uniform slow-down.
REFINED = 2e-3
REFINE_ROUNDS = 6


@dataclass(frozen=True, eq=False)
class OptimalTimeLaw:
    """s(t) piecewise quadratic through the solver's grid: ``s`` (G,), ``sd`` (G,) path
    velocities, ``t`` (G,) arrival times [s]; ``stretch`` >= 1 the uniform slow-down applied."""

    s: np.ndarray
    sd: np.ndarray
    t: np.ndarray
    stretch: float = 1.0

    @property
    def duration(self) -> float:
        return float(self.t[-1] * self.stretch)

    def __call__(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, s_dot, s_ddot at local times tau (N,) [s]: in the piece of tau / stretch (clipped
        to the law's time), s = s_i + sd_i h + sdd h^2 / 2 with h the time into it and sdd =
        (sd_{i+1}^2 - sd_i^2) / (2 (s_{i+1} - s_i)); s_dot and s_ddot divided by stretch and
        its square (compiled: :func:`planners.kernels.laws.optimal_law`)."""
        return _per_sample(klaws.optimal_law, tau, as_input(self.s), as_input(self.sd),
                           as_input(self.t), float(self.stretch))  # fmt: skip


def time_optimal_law(path, limits: Limits, knots=None, margin: float = BETWEEN_CHECKS,
                     solver: str = "armsim") -> OptimalTimeLaw:  # fmt: skip
    """The time-optimal law along ``path`` (a :class:`planners.path.GeometricPath`), rest to
    rest, within ``limits`` (checked densely).

    Args:
        knots: optional path fractions (a spline's knots) added to the uniform grid, so the
            grid is dense where the path is (an IK-tracked line near a singularity).
        margin: the extra slow-down beyond the check (BETWEEN_CHECKS); 0 for a straight joint
            line, whose joint velocities are linear and accelerations constant between grid
            points, so its checked samples hold its peaks exactly.
        solver: ``"armsim"``: the compiled reachability analysis (:func:`optimal_velocities`);
            ``"toppra"``: toppra's own (the reference the tests and benchmarks compare with).
    """
    if solver not in SOLVERS:
        raise TrajectoryError(f"time-optimal solver must be one of {SOLVERS}, got {solver!r}")
    grid = np.linspace(0.0, 1.0, GRID)
    if knots is not None:
        grid = np.unique(np.concatenate([grid, np.clip(np.asarray(knots, float), 0.0, 1.0)]))
        grid = grid[np.concatenate([[True], np.diff(grid) > 1e-9])]
    for _ in range(REFINE_ROUNDS + 1):
        sd = (optimal_velocities if solver == "armsim" else _toppra_velocities)(path, limits, grid)
        if sd is None or not np.all(np.isfinite(sd)):
            raise TrajectoryError(f"time-optimal parameterisation failed ({solver} found none)")
        sd = np.maximum(sd, 0.0)
        dt = 2.0 * np.diff(grid) / np.maximum(sd[1:] + sd[:-1], 1e-300)
        law = OptimalTimeLaw(grid, sd, np.concatenate([[0.0], np.cumsum(dt)]))
        # Dense check: the limits hold at the grid points; between them a peak may
        # overshoot (a sharp spot of the path narrower than the grid's spacing).
        s, ratio = law_ratio(law, path, limits, _check_times(law))
        over = ratio > 1.0 + REFINED
        if not np.any(over):
            break
        # Where it overshoots, the grid is too coarse for the path: split those intervals and
        # their neighbours in four and solve again (which then enforces the limits there).
        i = np.clip(np.searchsorted(grid, s[over], side="right") - 1, 0, grid.size - 2)
        i = np.unique(np.clip(np.concatenate([i - 1, i, i + 1]), 0, grid.size - 2))
        i = i[np.diff(grid)[i] > 4e-9]
        if i.size == 0:
            break
        split = grid[i, None] + np.diff(grid)[i, None] * np.array([0.25, 0.5, 0.75])[None, :]
        grid = np.union1d(grid, split.ravel())
    stretch = max(1.0, float(ratio.max()))
    return OptimalTimeLaw(grid, sd, law.t, stretch * (1.0 + margin))


SOLVERS = ("armsim", "toppra")


def optimal_velocities(path, limits: Limits, grid: np.ndarray) -> np.ndarray | None:
    """The time-optimal path velocities s_dot (G,) at the grid (G,) along ``path``, at rest at
    both ends, by the compiled reachability analysis (:func:`planners.kernels.topp.reachability`
    with toppra's discretisation), or None where the limits admit none."""
    d1, d2 = path(grid, 1), path(grid, 2)
    q = path(grid, 0) if limits.torque is not None else None  # (the torque's alone)
    xmax = np.full(grid.size, np.inf)
    parts = []
    for limit in limits.constraints():
        part = limit.canonical(q, d1, d2)
        if part.xmax is not None:
            xmax = np.minimum(xmax, part.xmax)
        if part.a.shape[1]:
            parts.append(part)
    stack = [np.concatenate([getattr(p, k) for p in parts], axis=1) for k in "a b c lo hi".split()]
    interpolated = np.concatenate([np.full(p.a.shape[1], p.interpolated) for p in parts])
    x = ktopp.reachability(as_input(grid), as_input(xmax), *(as_input(x) for x in stack),
                           as_input(interpolated, bool))  # fmt: skip
    return np.sqrt(np.maximum(x, 0.0)) if x.size else None


def _toppra_velocities(path, limits: Limits, grid: np.ndarray) -> np.ndarray | None:
    """:func:`optimal_velocities` by toppra (TOPPRA's compute_parameterization(0, 0))."""
    constraints = [limit.toppra() for limit in limits.constraints()]
    algo = _toppra().algorithm.TOPPRA(constraints, _ToppraPath(path), gridpoints=grid)
    return algo.compute_parameterization(0, 0)[1]


def law_ratio(law, path, limits: Limits, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The limit ratio of a time law along a path at local times tau (N,): qd = Q'(s) s_dot,
    qdd = Q''(s) s_dot^2 + Q'(s) s_ddot (the chain rule) -> (s (N,), ratio (N,))."""
    s, s1, s2 = law(tau)
    d1, d2 = path(s, 1), path(s, 2)
    q = path(s, 0) if limits.torque is not None else None
    return s, limits.chain_ratio(d1, d2, s1, s2, q)


def _check_times(law: OptimalTimeLaw, per_interval: int = 8) -> np.ndarray:
    """Times [s] at which a law is checked: CHECK uniform ones, and ``per_interval`` + 1 in
    every interval between its grid points, its ends included (the path's own knots are grid points, so a sharp spot of
    the path is sampled as finely as the path itself)."""
    # s_ddot jumps at grid points: both sides are checked (the end of each interval just inside).
    f = np.append(np.arange(per_interval) / per_interval, 1.0 - 1e-9)
    inner = (law.t[:-1, None] + f[None, :] * np.diff(law.t)[:, None]).ravel() * law.stretch
    return np.union1d(np.linspace(0.0, law.duration, CHECK), np.append(inner, law.duration))


class _ToppraPath:
    """toppra's path interface (``path(s, order)``, ``dof``, ``path_interval``) over ours."""

    def __init__(self, path):
        self.path = path
        self.dof = path(np.zeros(1), 1).shape[1]
        self.path_interval = np.array([0.0, 1.0])
        self.duration = 1.0

    def __call__(self, s, order=0):
        return self.path(np.atleast_1d(np.asarray(s, float)), order)

    def eval(self, s):
        return self(s, 0)

    def evald(self, s):
        return self(s, 1)

    def evaldd(self, s):
        return self(s, 2)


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
        """s, s_dot, s_ddot at local times tau (N,) [s] (compiled:
        :func:`planners.kernels.laws.quintic_optimal_law`)."""
        o = self.optimal
        return _per_sample(klaws.quintic_optimal_law, tau, as_input(o.s), as_input(o.sd),
                           as_input(o.t), float(o.stretch), float(self.duration))  # fmt: skip


def quintic_optimal_law(optimal: OptimalTimeLaw, path, limits: Limits) -> QuinticOptimalLaw:
    """The shortest :class:`QuinticOptimalLaw` over ``optimal`` within the limits, checked on
    CHECK x 5 values of u plus :func:`_check_times` of the optimal law."""
    u = np.linspace(0.0, 1.0, 5 * CHECK)
    q5 = quintic_scaling(u)[0]
    u = np.union1d(u, np.interp(_check_times(optimal) / optimal.duration, q5, u))
    probe = QuinticOptimalLaw(optimal, optimal.duration)  # T = T*: the scale factor c = 1
    ratio = float(law_ratio(probe, path, limits, u * optimal.duration)[1].max())
    return QuinticOptimalLaw(optimal, optimal.duration * ratio * (1.0 + BETWEEN_CHECKS))


# --- quintics in a path coordinate (a Cartesian line's joint path) ---------------------------


def path_scaling(reparam, u: np.ndarray, T: float):
    """s, s_dot, s_ddot at normalised times u for a quintic in the path coordinate sigma:
    sigma(u) = 10u^3 - 15u^4 + 6u^5 and s = reparam(sigma) (s = sigma without one)."""
    # s_dot = s'(sigma) sigma_dot / T, s_ddot = (s'' sigma_dot^2 + s' sigma_ddot) / T^2 (compiled:
    # :func:`planners.kernels.laws.path_scaling`)
    c, x = _NO_KNOTS if reparam is None else (reparam.pieces, reparam.x)
    return _per_sample(klaws.path_scaling, u, float(T), c, x)


def path_duration(path, reparam, limits: Limits, samples: int = 8001) -> float:
    """Shortest T [s] of the quintic time law in ``reparam``'s coordinate (None: in s) along
    the geometric path within the limits: qd = Q'(s) s_dot and qdd = Q'' s_dot^2 + Q' s_ddot,
    maximised on a fine grid of u (at T = 1; qd scales as 1/T, qdd as 1/T^2) that also holds
    the times of the path's knots and of the midpoints between them (a sharp turn of the joint
    path lies between knots closer than any uniform grid)."""
    u = np.linspace(0.0, 1.0, samples)
    knots = np.asarray(path.knots, float)
    at = np.concatenate([knots, 0.5 * (knots[1:] + knots[:-1])])
    s_u = path_scaling(reparam, u, 1.0)[0]
    u = np.union1d(u, np.interp(at, s_u, u))
    s, ds, dds = path_scaling(reparam, u, 1.0)
    dQ, ddQ = path(s, 1), path(s, 2)
    ratio = limits.chain_ratio(dQ, ddQ, ds, dds)
    return float(max(ratio.max(), 1e-3))


def running_max(x: np.ndarray, width: int) -> np.ndarray:
    """The maximum of x (N,) over a window of ``width`` samples around each, the ends extended
    by their own values: scipy.ndimage.maximum_filter1d(x, width, mode="nearest") (a window
    of even width reaches one sample further back than ahead). In numpy: the filter is all
    a fresh process would import scipy.ndimage for (42 ms)."""
    back = width // 2
    padded = np.concatenate([np.full(back, x[0]), x, np.full(width - 1 - back, x[-1])])
    return np.lib.stride_tricks.sliding_window_view(padded, width).max(axis=1)


def gaussian_smooth(x: np.ndarray, sigma: float, truncate: float = 4.0) -> np.ndarray:
    """x (N,) smoothed by a normalised Gaussian of ``sigma`` samples cut at ``truncate``
    sigmas, the ends extended by their own values: scipy.ndimage.gaussian_filter1d(x, sigma,
    mode="nearest") to rounding."""
    radius = int(truncate * float(sigma) + 0.5)
    k = np.arange(-radius, radius + 1)
    weights = np.exp(-0.5 * (k / sigma) ** 2)
    weights /= weights.sum()
    padded = np.concatenate([np.full(radius, x[0]), x, np.full(radius, x[-1])])
    return np.convolve(padded, weights, mode="valid")


def demand_reparametrisation(path, limits: Limits, samples=2001) -> CubicSpline:
    """The path coordinate sigma(s) in which the joint path's demand is even, as s(sigma).

    The demand of the path at s is the time per unit s at the limits: the limit ratio of
    (Q'(s), Q''(s)), ``r(s) = max(max_j |Q'_j| / v_j, sqrt(max_j |Q''_j| / a_j))`` (the inverse
    of the fastest s_dot that the velocity limits and the path's curvature allow). sigma is
    its running integral, normalised to [0, 1], after a running maximum and a smoothing over
    ~5 % of the path (so the slow-down starts ahead of a sharp spot and s(sigma) is smooth). A
    quintic in sigma then spends its time where the path needs it: one sharp spot slows the
    arm there, not along the whole line. A quintic in s is the special case of an even demand.
    """
    s = np.linspace(0.0, 1.0, samples)
    rate = limits.ratio(np.abs(path(s, 1)), np.abs(path(s, 2)))
    width = max(3, samples // 20)
    rate = gaussian_smooth(running_max(rate, width), width / 2)
    rate = np.maximum(rate, 1e-3 * max(rate.max(), 1e-12))
    sigma = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(s))])
    return CubicSpline(sigma / sigma[-1], s)


QUINTIC_GATE = 1.9  # the quintic in optimal time is built when T > this x time_bound


def velocity_bound(path, limits: Limits, samples: int = 8001) -> float:
    """A lower bound [s] of any time law along the path: the time at the velocity limits
    alone, integral of max_j |Q'_j(s)| / v_j ds (trapezoid rule)."""
    s = np.linspace(0.0, 1.0, samples)
    return _velocity_time(s, path(s, 1), limits)


def _velocity_time(s: np.ndarray, d1: np.ndarray, limits: Limits) -> float:
    """:func:`velocity_bound` from the path's first derivative d1 (S, n) at s (S,)."""
    rate = scaled_max(d1, limits.velocity)
    return float(np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(s)))


def rest_to_rest_time(distance: np.ndarray, velocity, acceleration) -> np.ndarray:
    """The least time [s] a single joint takes to move ``distance`` (...,) from rest to rest
    within its velocity and acceleration limits (bang-bang, with a cruise where it reaches
    ``velocity``)."""
    d = np.abs(np.asarray(distance, float))
    v, a = np.broadcast_arrays(np.asarray(velocity, float), np.asarray(acceleration, float))
    return np.where(d <= v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a)


def time_bound(path, limits: Limits, samples: int = 8001) -> float:
    """A lower bound [s] of any rest-to-rest time law along the path within the velocity and
    acceleration limits (torque limits only add to it): the larger of :func:`velocity_bound`
    and, per joint, the sum of :func:`rest_to_rest_time` over the stretches where Q_j(s) is
    monotone. At the turn between two stretches joint j is at rest whatever the time law (its
    velocity Q_j'(s) s_dot with Q_j' = 0), so each stretch is a rest-to-rest move of one joint
    at least. Unlike the velocity bound it holds the time to speed up and slow down, so a
    short or turning line's quintic is compared with a bound near its optimum (turns found
    between samples; stretches from the trapezoid rule)."""
    s = np.linspace(0.0, 1.0, samples)
    d1 = path(s, 1)  # (S, n)
    bound = _velocity_time(s, d1, limits)
    steps = 0.5 * (d1[1:] + d1[:-1]) * np.diff(s)[:, None]
    Q = np.concatenate([np.zeros((1, d1.shape[1])), np.cumsum(steps, axis=0)])  # Q(s) - Q(0)
    for j in range(d1.shape[1]):
        sign = np.sign(d1[:, j])
        moving = np.flatnonzero(sign)
        turns = moving[1:][sign[moving[1:]] != sign[moving[:-1]]]  # first sample past a turn
        ends = np.concatenate([[0], turns, [samples - 1]])
        moves = rest_to_rest_time(np.diff(Q[ends, j]), limits.velocity[j],
                                  limits.acceleration[j])  # fmt: skip
        bound = max(bound, float(moves.sum()))
    return bound


@dataclass(frozen=True, eq=False)
class QuinticPathLaw:
    """A rest-to-rest quintic in the path coordinate of ``reparam`` (s(sigma); None: in s
    itself) over ``duration`` [s] (:func:`path_scaling`)."""

    reparam: object
    duration: float

    def __call__(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, s_dot, s_ddot at local times tau (N,) [s]."""
        u = np.clip(np.asarray(tau, float) / self.duration, 0.0, 1.0)
        return path_scaling(self.reparam, u, self.duration)


def path_time_law(path, limits: Limits, method: str = "quintic", step: float | None = None):
    """The time law of ``method`` along a geometric path (with ``knots``: its s grid).

    ``time_optimal``: :func:`time_optimal_law`. ``quintic``: the fastest of a quintic in s, a
    quintic in the demand coordinate (:func:`demand_reparametrisation`) and, where those may
    exceed twice the time-optimal duration (more than QUINTIC_GATE x :func:`time_bound`),
    the quintic in the time-optimal law's own time (:class:`QuinticOptimalLaw`); its duration
    rounded up to ``step`` [s].
    """

    def optimal():
        return time_optimal_law(path, limits, knots=path.knots)

    if method == "time_optimal":
        return optimal()
    reparam = demand_reparametrisation(path, limits)
    T, T_plain = (path_duration(path, r, limits) for r in (reparam, None))
    if T_plain <= T:  # of the two, the faster
        reparam, T = None, T_plain
    best = None
    if T > QUINTIC_GATE * time_bound(path, limits):
        # Possibly more than twice the time-optimal duration (a sharp spot the demand
        # coordinate smooths away): the quintic in the time-optimal law's own time.
        q_law = quintic_optimal_law(optimal(), path, limits)
        if q_law.duration < T:
            best, T = q_law, q_law.duration
    T = round_up(T * (1 + 1e-6), step)  # a longer T only lowers every peak
    return QuinticPathLaw(reparam, T) if best is None else QuinticOptimalLaw(best.optimal, T)
