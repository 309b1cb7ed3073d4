"""Particle Swarm Optimisation: the paper's Algorithm I, vectorised over particles and problems.

Algorithm I with its typos fixed (k = 1 ... max_iterations):

1. positions X uniform in the box, velocities V uniform in +-``init_velocity`` x range (the
   paper's "initial velocity 10 % of position");
2. fitness F = f(X); personal bests P = X; global best g = argmin F;
3. inertia ``w_k = w_max - k (w_max - w_min) / max_iterations`` (0.9 -> 0.4 by default);
4. ``V = w_k V + c1 r1 (P - X) + c2 r2 (g - X)`` with r1, r2 ~ U(0, 1) per particle and dimension,
   then V is clamped to +- range of each dimension;
5. ``X = X + V`` then **clipped** to the box; a clipped component's velocity is set to zero
   (an absorbing wall, so particles do not stick to the wall with outward speed);
6. F = f(X); where F < F(P): P = X; g = best of P;
7. stop at ``max_iterations``, or when f(g) <= ``tol`` ("tolerance"), or when f(g) improved by
   less than ``stall_tol`` over the last ``stall_iterations`` iterations ("stalled").

That is the default (:data:`ALGORITHM_I`) and stays bit for bit the paper's method. The
variants, each an option (measured by ``bench/ik.py``: pure position-only IK, 50 particles x
100 iterations, 1,000 random reachable targets per arm, share within 1 mm):

* ``velocity_clamp`` < 1: |V| <= that fraction of the range (Algorithm I clamps to the whole
  range); ``velocity_clamp_final``: the clamp shrinks linearly to that fraction by the last
  iteration (exploration first, then a fine search).
* ``topology = "ring"``: each particle follows the best personal best among its
  ``neighbours`` on either side (lbest) instead of the global best: the swarm keeps several
  candidate basins alive for longer.
* The constriction form (Clerc and Kennedy 2002): ``V = chi (V + phi1 r1 (P - X) + phi2 r2
  (g - X))`` with phi = phi1 + phi2 > 4 and ``chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|`` is the
  inertia form with a constant ``w = chi`` and ``c_i = chi phi_i`` (:func:`constriction`);
  phi1 = phi2 = 2.05 (the paper's c range) gives w = 0.7298, c1 = c2 = 1.4962.

:data:`RING_CONSTRICTION` combines the three (constriction with phi_i = 2.05, a ring of 3 on
either side, the clamp 0.1 -> 0.005 of the range): position-only IK within 1 mm by 100
iterations on 99 % (Puma 560) and 99.7 % (ViperX 300) of the targets, against 85 % and 84 % for
Algorithm I; stagnation restarts (re-drawing the swarm when the best stalls) were measured too
and lost 1-30 points, so they are not offered.

The fitness takes the whole swarm at once: X of shape (problems, particles, dims) -> (problems,
particles). Randomness comes only from ``seed`` (an int or a ``numpy.random.Generator``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from planners.errors import PSOError
from planners.kernels import swarm as kswarm


@dataclass(frozen=True)
class PSOOptions:
    """PSO parameters (paper: w 0.9 -> 0.4, c1 = c2 in [2, 2.05], 10-100 particles)."""

    particles: int = 30
    max_iterations: int = 200
    w_max: float = 0.9
    w_min: float = 0.4
    c1: float = 2.0
    c2: float = 2.0
    init_velocity: float = 0.1
    tol: float | None = None
    stall_iterations: int | None = None
    stall_tol: float = 0.0
    topology: str = "global"  # or "ring": each particle follows its ring neighbourhood's best
    neighbours: int = 2  # ring: particles on each side
    velocity_clamp: float = 1.0  # |V| <= velocity_clamp x the box's range, per dimension
    velocity_clamp_final: float | None = None  # the clamp at the last iteration, reached
    # linearly from velocity_clamp (None: constant)

    def validate(self) -> None:
        if not isinstance(self.particles, (int, np.integer)) or self.particles < 2:
            raise PSOError(f"particles must be an integer >= 2, got {self.particles!r}")
        if not isinstance(self.max_iterations, (int, np.integer)) or self.max_iterations < 1:
            raise PSOError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        for name in ("w_max", "w_min", "c1", "c2", "init_velocity", "stall_tol"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise PSOError(f"{name} must be finite and >= 0, got {value!r}")
        if not 0 < self.velocity_clamp or not (
            self.velocity_clamp_final is None or 0 < self.velocity_clamp_final
        ):
            raise PSOError("velocity_clamp and velocity_clamp_final must be > 0")
        if self.w_min > self.w_max:
            raise PSOError(f"w_min ({self.w_min}) must be <= w_max ({self.w_max})")
        if self.tol is not None and not np.isfinite(self.tol):
            raise PSOError(f"tol must be finite or None, got {self.tol!r}")
        if self.topology not in ("global", "ring"):
            raise PSOError(f"topology must be 'global' or 'ring', got {self.topology!r}")
        if self.stall_iterations is not None and self.stall_iterations < 1:
            raise PSOError(f"stall_iterations must be >= 1 or None, got {self.stall_iterations!r}")


@dataclass(frozen=True, eq=False)
class PSOResult:
    """Outcome of one PSO problem.

    Attributes:
        position: (dims,) global best.
        fitness: its fitness.
        iterations: iterations run (0 if the initial swarm already met ``tol``).
        reason: ``"tolerance"``, ``"stalled"`` or ``"max_iterations"``.
        history: per-iteration arrays of length iterations + 1 (index 0 = initial swarm):
            ``best_fitness``, ``best_position`` (steps, dims) and whatever ``record`` returned.
    """

    position: np.ndarray
    fitness: float
    iterations: int
    reason: str
    history: dict[str, np.ndarray] = field(default_factory=dict)
    swarm_best: np.ndarray | None = None  # (particles, dims) personal bests at the end
    swarm_fitness: np.ndarray | None = None  # (particles,)


def constriction(phi1: float = 2.05, phi2: float = 2.05) -> dict[str, float]:
    """Clerc-Kennedy constriction as inertia-form parameters: ``{w_max, w_min, c1, c2}`` with
    w = chi and c_i = chi phi_i, chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|, phi = phi1 + phi2 > 4.
    """
    phi = phi1 + phi2
    if phi <= 4.0:
        raise PSOError(f"constriction needs phi1 + phi2 > 4, got {phi}")
    chi = 2.0 / abs(2.0 - phi - np.sqrt(phi * phi - 4.0 * phi))
    return {"w_max": chi, "w_min": chi, "c1": chi * phi1, "c2": chi * phi2}


ALGORITHM_I = PSOOptions()  # the paper's method as written (module docstring)
RING_CONSTRICTION = PSOOptions(
    **constriction(),
    topology="ring",
    neighbours=3,
    velocity_clamp=0.1,
    velocity_clamp_final=0.005,
)


BatchFitness = Callable[[np.ndarray, np.ndarray], np.ndarray]
Recorder = Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]


def _check_bounds(lower, upper, problems: int) -> tuple[np.ndarray, np.ndarray]:
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if lower.shape != upper.shape or lower.ndim not in (1, 2):
        raise PSOError(
            f"lower and upper must have the same shape (dims,), got {lower.shape}, {upper.shape}"
        )
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise PSOError("bounds must be finite")
    if np.any(lower >= upper):
        raise PSOError("every lower bound must be < its upper bound")
    # Writable contiguous copies: the compiled update then sees one array type, whatever the
    # caller passed (a broadcast view is read-only and strided: a second compilation).
    shape = (problems, lower.shape[-1])
    return (np.ascontiguousarray(np.broadcast_to(lower, shape)).copy(),
            np.ascontiguousarray(np.broadcast_to(upper, shape)).copy())  # fmt: skip


@dataclass(frozen=True, eq=False)
class SwarmBatch:
    """The outcome of :func:`swarm_batch` as arrays over the B problems.

    Attributes:
        position: (B, dims) global bests; fitness: (B,) theirs.
        iterations: (B,) iterations run; reason: B strings (see :class:`PSOResult`).
        history: per key (B, steps, ...) with steps = the most iterations run + 1; problem b's
            entries past ``iterations[b]`` repeat its last (it had stopped).
        swarm_best: (B, particles, dims) personal bests at the end; swarm_fitness: (B,
            particles).
    """

    position: np.ndarray
    fitness: np.ndarray
    iterations: np.ndarray
    reason: list[str]
    history: dict[str, np.ndarray]
    swarm_best: np.ndarray
    swarm_fitness: np.ndarray

    def results(self) -> list[PSOResult]:
        """One :class:`PSOResult` per problem, its arrays rows of these (views: nothing else
        writes them)."""
        fit, its = self.fitness.tolist(), self.iterations.tolist()
        return [
            PSOResult(
                position=self.position[b],
                fitness=fit[b],
                iterations=its[b],
                reason=self.reason[b],
                history={key: val[b, : its[b] + 1] for key, val in self.history.items()},
                swarm_best=self.swarm_best[b],
                swarm_fitness=self.swarm_fitness[b],
            )
            for b in range(len(its))
        ]


def swarm_batch(
    fitness: BatchFitness,
    lower: np.ndarray,
    upper: np.ndarray,
    problems: int,
    options: PSOOptions = PSOOptions(),
    *,
    seed: int | np.random.Generator | None = 0,
    init: np.ndarray | None = None,
    record: Recorder | None = None,
    bounded: bool = False,
) -> SwarmBatch:
    """Solve ``problems`` independent PSO problems in one vectorised loop, results as arrays
    (``.results()`` gives one :class:`PSOResult` per problem; a caller of thousands of small
    problems can skip building them).

    Args:
        fitness: ``f(X, idx)``, X (b, particles, dims) for the problems ``idx`` (b,) still
            running -> (b, particles). Lower is better. With ``bounded``, ``f(X, idx, bound)``
            with bound (b, particles) each particle's personal-best fitness (+inf at the
            first evaluation): where the fitness is >= bound it may return any value >= bound
            (a particle only moves its personal best on a lower value, so the run is bit for
            bit the same; the fitness can skip work for a position that cannot win).
        lower, upper: (dims,) or (problems, dims) box.
        problems: number of problems.
        options: :class:`PSOOptions`.
        seed: int or Generator; the same seed gives bit-identical results.
        init: optional (problems, k, dims) positions for the first k particles (warm starts).
        record: optional ``record(gbest (b, dims), idx) -> {name: (b,) array}``, stored per
            iteration in each result's ``history``.
    """
    options.validate()
    if problems < 1:
        raise PSOError(f"problems must be >= 1, got {problems}")
    lo, hi = _check_bounds(lower, upper, problems)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    B, P, D = problems, int(options.particles), lo.shape[-1]
    span = (hi - lo)[:, None, :]
    X = lo[:, None, :] + rng.random((B, P, D)) * span
    V = options.init_velocity * span * (2.0 * rng.random((B, P, D)) - 1.0)
    if init is not None:
        init = np.asarray(init, dtype=float)
        if init.ndim != 3 or init.shape[0] != B or init.shape[2] != D or init.shape[1] > P:
            raise PSOError(f"init must have shape ({B}, k <= {P}, {D}), got {init.shape}")
        k = init.shape[1]
        X[:, :k] = np.clip(init, lo[:, None, :], hi[:, None, :])
    everyone = np.arange(B)
    if bounded:
        F = np.asarray(fitness(X, everyone, np.full((B, P), np.inf)), dtype=float)
    else:
        F = np.asarray(fitness(X, everyone), dtype=float)
    pbest, pbest_f = X.copy(), F.copy()
    g_idx = np.argmin(F, axis=1)
    gbest = X[everyone, g_idx].copy()
    gbest_f = F[everyone, g_idx].copy()

    hist: dict[str, list] = {"best_fitness": [gbest_f.copy()], "best_position": [gbest.copy()]}
    if record is not None:
        for key, val in record(gbest, everyone).items():
            hist[key] = [np.asarray(val, float).copy()]
    iterations = np.zeros(B, dtype=int)
    reason = np.array(["max_iterations"] * B, dtype=object)
    active = np.ones(B, dtype=bool)
    if options.tol is not None:
        hit = gbest_f <= options.tol
        reason[hit] = "tolerance"
        active &= ~hit
    stall = options.stall_iterations
    vmax = options.velocity_clamp * span
    ring = options.topology == "ring"
    if ring:
        offsets = np.arange(-options.neighbours, options.neighbours + 1)
        hood = (np.arange(P)[:, None] + offsets[None, :]) % P  # (P, 2k+1)

    for k in range(1, options.max_iterations + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        w = options.w_max - k * (options.w_max - options.w_min) / options.max_iterations
        whole = idx.size == B  # all running: work on the arrays in place, no gathers
        sel = slice(None) if whole else idx
        Xa, Va, pb, pbf = X[sel], V[sel], pbest[sel], pbest_f[sel]
        r1 = rng.random(Xa.shape)
        r2 = rng.random(Xa.shape)
        if ring:
            best_in_hood = hood[np.arange(P), np.argmin(pbf[:, hood], axis=2)]  # (b, P)
            social = np.take_along_axis(pb, best_in_hood[..., None], axis=1)
        else:
            social = gbest[sel][:, None, :].copy()
        va_max = vmax[sel]
        if options.velocity_clamp_final is not None:  # linear from velocity_clamp to final
            shrink = options.velocity_clamp_final / options.velocity_clamp - 1.0
            va_max = va_max * (1.0 + k / options.max_iterations * shrink)
        # Steps 4-5 in one compiled pass (in place; gathered copies when some have stopped).
        kswarm.swarm_move(Xa, Va, pb, social, r1, r2, w, options.c1, options.c2,
                           np.ascontiguousarray(va_max[:, 0]), lo[sel], hi[sel])  # fmt: skip
        Fa = fitness(Xa, idx, pbf) if bounded else fitness(Xa, idx)
        Fa = np.ascontiguousarray(Fa, dtype=float)
        gb, gbf = (gbest, gbest_f) if whole else (gbest[idx], gbest_f[idx])
        kswarm.swarm_bests(Xa, Fa, pb, pbf, gb, gbf)  # step 6
        if not whole:
            X[idx], V[idx], pbest[idx], pbest_f[idx] = Xa, Va, pb, pbf
            gbest[idx], gbest_f[idx] = gb, gbf
        iterations[idx] = k
        hist["best_fitness"].append(gbest_f.copy())
        hist["best_position"].append(gbest.copy())
        if record is not None:
            rec = record(gbest[idx], idx)
            for key, val in rec.items():
                row = hist[key][-1].copy()
                row[idx] = val
                hist[key].append(row)
        if options.tol is not None:
            hit = active & (gbest_f <= options.tol)
            reason[hit] = "tolerance"
            active &= ~hit
        if stall is not None and k >= stall:
            before = hist["best_fitness"][k - stall]
            flat = active & (before - gbest_f <= options.stall_tol)
            reason[flat] = "stalled"
            active &= ~flat
    stacked = {key: np.stack(val, axis=1) for key, val in hist.items()}  # (B, steps, ...)
    return SwarmBatch(gbest, gbest_f, iterations, reason.tolist(), stacked, pbest, pbest_f)


def pso(
    fitness: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    options: PSOOptions = PSOOptions(),
    *,
    seed: int | np.random.Generator | None = 0,
    init: np.ndarray | None = None,
    record: Callable[[np.ndarray], dict[str, float]] | None = None,
    bounded: bool = False,
) -> PSOResult:
    """Minimise ``fitness`` over the box [lower, upper].

    Args:
        fitness: X (particles, dims) -> (particles,); with ``bounded``, ``f(X, bound)`` may
            return any value >= bound (particles,) where its value is >= bound (see
            :func:`swarm_batch`).
        lower, upper: (dims,) bounds, finite, lower < upper.
        options: :class:`PSOOptions`.
        seed: int or Generator.
        init: optional (k, dims) warm-start positions for the first k particles.
        record: optional ``record(gbest (dims,)) -> {name: float}`` stored per iteration.
    """
    lower = np.asarray(lower, dtype=float)
    if lower.ndim != 1:
        raise PSOError(f"lower must have shape (dims,), got {lower.shape}")
    rec = None
    if record is not None:
        rec = lambda g, idx: {k: np.atleast_1d(v) for k, v in record(g[0]).items()}  # noqa: E731
    if bounded:
        batch = lambda X, idx, bound: np.asarray(fitness(X[0], bound[0]))[None, :]  # noqa: E731
    else:
        batch = lambda X, idx: np.asarray(fitness(X[0]))[None, :]  # noqa: E731
    return swarm_batch(
        batch,
        lower,
        upper,
        1,
        options,
        seed=seed,
        init=None if init is None else np.asarray(init, float)[None],
        record=rec,
        bounded=bounded,
    ).results()[0]
