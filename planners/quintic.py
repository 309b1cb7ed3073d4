"""The quintic (the paper's Eq. 3): its coefficients, its evaluation, and the rest-to-rest
special case that times joint lines.

One rule for the coefficients, :func:`planners.kernels.quintic.quintic_coefficients` (compiled:
the peaks and tightest durations of continuous via points use it too), in normalised time
``u = t / T``: ``q = sum_k b_k u^k``. The rest-to-rest quintic over T moving by dq is dq times
the unit s-curve ``10u^3 - 15u^4 + 6u^5`` (:func:`quintic_scaling`, the coefficients of
``quintic_normalised(0, 1, 1)``), whose peaks give the paper's timing (3.1.3.1, "using maximum
velocities in joints, the total time is assigned"): |qd| <= 15|dq|/(8T), |qdd| <=
10|dq|/(sqrt(3) T^2), so ``T = max_j max(15|dq_j|/(8 v_j), sqrt(10|dq_j|/(sqrt(3) a_j)))``
(:func:`rest_to_rest_duration`).
"""

from __future__ import annotations

import math

import numpy as np

from planners.errors import TrajectoryError
from planners.kernels import as_input
from planners.kernels import quintic as kquintic
from planners.limits import Limits

V_PEAK = 15.0 / 8.0  # peak |qd| of a rest-to-rest quintic, times T / |dq|
A_PEAK = 10.0 / math.sqrt(3.0)  # peak |qdd|, times T^2 / |dq|


def quintic_normalised(q0, q1, T: float, v0=0.0, v1=0.0, a0=0.0, a1=0.0) -> np.ndarray:
    """Coefficients b0..b5 of q = sum_k b_k u^k in normalised time u = t / T -> (6, n), for
    q(0) = q0, q(T) = q1, qd(0) = v0, qd(T) = v1, qdd(0) = a0, qdd(T) = a1."""
    q0 = np.atleast_1d(np.asarray(q0, float))
    if not T > 0:
        raise TrajectoryError(f"segment duration must be > 0, got {T}")
    q1, v0, v1, a0, a1 = (as_input(np.broadcast_to(np.asarray(x, float), q0.shape))
                          for x in (q1, v0, v1, a0, a1))  # fmt: skip
    b = np.empty((6, q0.shape[0]))
    kquintic.quintic_coefficients(as_input(q0), q1, float(T), v0, v1, a0, a1, b)
    return b


def quintic_coefficients(q0, q1, T: float, v0=0.0, v1=0.0, a0=0.0, a1=0.0) -> np.ndarray:
    """Coefficients a0..a5 (Eq. 3) of q(t) = sum_k a_k t^k on [0, T] -> (6, n)."""
    b = quintic_normalised(q0, q1, T, v0, v1, a0, a1)
    return b / (T ** np.arange(6))[:, None]


def evaluate(b: np.ndarray, T: float, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalised coefficients b (6, n), local times tau (N,) -> q, qd, qdd (N, n): the first
    three of :func:`polyval`, to the bit, in compiled code (what trajectories sample with)."""
    tau = as_input(np.atleast_1d(tau))
    q, qd, qdd = (np.empty((tau.shape[0], b.shape[1])) for _ in range(3))
    kquintic.evaluate(as_input(b), float(T), tau, q, qd, qdd)
    return q, qd, qdd


def polyval(b: np.ndarray, T: float, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """Normalised coefficients b (6, n), local times tau (N,) -> q, qd, qdd, jerk (N, n).

    Horner's rule in u = tau / T, so the boundary values are exact to rounding of O(|q|)
    however long the segment."""
    u = (tau / T)[:, None]
    q = ((((b[5] * u + b[4]) * u + b[3]) * u + b[2]) * u + b[1]) * u + b[0]
    qd = ((((5 * b[5] * u + 4 * b[4]) * u + 3 * b[3]) * u + 2 * b[2]) * u + b[1]) / T
    qdd = (((20 * b[5] * u + 12 * b[4]) * u + 6 * b[3]) * u + 2 * b[2]) / T**2
    jerk = ((60 * b[5] * u + 24 * b[4]) * u + 6 * b[3]) / T**3
    return q, qd, qdd, jerk


def quintic_scaling(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit s-curve s(u) = 10u^3 - 15u^4 + 6u^5 on u in [0, 1] (the rest-to-rest quintic
    from 0 to 1 over T = 1) and its first two derivatives in u, in factored form (a test holds
    it to :func:`polyval` of ``quintic_normalised(0, 1, 1)``). Products only, no ``u**3``:
    NumPy's power is SVML's on AVX-512 CPUs and libm's elsewhere, which round differently, and
    the compiled time laws (:mod:`planners.kernels.laws`) compute these same bits."""
    u = np.asarray(u, float)
    s = u * u * u * (10 - 15 * u + 6 * u * u)
    ds = 30 * (u * u) * ((1 - u) * (1 - u))
    dds = 60 * u * (1 - u) * (1 - 2 * u)
    return s, ds, dds


def rest_to_rest_duration(dq: np.ndarray, limits: Limits):
    """Shortest T [s] of a rest-to-rest quintic moving by dq (..., n) [rad] within the limits:
    max over joints of max(V_PEAK |dq| / v, sqrt(A_PEAK |dq| / a)) -> a float for dq (n,),
    else an array (...)."""
    dq = np.abs(np.asarray(dq, float))
    t_v = V_PEAK * dq / limits.velocity
    t_a = np.sqrt(A_PEAK * dq / limits.acceleration)
    T = np.max(np.maximum(t_v, t_a), axis=-1)
    return float(T) if T.ndim == 0 else T


def round_up(T: float, step: float | None) -> float:
    """T [s] rounded up to a multiple of ``step`` (the control step; None: unchanged)."""
    if not step:
        return T
    return math.ceil(T / step - 1e-9) * step
