"""Time laws s(t) evaluated in compiled code (:mod:`planners.timing`): the time-optimal law's
quadratic pieces, the quintic in its own time and the quintic in a path coordinate.

Each is the NumPy expression of its class written out per sample, operation for operation in
NumPy's order, so the bits are the same (a test holds every law to its NumPy form); a law's
dense check evaluates it at 10-30 thousand times, where NumPy's temporaries and its
``searchsorted`` were most of the cost.
"""

from __future__ import annotations

import numpy as np

from planners.kernels import kernel
from planners.kernels.spline import evaluate, last_at_most


@kernel(refcounts=False, entry=False)
def unit_quintic(u):
    """(s, ds/du, d2s/du2) of the unit s-curve 10u^3 - 15u^4 + 6u^5 at u
    (:func:`planners.quintic.quintic_scaling`)."""
    s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
    ds = 30.0 * (u * u) * ((1.0 - u) * (1.0 - u))
    dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return s, ds, dds


@kernel(refcounts=False, entry=False)
def _piece(t, v, lo):
    """np.searchsorted(t, v, side="right") - 1 for t (G,) in order: the last j with t[j] <= v
    (-1 if none; G - 1 for a NaN, which NumPy sorts last), tried first at ``lo`` and the piece
    after it (times in order), else by bisection."""
    G = t.shape[0]
    if v != v:
        return G - 1
    if 0 <= lo < G and t[lo] <= v and (lo + 1 == G or v < t[lo + 1]):
        return lo
    if 0 <= lo + 1 < G and t[lo + 1] <= v and (lo + 2 == G or v < t[lo + 2]):
        return lo + 1
    return last_at_most(t, v, lo - lo - 1, G - 1)


@kernel(refcounts=False, entry=False)
def _clip(x, lo, hi):
    """np.clip of a float: NaN stays NaN."""
    if x != x:
        return x
    return min(max(x, lo), hi)


@kernel(refcounts=False, entry=False)
def optimal_at(s, sd, t, stretch, tau, lo):
    """(s, s_dot, s_ddot, piece) of the time-optimal law (:class:`planners.timing.OptimalTimeLaw`:
    grid s (G,), path velocities sd (G,), arrival times t (G,), slow-down ``stretch``) at the
    local time tau [s], its piece looked for first at ``lo``."""
    G = t.shape[0]
    tt = _clip(tau / stretch, 0.0, t[G - 1])
    j = _piece(t, tt, lo)
    i = min(max(j, 0), G - 2)
    ds = s[i + 1] - s[i]
    sdd = (sd[i + 1] * sd[i + 1] - sd[i] * sd[i]) / (2.0 * ds)
    h = tt - t[i]
    pos = s[i] + sd[i] * h + 0.5 * sdd * h * h
    return _clip(pos, 0.0, 1.0), (sd[i] + sdd * h) / stretch, sdd / (stretch * stretch), j


@kernel(nogil=True)
def optimal_law(tau, s, sd, t, stretch):
    """:class:`planners.timing.OptimalTimeLaw` at local times tau (N,) -> s, s_dot, s_ddot (N,)."""
    N = tau.shape[0]
    out_s, out_sd, out_sdd = np.empty(N), np.empty(N), np.empty(N)
    lo = N - N  # (a variable: a literal 0 would compile the callees again)
    for k in range(N):
        out_s[k], out_sd[k], out_sdd[k], lo = optimal_at(s, sd, t, stretch, tau[k], lo)
    return out_s, out_sd, out_sdd


@kernel(nogil=True)
def quintic_optimal_law(tau, s, sd, t, stretch, T):
    """:class:`planners.timing.QuinticOptimalLaw` (the quintic over T [s] in the time of the
    optimal law given as in :func:`optimal_law`) at local times tau (N,) -> s, s_dot, s_ddot
    (N,)."""
    N = tau.shape[0]
    out_s, out_sd, out_sdd = np.empty(N), np.empty(N), np.empty(N)
    T_opt = t[t.shape[0] - 1] * stretch
    TT = T * T
    lo = N - N  # (a variable: a literal 0 would compile the callees again)
    for k in range(N):
        u = _clip(tau[k] / T, 0.0, 1.0)
        q5, d5, dd5 = unit_quintic(u)
        pos, vel, acc, lo = optimal_at(s, sd, t, stretch, T_opt * q5, lo)
        rate = T_opt * d5 / T
        out_s[k] = pos
        out_sd[k] = vel * rate
        out_sdd[k] = acc * rate * rate + vel * T_opt * dd5 / TT
    return out_s, out_sd, out_sdd


@kernel(nogil=True)
def path_scaling(u, T, c, x):
    """:func:`planners.timing.path_scaling`: s, s_dot, s_ddot (N,) at normalised times u (N,) of
    the quintic over T [s] in the path coordinate sigma, s = reparam(sigma) for the spline
    (c (4, m - 1, 1), knots x (m,)) of the reparametrisation; with no knots (x of size 0),
    s = sigma."""
    N = u.shape[0]
    sig, dsig, ddsig = np.empty(N), np.empty(N), np.empty(N)
    for k in range(N):
        sig[k], dsig[k], ddsig[k] = unit_quintic(u[k])
    TT = T * T
    if x.shape[0] == 0:
        for k in range(N):
            dsig[k] = dsig[k] / T
            ddsig[k] = ddsig[k] / TT
        return sig, dsig, ddsig
    s0, s1, s2 = np.empty((N, 1)), np.empty((N, 1)), np.empty((N, 1))
    value = N - N  # the derivative orders as variables (literals compile evaluate once each)
    evaluate(c, x, sig, value, s0)
    evaluate(c, x, sig, value + 1, s1)
    evaluate(c, x, sig, value + 2, s2)
    for k in range(N):
        a, b = s1[k, 0], s2[k, 0]
        sig[k] = _clip(s0[k, 0], 0.0, 1.0)
        ddsig[k] = (b * dsig[k] * dsig[k] + a * ddsig[k]) / TT
        dsig[k] = a * dsig[k] / T
    return sig, dsig, ddsig
