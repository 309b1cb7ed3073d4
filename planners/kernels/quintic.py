"""Quintics in compiled code: their evaluation, the exact peaks of a quintic's velocity and
acceleration, and the tightest duration of a quintic between two states within velocity and
acceleration limits (:mod:`planners.trajectory`'s continuous via points)."""

from __future__ import annotations

import math

import numpy as np

from planners.kernels import kernel

# Where the bisections stop. A root of p' to 1e-9 in u = t / T: |p| there is within
# |p''| (1e-9)^2 / 2 of its extreme, below double precision's 1e-16 of it (the last bit took 52
# halvings, this 30). The tight duration to 1e-10 of itself (33 halvings instead of 50).
ROOT_TOL = 1e-9
DURATION_TOL = 1e-10


@kernel(refcounts=False, entry=False)
def _horner(c, deg, u):
    """sum_k c[k] u^k for k <= deg."""
    v = 0.0
    for k in range(deg, -1, -1):
        v = v * u + c[k]
    return v


@kernel(refcounts=False, entry=False)
def _max_abs_on_unit(c, deg, d1, br):
    """max |p(u)| over u in [0, 1] for the polynomial p = c[0] + ... + c[deg] u^deg (deg <= 4):
    at the ends and at every root of p' in (0, 1). p' is monotone between the roots of p''
    (at most two, by the quadratic formula), so each of its roots is bracketed by a sign change
    on one of those pieces and found by bisection to ROOT_TOL. d1 and br (4,) are scratch (p'
    and the breakpoints)."""
    for k in range(4):  # p'
        d1[k] = 0.0
    for k in range(1, deg + 1):
        d1[k - 1] = k * c[k]
    best = max(abs(_horner(c, deg, 0.0)), abs(_horner(c, deg, 1.0)))
    if deg < 2:
        return best
    # Roots of p'' (degree deg - 2 <= 2) in (0, 1): the breakpoints.
    br[0] = 0.0
    m = 1
    if deg >= 3:
        # p'' = c0 + c1 u + c2 u^2 (sum_k k (k - 1) c_k u^(k - 2))
        c0 = 2.0 * c[2]
        c1 = 6.0 * c[3]
        c2 = 12.0 * c[4] if deg >= 4 else 0.0
        scale = max(abs(c0), abs(c1), abs(c2), 1e-300)
        if abs(c2) > 1e-12 * scale:
            disc = c1 * c1 - 4.0 * c2 * c0
            if disc >= 0.0:
                sq = math.sqrt(disc)
                r1 = (-c1 - sq) / (2.0 * c2)
                r2 = (-c1 + sq) / (2.0 * c2)
                lo_r, hi_r = min(r1, r2), max(r1, r2)
                if 0.0 < lo_r < 1.0:
                    br[m] = lo_r
                    m += 1
                if 0.0 < hi_r < 1.0 and hi_r != lo_r:
                    br[m] = hi_r
                    m += 1
        elif abs(c1) > 1e-12 * scale:
            r = -c0 / c1
            if 0.0 < r < 1.0:
                br[m] = r
                m += 1
    br[m] = 1.0
    m += 1
    for i in range(m - 1):
        x0, x1 = br[i], br[i + 1]
        f0, f1 = _horner(d1, deg - 1, x0), _horner(d1, deg - 1, x1)
        if f0 == 0.0:
            best = max(best, abs(_horner(c, deg, x0)))
        if f1 == 0.0:
            best = max(best, abs(_horner(c, deg, x1)))
        if (f0 < 0.0) == (f1 < 0.0):
            continue
        for _ in range(200):
            xm = 0.5 * (x0 + x1)
            if xm <= x0 or xm >= x1 or x1 - x0 <= ROOT_TOL:
                break
            fm = _horner(d1, deg - 1, xm)
            if (fm < 0.0) == (f0 < 0.0):
                x0, f0 = xm, fm
            else:
                x1 = xm
        best = max(best, abs(_horner(c, deg, x0)), abs(_horner(c, deg, x1)))
    return best


@kernel
def quintic_peaks(b, T, peak_v, peak_a):
    """Exact max |qd| and max |qdd| per joint over [0, T] into peak_v, peak_a (n,), for the
    normalised quintic coefficients b (6, n) (q = sum_k b_k u^k, u = t / T)."""
    n = b.shape[1]
    vel = np.empty(5)
    acc = np.empty(5)
    d1, br = np.empty(4), np.empty(4)
    deg_v = vel.shape[0] - 1  # 4 (a variable: literal degrees would compile the callees twice)
    for j in range(n):
        vel[0], vel[1], vel[2], vel[3], vel[4] = b[1, j], 2 * b[2, j], 3 * b[3, j], 4 * b[4, j], 5 * b[5, j]
        acc[0], acc[1], acc[2], acc[3], acc[4] = 2 * b[2, j], 6 * b[3, j], 12 * b[4, j], 20 * b[5, j], 0.0
        peak_v[j] = _max_abs_on_unit(vel, deg_v, d1, br) / T
        peak_a[j] = _max_abs_on_unit(acc, deg_v - 1, d1, br) / (T * T)


@kernel(nogil=True)
def evaluate(b, T, tau, q, qd, qdd):
    """q, qd, qdd (N, n) of the quintics with normalised coefficients b (6, n) over T [s] at
    local times tau (N,) [s], written in place: Horner's rule in u = tau / T, term by term as
    :func:`planners.quintic.polyval` computes it in numpy, so the same bits (a test holds them
    equal), in one pass without numpy's temporaries (0.8 -> 0.08 ms for 3,000 samples of 6
    joints)."""
    T2 = T * T
    for j in range(b.shape[1]):
        b0, b1, b2, b3, b4, b5 = b[0, j], b[1, j], b[2, j], b[3, j], b[4, j], b[5, j]
        c5, c4, c3, c2 = 5 * b5, 4 * b4, 3 * b3, 2 * b2
        d5, d4, d3 = 20 * b5, 12 * b4, 6 * b3
        for k in range(tau.shape[0]):
            u = tau[k] / T
            q[k, j] = ((((b5 * u + b4) * u + b3) * u + b2) * u + b1) * u + b0
            qd[k, j] = ((((c5 * u + c4) * u + c3) * u + c2) * u + b1) / T
            qdd[k, j] = (((d5 * u + d4) * u + d3) * u + c2) / T2


@kernel(refcounts=False)
def quintic_coefficients(q0, q1, T, v0, v1, a0, a1, b):
    """The quintic's rule (the one place it is written): coefficients b (6, n) of q = sum_k
    b_k u^k in normalised time u = t / T with q(0) = q0, q(T) = q1, qd = v0, v1 and qdd = a0,
    a1 at the ends (each (n,))."""
    for j in range(q0.shape[0]):
        d = q1[j] - q0[j]
        V0, V1, A0, A1 = v0[j] * T, v1[j] * T, a0[j] * T * T, a1[j] * T * T
        b[0, j], b[1, j], b[2, j] = q0[j], V0, 0.5 * A0
        b[3, j] = 10 * d - 6 * V0 - 4 * V1 - 1.5 * A0 + 0.5 * A1
        b[4, j] = -15 * d + 8 * V0 + 7 * V1 + 1.5 * A0 - A1
        b[5, j] = 6 * d - 3 * V0 - 3 * V1 - 0.5 * A0 + 0.5 * A1


@kernel(refcounts=False, entry=False)
def _quintic_within(q0, q1, T, v0, v1, zero, vmax, amax, b, vel, acc, d1, br):
    """Whether the quintic with boundary velocities v0, v1 and zero accelerations keeps every
    joint within vmax, amax (1e-12 relative); stops at the first joint that does not (b, vel,
    acc, d1, br: scratch)."""
    quintic_coefficients(q0, q1, T, v0, v1, zero, zero, b)
    deg_v = vel.shape[0] - 1
    for j in range(q0.shape[0]):
        vel[0], vel[1], vel[2], vel[3], vel[4] = b[1, j], 2 * b[2, j], 3 * b[3, j], 4 * b[4, j], 5 * b[5, j]
        if _max_abs_on_unit(vel, deg_v, d1, br) / T > vmax[j] * (1 + 1e-12):
            return False
        acc[0], acc[1], acc[2], acc[3], acc[4] = 2 * b[2, j], 6 * b[3, j], 12 * b[4, j], 20 * b[5, j], 0.0
        if _max_abs_on_unit(acc, deg_v - 1, d1, br) / (T * T) > amax[j] * (1 + 1e-12):
            return False
    return True


@kernel
def tight_duration(q0, q1, v0, v1, vmax, amax, T_start):
    """Smallest T (bisection to DURATION_TOL of T, after growing T_start by 1.25 until
    feasible) for which the quintic q0 -> q1 with boundary velocities v0, v1 (zero
    accelerations) is within the limits; -1.0 if growing 60 times never got there."""
    b = np.empty((6, q0.shape[0]))
    zero = np.zeros(q0.shape[0])
    pv = np.empty(5)
    pa = np.empty(5)
    d1, br = np.empty(4), np.empty(4)
    T_hi = T_start
    ok = False
    for _ in range(60):
        if _quintic_within(q0, q1, T_hi, v0, v1, zero, vmax, amax, b, pv, pa, d1, br):
            ok = True
            break
        T_hi *= 1.25
    if not ok:
        return -1.0
    T_lo = 0.25 * T_hi
    for _ in range(50):
        if T_hi - T_lo <= DURATION_TOL * T_hi:
            break
        mid = 0.5 * (T_lo + T_hi)
        if _quintic_within(q0, q1, mid, v0, v1, zero, vmax, amax, b, pv, pa, d1, br):
            T_hi = mid
        else:
            T_lo = mid
    return T_hi
