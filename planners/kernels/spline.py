"""The cubic spline's tridiagonal system, solved as LAPACK's ``dgtsv`` solves it (Gaussian
elimination with partial pivoting, the reference algorithm's order of operations): the same
bits as SciPy's ``solve_banded((1, 1), ...)``, which calls it; and its evaluation, the same bits
as SciPy's ``PPoly`` (:mod:`planners.spline`)."""

from __future__ import annotations

from planners.kernels import kernel


@kernel(refcounts=False, nogil=True)
def gtsv(dl, d, du, du2, b):
    """Solve A x = b in place for the (n, n) tridiagonal A with subdiagonal ``dl`` (n - 1,),
    diagonal ``d`` (n,) and superdiagonal ``du`` (n - 1,) (all overwritten by the
    factorisation; ``du2`` (n,) scratch for its second superdiagonal) and right-hand sides
    ``b`` (n, k), overwritten by x. Returns 0, or i + 1 where pivot i is exactly zero (A
    singular; b is then left part-solved, as LAPACK's INFO)."""
    n, k = b.shape[0], b.shape[1]
    for i in range(n - 1):
        du2[i] = 0.0
        if abs(d[i]) >= abs(dl[i]):  # no row interchange
            if d[i] == 0.0:
                return i + 1
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            for j in range(k):
                b[i + 1, j] = b[i + 1, j] - fact * b[i, j]
        else:  # interchange rows i and i + 1
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if i < n - 2:
                du2[i] = du[i + 1]
                du[i + 1] = -fact * du2[i]
            du[i] = temp
            for j in range(k):
                temp = b[i, j]
                b[i, j] = b[i + 1, j]
                b[i + 1, j] = temp - fact * b[i + 1, j]
    if d[n - 1] == 0.0:
        return n
    for j in range(k):  # back substitution with U
        b[n - 1, j] = b[n - 1, j] / d[n - 1]
        if n > 1:
            b[n - 2, j] = (b[n - 2, j] - du[n - 2] * b[n - 1, j]) / d[n - 2]
        for i in range(n - 3, -1, -1):
            b[i, j] = (b[i, j] - du[i] * b[i + 1, j] - du2[i] * b[i + 2, j]) / d[i]
    return 0


@kernel(refcounts=False, entry=False)
def last_at_most(x, v, a, b):
    """The last i in (a, b] with x[i] <= v for x in order, by bisection, else a (x[a] is not
    read: a may be -1)."""
    while a < b:
        mid = (a + b + 1) // 2
        if x[mid] <= v:
            a = mid
        else:
            b = mid - 1
    return a


@kernel(nogil=True)
def evaluate(c, x, xp, nu, out):
    """SciPy's ``PPoly`` evaluation into ``out`` (N, k): the ``nu``-th derivative (0-3) at each
    of ``xp`` (N,) of the piecewise cubics ``c`` (4, m - 1, k) (highest power first, in
    ``xp - x[i]``) over the knots ``x`` (m,), the end pieces extended beyond them. The piece
    is the one with x[i] <= xp < x[i + 1] (the last for xp = x[m - 1]): the previous point's
    or the next (points in order), else found by bisection. The power sum is SciPy's, term by
    term in its order: ``res = res + c_j h^p factor`` from 0.0, each power of h formed by
    repeated products as its loop forms them, written out per order (a factor of 1 and a
    power h^0 = 1 multiply exactly, so they are left out)."""
    m = x.shape[0]
    lo = 0
    for p in range(xp.shape[0]):
        v = xp[p]
        if v >= x[m - 1]:
            lo = m - 2
        elif not (v > x[0]):
            lo = 0
        elif not (x[lo] <= v and v < x[lo + 1]):
            if x[lo] <= v and lo + 2 < m and v < x[lo + 2]:
                lo += 1
            else:
                lo = last_at_most(x, v, lo - lo, m - 2)  # bisection for the piece
        h = v - x[lo]
        h2 = h * h
        if nu == 0:
            h3 = h2 * h
            for j in range(out.shape[1]):
                out[p, j] = (((0.0 + c[3, lo, j]) + c[2, lo, j] * h) + c[1, lo, j] * h2) + c[0, lo, j] * h3
        elif nu == 1:
            for j in range(out.shape[1]):
                out[p, j] = ((0.0 + c[2, lo, j]) + c[1, lo, j] * h * 2.0) + c[0, lo, j] * h2 * 3.0
        elif nu == 2:
            for j in range(out.shape[1]):
                out[p, j] = (0.0 + c[1, lo, j] * 2.0) + c[0, lo, j] * h * 6.0
        else:
            for j in range(out.shape[1]):
                out[p, j] = 0.0 + c[0, lo, j] * 6.0
