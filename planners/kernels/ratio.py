"""The limit ratio of a path's samples under a time law, in one compiled pass: the chain rule's
joint velocities and accelerations and their ratio to the limits without the (N, n) temporaries
that NumPy makes of each product (:meth:`planners.limits.Limits.chain_ratio`)."""

from __future__ import annotations

import math

import numpy as np

from planners.kernels import kernel


@kernel(refcounts=False, entry=False)
def _maximum(a, b):
    """np.maximum of two floats: NaN if either is (the first), else the larger."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a >= b else b


@kernel(nogil=True)
def chain_ratio(d1, d2, s1, s2, velocity, acceleration):
    """Per sample k, max(max_j |d1 s1| / v_j, sqrt(max_j |d2 s1^2 + d1 s2| / a_j)) (N,): the limit
    ratio of qd = d1[k] s1[k] and qdd = d2[k] (s1[k] s1[k]) + d1[k] s2[k], each product and sum
    rounded as NumPy's elementwise operations round them, NaN kept as np.maximum keeps it (the
    same bits as :meth:`planners.limits.Limits.ratio` of those arrays).

    Args:
        d1, d2: (N, n) the path's first and second derivatives Q'(s), Q''(s) at the samples.
        s1, s2: (N,) the path velocity s_dot and acceleration s_ddot.
        velocity, acceleration: (n,) the limits [rad/s, rad/s^2].
    """
    N, n = d1.shape
    out = np.empty(N)
    for k in range(N):
        a = s1[k]
        aa = a * a
        b = s2[k]
        v = abs(d1[k, 0] * a) / velocity[0]
        w = abs(d2[k, 0] * aa + d1[k, 0] * b) / acceleration[0]
        for j in range(1, n):
            v = _maximum(v, abs(d1[k, j] * a) / velocity[j])
            w = _maximum(w, abs(d2[k, j] * aa + d1[k, j] * b) / acceleration[j])
        out[k] = _maximum(v, math.sqrt(w))
    return out
