"""The swarm's update in compiled code (planners.pso, Algorithm I steps 4-6), in place."""

from __future__ import annotations

from planners.kernels import kernel


@kernel
def swarm_move(X, V, pb, social, r1, r2, w, c1, c2, vmax, lo, hi):
    """In place, for X, V, pb, r1, r2 (b, P, D): ``V = w V + c1 r1 (pb - X) + c2 r2 (social -
    X)`` (social (b, 1, D): the global best, or (b, P, D): each particle's neighbourhood best),
    V clamped to +-vmax (b, D), ``X = X + V`` clipped to [lo, hi] (b, D), and V zeroed in every
    clipped component. The same operations in the same order as numpy's, so the same bits."""
    b, P, D = X.shape
    shared = social.shape[1] == 1
    for i in range(b):
        for p in range(P):
            sp = 0 if shared else p
            for j in range(D):
                x = X[i, p, j]
                v = w * V[i, p, j] + c1 * r1[i, p, j] * (pb[i, p, j] - x) + c2 * r2[i, p, j] * (
                    social[i, sp, j] - x
                )
                v = min(max(v, -vmax[i, j]), vmax[i, j])
                x = x + v
                if x < lo[i, j] or x > hi[i, j]:
                    x = min(max(x, lo[i, j]), hi[i, j])
                    v = 0.0
                X[i, p, j] = x
                V[i, p, j] = v


@kernel
def swarm_bests(X, F, pb, pbf, gbest, gbest_f):
    """In place: personal bests pb (b, P, D), pbf (b, P) take X, F where F < pbf; the global
    best gbest (b, D), gbest_f (b,) takes the best personal best (the first of equals) where it
    is better."""
    b, P, D = X.shape
    for i in range(b):
        g = 0
        for p in range(P):
            if F[i, p] < pbf[i, p]:
                pbf[i, p] = F[i, p]
                for j in range(D):
                    pb[i, p, j] = X[i, p, j]
            if pbf[i, p] < pbf[i, g]:
                g = p
        if pbf[i, g] < gbest_f[i]:
            gbest_f[i] = pbf[i, g]
            for j in range(D):
                gbest[i, j] = pb[i, g, j]
