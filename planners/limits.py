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
from typing import Protocol

import numpy as np

from planners import _toppra
from planners.errors import TrajectoryError


class Limit(Protocol):
    """One constraint on a time law along a geometric path (toppra's constraint classes)."""

    def toppra(self):
        """The toppra constraint object (toppra.constraint.*)."""


@dataclass(frozen=True, eq=False)
class VelocityLimit:
    """|qd_j| <= velocity_j [rad/s]."""

    velocity: np.ndarray

    def toppra(self):
        v = np.stack([-self.velocity, self.velocity], axis=1)
        return _toppra.toppra().constraint.JointVelocityConstraint(v)


@dataclass(frozen=True, eq=False)
class AccelerationLimit:
    """|qdd_j| <= acceleration_j [rad/s^2]."""

    acceleration: np.ndarray

    def toppra(self):
        a = np.stack([-self.acceleration, self.acceleration], axis=1)
        return _toppra.toppra().constraint.JointAccelerationConstraint(a)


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

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.ndim != 1 or not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise TrajectoryError(f"limits: {name} must be finite and > 0 per joint, got {a}")
            object.__setattr__(self, name, a)

    @property
    def n(self) -> int:
        return self.velocity.shape[0]

    def ratio(self, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """The limit ratio (module docstring) of samples qd, qdd (..., n) -> (...,)."""
        v = (np.abs(qd) / self.velocity).max(axis=-1)
        a = (np.abs(qdd) / self.acceleration).max(axis=-1)
        return np.maximum(v, np.sqrt(a))

    def within(self, peak_velocity, peak_acceleration, rel: float = 1e-12) -> bool:
        """Whether per-joint peaks (n,) keep the limits (to ``rel``, relative)."""
        return bool(np.all(peak_velocity <= self.velocity * (1 + rel))
                    and np.all(peak_acceleration <= self.acceleration * (1 + rel)))  # fmt: skip

    def constraints(self) -> list[Limit]:
        """The limits as constraints (:class:`Limit`), for a time-optimal law."""
        return [VelocityLimit(self.velocity), AccelerationLimit(self.acceleration)]
