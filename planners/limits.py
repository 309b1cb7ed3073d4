"""Joint limits as one value, a list of constraints behind one protocol (as mink's ``Limit`` and
toppra's constraint classes), and the one limit-ratio rule every time law is checked by.

The limit ratio of a motion is the factor by which its time must be stretched for it to keep
every limit: stretching time by k divides joint velocities by k and accelerations by k^2, so
a sample with velocity qd and acceleration qdd needs ``k = max(max_j |qd_j| / v_j, sqrt(max_j
|qdd_j| / a_j))`` (:meth:`Limits.ratio`); a motion is within the limits where k <= 1.

A torque limit (actuator effort, with the chain's inverse dynamics) has its place here: a
constraint on ``tau(q, qd, qdd)`` that the time-optimal law includes where a scenario asks
for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from planners import _toppra
from planners.errors import TrajectoryError
from planners.kernels import as_input
from planners.kernels import ratio as kratio


@dataclass(frozen=True, eq=False)
class Canonical:
    """One constraint at G path points in the form the time-optimal law takes
    (:mod:`planners.kernels.topp`): ``lo <= a u + b x + c <= hi`` with u = s_ddot and x =
    s_dot^2, each (G, m); ``interpolated``: it also holds at the end of each grid interval
    (first-order interpolation, toppra's default for joint accelerations), else only at the
    grid points; ``xmax`` (G,): a bound of x alone (velocity limits), or None."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    interpolated: bool = False
    xmax: np.ndarray | None = None


class Limit(Protocol):
    """One constraint on a time law along a geometric path (toppra's constraint classes)."""

    def canonical(self, q: np.ndarray | None, d1: np.ndarray, d2: np.ndarray) -> Canonical:
        """The constraint at path points with configurations q (None where no limit of the
        set depends on them), path derivatives Q'(s) d1 and Q''(s) d2, each (G, n)."""

    def toppra(self):
        """The toppra constraint object (toppra.constraint.*)."""


@dataclass(frozen=True, eq=False)
class VelocityLimit:
    """|qd_j| <= velocity_j [rad/s]."""

    velocity: np.ndarray

    def canonical(self, q, d1, d2) -> Canonical:
        """x <= min_j (v_j / |Q'_j|)^2 (infinite where the path stands still)."""
        with np.errstate(divide="ignore", over="ignore"):
            xmax = np.min((self.velocity / np.abs(d1)) ** 2, axis=1)
        empty = np.zeros((d1.shape[0], 0))
        return Canonical(empty, empty, empty, empty, empty, xmax=xmax)

    def toppra(self):
        v = np.stack([-self.velocity, self.velocity], axis=1)
        return _toppra.toppra().constraint.JointVelocityConstraint(v)


@dataclass(frozen=True, eq=False)
class AccelerationLimit:
    """|qdd_j| <= acceleration_j [rad/s^2]."""

    acceleration: np.ndarray

    def canonical(self, q, d1, d2) -> Canonical:
        """qdd = Q' u + Q'' x within +-acceleration, interpolated."""
        bound = np.broadcast_to(self.acceleration, d1.shape)
        return Canonical(d1, d2, np.zeros_like(d1), -bound, bound, interpolated=True)

    def toppra(self):
        a = np.stack([-self.acceleration, self.acceleration], axis=1)
        return _toppra.toppra().constraint.JointAccelerationConstraint(a)


InverseDynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class TorqueLimit:
    """|tau_j(q, qd, qdd)| <= torque_j [N m], tau from ``inverse_dynamics`` (q, qd, qdd (m, n)
    -> (m, n), :func:`planners.dynamics.inverse_dynamics`): toppra's joint-torque constraint,
    its coefficients computed for the whole grid in one batched call per term."""

    torque: np.ndarray
    inverse_dynamics: InverseDynamics

    def canonical(self, q, d1, d2) -> Canonical:
        """:func:`torque_terms` within +-torque, at the grid points (toppra's
        JointTorqueConstraint)."""
        a, b, c = torque_terms(self.inverse_dynamics, q, d1, d2)
        bound = np.broadcast_to(self.torque, q.shape)
        return Canonical(a, b, c, -bound, bound)

    def toppra(self):
        ta = _toppra.toppra()
        tau = np.stack([-self.torque, self.torque], axis=1)
        return _batched_torque_class(ta)(self.inverse_dynamics, tau, np.zeros(len(self.torque)))


def torque_terms(inverse_dynamics: InverseDynamics, q, d1, d2):
    """The joint torque along a path as tau = a s_ddot + b s_dot^2 + c at configurations q with
    path derivatives Q' d1 and Q'' d2 (each (G, n)) -> a, b, c (G, n): c = tau(q, 0, 0), a =
    tau(q, 0, Q') - c, b = tau(q, Q', Q'') - c, each in one batched call."""
    zero = np.zeros_like(q)
    c = inverse_dynamics(q, zero, zero)
    return inverse_dynamics(q, zero, d1) - c, inverse_dynamics(q, d1, d2) - c, c


_BATCHED = {}


def _batched_torque_class(ta):
    """toppra's JointTorqueConstraint with its a(s), b(s), c(s) from batched inverse dynamics
    (toppra calls ``inv_dyn`` once per grid point and term); the same coefficients."""
    if "cls" not in _BATCHED:
        base = ta.constraint.JointTorqueConstraint

        class BatchedTorqueConstraint(base):
            def compute_constraint_params(self, path, gridpoints):
                p, ps, pss = path.eval(gridpoints), path.evald(gridpoints), path.evaldd(gridpoints)
                a, b, c = torque_terms(self.inv_dyn, p, ps, pss)
                dof = path.dof
                F = np.vstack([np.eye(dof), -np.eye(dof)])
                g = np.concatenate([self.tau_lim[:, 1], -self.tau_lim[:, 0]])
                return a, b, c, F, g, None, None

        _BATCHED["cls"] = BatchedTorqueConstraint
    return _BATCHED["cls"]


@dataclass(frozen=True, eq=False)
class Limits:
    """A robot's (or a scenario's) joint limits.

    Attributes:
        velocity: (n,) [rad/s], > 0.
        acceleration: (n,) [rad/s^2], > 0.
        torque: (n,) [N m] or None: the actuator limit a torque-aware time law keeps.
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray | None = None
    inverse_dynamics: InverseDynamics | None = None

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration") + (("torque",) if self.torque is not None else ()):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.ndim != 1 or not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise TrajectoryError(f"limits: {name} must be finite and > 0 per joint, got {a}")
            object.__setattr__(self, name, a)
        if self.torque is not None and self.inverse_dynamics is None:
            raise TrajectoryError("limits: a torque limit needs the arm's inverse dynamics")

    @property
    def n(self) -> int:
        return self.velocity.shape[0]

    def ratio(self, qd: np.ndarray, qdd: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """The limit ratio (module docstring) of samples qd, qdd (..., n) -> (...,). With a
        torque limit, ``q`` is needed too: the torque splits into the part that does not
        scale with time (gravity not compensated, ``tau(q, 0, 0)``) and the rest, which
        stretching time by k divides by k^2 (M qdd and the velocity terms; joint damping,
        which divides by k only, is counted with them), so joint j needs
        ``k^2 >= |tau_j - tau0_j| / (torque_j - |tau0_j|)`` (infinite where the static part
        alone reaches the limit)."""
        k = np.maximum(scaled_max(qd, self.velocity), np.sqrt(scaled_max(qdd, self.acceleration)))
        if self.torque is None:
            return k
        if q is None:
            raise TrajectoryError("limits: the torque ratio needs the configurations")
        shape = np.shape(qd)[:-1]
        q2, qd2, qdd2 = (np.reshape(x, (-1, self.n)) for x in (q, qd, qdd))
        static = self.inverse_dynamics(q2, np.zeros_like(q2), np.zeros_like(q2))
        moving = np.abs(self.inverse_dynamics(q2, qd2, qdd2) - static)
        room = self.torque - np.abs(static)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(room > 0, moving / room, np.where(moving > 0, np.inf, 0.0))
        t = np.where((room <= 0) & (moving == 0), np.inf, t)
        return np.maximum(k, np.sqrt(t.max(axis=-1)).reshape(shape))

    def chain_ratio(self, d1: np.ndarray, d2: np.ndarray, s1: np.ndarray, s2: np.ndarray,
                    q: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """:meth:`ratio` of a path's samples under a time law: qd = Q'(s) s_dot and qdd =
        Q''(s) s_dot^2 + Q'(s) s_ddot from d1, d2 (N, n) and s1, s2 (N,) -> (N,). Without a
        torque limit in one compiled pass (:func:`planners.kernels.ratio.chain_ratio`, the
        same bits: a law's check has 10-30 thousand samples, and the products' temporaries
        were 40 % of a Cartesian line's quintic in optimal time)."""
        if self.torque is not None or np.shape(d1)[-1] == 0:
            return self.ratio(d1 * s1[:, None], d2 * (s1 * s1)[:, None] + d1 * s2[:, None], q)
        return kratio.chain_ratio(as_input(d1), as_input(d2), as_input(s1), as_input(s2),
                                  as_input(self.velocity), as_input(self.acceleration))  # fmt: skip

    def torques(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques (..., n) [N m] of samples (the torque limit's inverse dynamics)."""
        if self.inverse_dynamics is None:
            raise TrajectoryError("limits: no inverse dynamics")
        shape = np.shape(q)
        flat = [np.reshape(x, (-1, self.n)) for x in (q, qd, qdd)]
        return self.inverse_dynamics(*flat).reshape(shape)

    def within(self, peak_velocity, peak_acceleration, rel: float = 1e-12) -> bool:
        """Whether per-joint peaks (n,) keep the limits (to ``rel``, relative)."""
        return bool(np.all(peak_velocity <= self.velocity * (1 + rel))
                    and np.all(peak_acceleration <= self.acceleration * (1 + rel)))  # fmt: skip

    def constraints(self) -> list[Limit]:
        """The limits as constraints (:class:`Limit`), for a time-optimal law."""
        out: list[Limit] = [VelocityLimit(self.velocity), AccelerationLimit(self.acceleration)]
        if self.torque is not None:
            out.append(TorqueLimit(self.torque, self.inverse_dynamics))
        return out


def scaled_max(x: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``(|x| / scale).max(axis=-1)`` for x (..., n), joint by joint: NumPy reduces a short last
    axis element by element, and on (5000, 6) samples this is 4x faster (170 against 670 us),
    with the same values (a maximum is exact)."""
    x = np.asarray(x, dtype=float)
    out = np.array(np.abs(x[..., 0]) / scale[0], ndmin=1)  # (one sample: a 1-element array)
    for j in range(1, x.shape[-1]):
        np.maximum(out, np.abs(x[..., j]) / scale[j], out=out)
    return out.reshape(x.shape[:-1])
