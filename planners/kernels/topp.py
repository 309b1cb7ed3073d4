"""Time-optimal path parameterisation by reachability analysis (TOPP-RA, Pham & Pham 2018), in
compiled code, for constraints linear in the path acceleration and squared path velocity.

Along a path Q(s) with grid s_0 < ... < s_N, the unknowns are x_i = s_dot^2 at each grid point
and u_i = s_ddot, constant on [s_i, s_i+1], so that x_i+1 = x_i + 2 ds_i u_i. A joint
acceleration Q'(s) u + Q''(s) x, a joint torque and every other constraint toppra calls
"canonical linear" reads ``lo_j <= a_ij u + b_ij x + c_ij <= hi_j``; a velocity limit bounds
x alone (x <= xmax_i). The backward pass finds each point's controllable set K_i, the x from
which the rest of the path can still come to rest within the constraints: the projection onto
x of a polygon in (u, x), here by Fourier-Motzkin elimination of u (every pair of an upper and
a lower bound of u gives one bound of x), exact, where toppra solves two LPs a point. The
forward pass then takes, from x_0 = 0, the largest u that keeps x_i+1 in K_i+1.

Discretisation as toppra's defaults: a constraint marked ``interpolated`` (joint
accelerations) also holds at s_i+1 with x_i+1 = x_i + 2 ds_i u_i (first-order interpolation);
the others (torques) hold at the grid points only (collocation).
"""

from __future__ import annotations

import numpy as np

from planners.kernels import kernel

# A bound of u whose coefficient is below this share of its row's size is a bound of x alone.
FLAT = 1e-12
# Infeasibility tolerance of a controllable set (relative).
SLACK = 1e-9


@kernel(refcounts=False, entry=False)
def _rows(i, ds, xmax, a, b, c, lo, hi, interpolated, k_lo, k_hi, rows):
    """The rows alpha u + beta x <= gamma of grid interval i into rows (R, 3); returns their
    count: the constraints at s_i, the interpolated ones at s_i+1, x in [0, xmax_i], and x_i+1
    = x + 2 ds_i u in [k_lo, k_hi]."""
    m = a.shape[1]
    r = 0
    for j in range(m):
        rows[r, 0], rows[r, 1], rows[r, 2] = a[i, j], b[i, j], hi[i, j] - c[i, j]
        rows[r + 1, 0], rows[r + 1, 1], rows[r + 1, 2] = -a[i, j], -b[i, j], c[i, j] - lo[i, j]
        r += 2
        if interpolated[j]:
            al = a[i + 1, j] + 2.0 * ds[i] * b[i + 1, j]
            be = b[i + 1, j]
            rows[r, 0], rows[r, 1], rows[r, 2] = al, be, hi[i + 1, j] - c[i + 1, j]
            rows[r + 1, 0], rows[r + 1, 1], rows[r + 1, 2] = -al, -be, c[i + 1, j] - lo[i + 1, j]
            r += 2
    rows[r, 0], rows[r, 1], rows[r, 2] = 0.0, 1.0, xmax[i]
    rows[r + 1, 0], rows[r + 1, 1], rows[r + 1, 2] = 0.0, -1.0, 0.0
    rows[r + 2, 0], rows[r + 2, 1], rows[r + 2, 2] = 2.0 * ds[i], 1.0, k_hi
    rows[r + 3, 0], rows[r + 3, 1], rows[r + 3, 2] = -2.0 * ds[i], -1.0, -k_lo
    return r + 4


@kernel(refcounts=False, entry=False)
def _x_range(rows, count, out):
    """The projection onto x of {(u, x): rows[:count] hold} into out (2,) = (lowest, highest);
    returns False where it is empty (beyond SLACK)."""
    x_lo, x_hi = 0.0, np.inf
    for r in range(count):  # the rows that bound x alone
        al, be, ga = rows[r, 0], rows[r, 1], rows[r, 2]
        if abs(al) <= FLAT * (abs(al) + abs(be)) and be != 0.0:
            if be > 0.0:
                x_hi = min(x_hi, ga / be)
            else:
                x_lo = max(x_lo, ga / be)
    for p in range(count):  # every pair of an upper bound (alpha > 0) and a lower bound of u
        ap, bp, gp = rows[p, 0], rows[p, 1], rows[p, 2]
        if not ap > FLAT * (ap + abs(bp)):
            continue
        for q in range(count):
            aq, bq, gq = rows[q, 0], rows[q, 1], rows[q, 2]
            if not -aq > FLAT * (-aq + abs(bq)):
                continue
            # (gq - bq x) / aq <= u <= (gp - bp x) / ap  =>  x (ap bq - aq bp) <= ap gq - aq gp
            e = ap * bq - aq * bp
            f = ap * gq - aq * gp
            if abs(e) <= FLAT * (abs(ap * bq) + abs(aq * bp)):
                if f < -SLACK * (abs(ap * gq) + abs(aq * gp)):
                    return False
            elif e > 0.0:
                x_hi = min(x_hi, f / e)
            else:
                x_lo = max(x_lo, f / e)
    out[0], out[1] = x_lo, x_hi
    return x_hi >= x_lo - SLACK * max(1.0, abs(x_lo))


@kernel(refcounts=False, entry=False)
def _u_max(rows, count, x):
    """The largest u with rows[:count] holding at x (the least upper bound; where rounding has
    left it below a lower bound, that bound)."""
    u_hi, u_lo = np.inf, -np.inf
    for r in range(count):
        al, be, ga = rows[r, 0], rows[r, 1], rows[r, 2]
        if abs(al) <= FLAT * (abs(al) + abs(be)):
            continue
        bound = (ga - be * x) / al
        if al > 0.0:
            u_hi = min(u_hi, bound)
        else:
            u_lo = max(u_lo, bound)
    return u_hi if u_hi >= u_lo else u_lo


@kernel
def reachability(s, xmax, a, b, c, lo, hi, interpolated):
    """The time-optimal x = s_dot^2 (G,) at the grid s (G,), at rest at both ends, or an empty
    array where none exists (module docstring).

    Args:
        xmax: (G,) the bound of x at each point (velocity limits; infinite where none).
        a, b, c, lo, hi: (G, m) lo <= a u + b x + c <= hi at each point.
        interpolated: (m,) bool: constraint j also holds at the end of each interval.
    """
    G = s.shape[0]
    N = G - 1
    m = a.shape[1]
    ds = np.empty(N)
    for i in range(N):
        ds[i] = s[i + 1] - s[i]
    rows = np.empty((4 * m + 4, 3))
    k_lo, k_hi = np.zeros(G), np.zeros(G)  # controllable sets; K_N = {0}
    span = np.empty(2)
    for i in range(N - 1, -1, -1):
        count = _rows(i, ds, xmax, a, b, c, lo, hi, interpolated, k_lo[i + 1], k_hi[i + 1], rows)
        if not _x_range(rows, count, span):
            return np.empty(0)
        k_lo[i], k_hi[i] = max(span[0], 0.0), max(span[1], max(span[0], 0.0))
    if k_lo[0] > 0.0:
        return np.empty(0)
    x = np.zeros(G)
    for i in range(N):
        count = _rows(i, ds, xmax, a, b, c, lo, hi, interpolated, k_lo[i + 1], k_hi[i + 1], rows)
        u = _u_max(rows, count, x[i])
        x[i + 1] = min(max(x[i] + 2.0 * ds[i] * u, k_lo[i + 1], 0.0), k_hi[i + 1])
    x[N] = 0.0
    return x
