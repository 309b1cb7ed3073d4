import numpy as np
import pytest

from planners.errors import PSOError
from planners.pso import PSOOptions, pso, swarm_batch


def sphere(X):
    return np.sum(X**2, axis=-1)


def rosenbrock(X):
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=-1)


def rastrigin(X):
    return 10.0 * X.shape[1] + np.sum(X**2 - 10.0 * np.cos(2 * np.pi * X), axis=-1)


@pytest.mark.parametrize(
    "f, dims, bound, optimum, tol",
    [
        (sphere, 2, 5.0, np.zeros(2), 1e-8),
        (sphere, 10, 5.0, np.zeros(10), 1e-6),
        (rosenbrock, 2, 2.0, np.ones(2), 1e-4),
        (rosenbrock, 3, 2.0, np.ones(3), 1e-2),
        (rastrigin, 2, 5.12, np.zeros(2), 1e-6),
        (rastrigin, 5, 5.12, np.zeros(5), 1e-6),
    ],
)
def test_standard_functions(f, dims, bound, optimum, tol):
    res = pso(
        f,
        np.full(dims, -bound),
        np.full(dims, bound),
        PSOOptions(particles=40, max_iterations=1000),
        seed=1,
    )
    assert res.fitness < tol
    np.testing.assert_allclose(res.position, optimum, atol=np.sqrt(tol) * 10)
    assert res.iterations == 1000 and res.reason == "max_iterations"
    assert res.history["best_fitness"].shape == (1001,)
    assert np.all(np.diff(res.history["best_fitness"]) <= 0)  # the global best never worsens


def test_same_seed_same_bits_other_seed_differs():
    args = (
        rastrigin,
        np.full(4, -5.12),
        np.full(4, 5.12),
        PSOOptions(particles=20, max_iterations=50),
    )
    a, b, c = pso(*args, seed=7), pso(*args, seed=7), pso(*args, seed=8)
    assert np.array_equal(a.position, b.position)
    assert np.array_equal(a.history["best_fitness"], b.history["best_fitness"])
    assert not np.array_equal(a.position, c.position)


def test_bounds_respected_everywhere():
    seen = []

    def f(X):
        seen.append(X.copy())
        return np.sum((X - 10.0) ** 2, axis=-1)  # optimum outside the box

    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 0.5, 3.0])
    res = pso(f, lo, hi, PSOOptions(particles=15, max_iterations=60), seed=0)
    allX = np.concatenate(seen)
    assert np.all(allX >= lo) and np.all(allX <= hi)
    np.testing.assert_allclose(res.position, hi)


def test_tolerance_stop_and_stall_stop():
    res = pso(
        sphere, np.full(3, -1.0), np.full(3, 1.0), PSOOptions(tol=1e-3, max_iterations=500), seed=0
    )
    assert res.reason == "tolerance" and res.fitness <= 1e-3 and res.iterations < 500
    flat = pso(
        lambda X: np.zeros(len(X)),
        np.full(2, -1.0),
        np.full(2, 1.0),
        PSOOptions(stall_iterations=5, max_iterations=500),
        seed=0,
    )
    assert flat.reason == "stalled" and flat.iterations == 5


def test_warm_start_particle_is_used():
    target = np.array([0.3, -0.2, 0.1])
    res = pso(
        lambda X: np.sum((X - target) ** 2, -1),
        np.full(3, -1.0),
        np.full(3, 1.0),
        PSOOptions(particles=5, max_iterations=1),
        seed=0,
        init=target[None],
    )
    assert res.fitness == 0.0


def test_record_extra_history():
    res = pso(
        sphere,
        np.full(2, -1.0),
        np.full(2, 1.0),
        PSOOptions(max_iterations=20),
        seed=0,
        record=lambda g: {"norm": float(np.linalg.norm(g))},
    )
    assert res.history["norm"].shape == (21,)
    np.testing.assert_allclose(res.history["norm"] ** 2, res.history["best_fitness"], rtol=1e-9)


def test_batch_matches_independent_problems_and_fitness_sees_whole_swarm():
    shapes = []

    def f(X, idx):
        shapes.append(X.shape)
        return np.sum((X - idx[:, None, None] * 0.1) ** 2, axis=-1)

    res = swarm_batch(
        f,
        np.full(2, -1.0),
        np.full(2, 1.0),
        3,
        PSOOptions(particles=12, max_iterations=200),
        seed=0,
    ).results()
    assert shapes[0] == (3, 12, 2)
    for b, r in enumerate(res):
        np.testing.assert_allclose(r.position, [0.1 * b] * 2, atol=1e-5)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"options": PSOOptions(particles=1)}, "particles"),
        ({"options": PSOOptions(max_iterations=0)}, "max_iterations"),
        ({"options": PSOOptions(c1=float("nan"))}, "c1"),
        ({"options": PSOOptions(w_min=0.95)}, "w_min"),
        ({"lower": np.array([0.0, 1.0])}, "lower bound must be < its upper"),
        ({"lower": np.array([-np.inf, 0.0])}, "finite"),
    ],
)
def test_invalid_inputs(kwargs, match):
    args = {"lower": np.array([-1.0, -1.0]), "upper": np.array([1.0, 1.0]), "options": PSOOptions()}
    args.update(kwargs)
    with pytest.raises(PSOError, match=match):
        pso(sphere, args["lower"], args["upper"], args["options"])


def test_algorithm_one_as_written_keeps_its_old_results():
    """The paper's Algorithm I (the defaults) gives, for a fixed seed, the bits it gave before
    the variants were added (values recorded from the version without them)."""
    from planners.pso import PSOOptions, pso

    def f(X):
        return ((X - 0.3) ** 2).sum(-1) + np.sin(5 * X).sum(-1)

    res = pso(f, [-2, -2, -2], [2, 2, 2], PSOOptions(particles=20, max_iterations=50), seed=7)
    assert res.position.tolist() == [0.9068502924694001, -0.2793522094463815, -0.2544746327218965]
    assert res.fitness == -1.9135123818716941


@pytest.mark.parametrize("variant", [{"topology": "ring"}, {"velocity_clamp": 0.1}])
def test_variants_converge_and_keep_their_rules(variant):
    from planners.pso import PSOOptions, pso

    opts = PSOOptions(particles=30, max_iterations=150, **variant)
    seen = []

    def sphere(X):
        seen.append(X.copy())
        return ((X - 0.5) ** 2).sum(-1)

    res = pso(sphere, [-3] * 4, [3] * 4, opts, seed=1)
    assert res.fitness < 1e-6
    steps = np.diff(np.stack(seen), axis=0)  # |X_k+1 - X_k| <= clamp x range
    assert np.abs(steps).max() <= opts.velocity_clamp * 6 + 1e-12
    with pytest.raises(Exception, match="topology"):
        pso(sphere, [-1], [1], PSOOptions(topology="star"), seed=0)


def test_constriction_is_the_inertia_form_with_chi():
    """Clerc-Kennedy's chi for phi = 4.1 is 0.72984; the inertia-form swarm with w = chi and
    c_i = chi phi_i moves exactly as the constriction update V = chi (V + phi1 r1 (P - X) +
    phi2 r2 (g - X)) written out here independently, draw for draw."""
    from planners.pso import PSOOptions, constriction, pso

    p = constriction(2.05, 2.05)
    assert p["w_max"] == p["w_min"] == pytest.approx(0.7298437881, abs=1e-9)
    assert p["c1"] == p["c2"] == pytest.approx(0.7298437881 * 2.05, abs=1e-9)
    with pytest.raises(Exception, match="phi1"):
        constriction(2.0, 2.0)

    def f(X):
        return ((X - 0.3) ** 2).sum(-1) + 0.1 * np.sin(7 * X).sum(-1)

    lo, hi, P, D, iters = np.full(3, -2.0), np.full(3, 2.0), 12, 3, 40
    ours = pso(f, lo, hi, PSOOptions(particles=P, max_iterations=iters, **p), seed=5)
    rng = np.random.default_rng(5)  # the reference: the same draws in the same order
    span = hi - lo
    X = lo + rng.random((1, P, D)) * span
    V = 0.1 * span * (2.0 * rng.random((1, P, D)) - 1.0)
    X, V = X[0], V[0]
    F = f(X)
    pb, pbf = X.copy(), F.copy()
    chi, phi = p["w_max"], 2.05
    for _ in range(iters):
        g = pb[np.argmin(pbf)]
        r1, r2 = rng.random((1, P, D))[0], rng.random((1, P, D))[0]
        V = chi * (V + phi * r1 * (pb - X) + phi * r2 * (g - X))
        V = np.clip(V, -span, span)
        X = X + V
        out = (X < lo) | (X > hi)
        X = np.clip(X, lo, hi)
        V[out] = 0.0
        F = f(X)
        better = F < pbf
        pb[better], pbf[better] = X[better], F[better]
    np.testing.assert_allclose(ours.position, pb[np.argmin(pbf)], rtol=0, atol=1e-12)


def test_ring_constriction_reaches_position_targets_algorithm_one_misses():
    """Seeded, on 40 random reachable Puma positions: the reliable variant brings nearly all
    within 1 mm by 100 iterations of 50 particles, and more than Algorithm I as written."""
    from dataclasses import replace

    from planners import fkine, get_robot
    from planners.ik import POSITION_ONLY, IKProblem
    from planners.pso import ALGORITHM_I, RING_CONSTRICTION, swarm_batch

    robot = get_robot("puma560")
    q = np.random.default_rng(4).uniform(robot.qlim[:, 0], robot.qlim[:, 1], (40, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q), POSITION_ONLY)
    share = {}
    for name, opts in (("ring", RING_CONSTRICTION), ("alg1", ALGORITHM_I)):
        runs = swarm_batch(
            problem.fitness, robot.qlim[:, 0], robot.qlim[:, 1], 40,
            replace(opts, particles=50, max_iterations=100), seed=1,
        ).results()  # fmt: skip
        share[name] = np.mean([r.fitness <= 1e-3 for r in runs])
    assert share["ring"] >= 0.95
    assert share["ring"] > share["alg1"]


def test_bounded_fitness_gives_the_same_bits_and_is_asked_with_personal_bests():
    """With ``bounded``, the fitness learns each particle's personal-best fitness and may return
    any value >= it where it cannot win: returning ``bound + 1`` there (skipping the exact
    value) gives the same run, bit for bit; the bound it is given is the personal best."""

    def rastrigin(X):
        return 10 * X.shape[-1] + (X * X - 10 * np.cos(2 * np.pi * X)).sum(axis=-1)

    seen = []

    def bounded(X, bound):
        f = rastrigin(X)
        seen.append((f.copy(), bound.copy()))
        return np.where(f >= bound, bound + 1.0, f)

    opts = PSOOptions(particles=20, max_iterations=60, stall_iterations=15, stall_tol=1e-9)
    lo, hi = -5.12 * np.ones(4), 5.12 * np.ones(4)
    plain = pso(rastrigin, lo, hi, opts, seed=7)
    cut = pso(bounded, lo, hi, opts, seed=7, bounded=True)
    assert np.array_equal(plain.position, cut.position) and plain.fitness == cut.fitness
    assert plain.iterations == cut.iterations
    assert np.array_equal(plain.history["best_fitness"], cut.history["best_fitness"])
    assert np.all(np.isinf(seen[0][1]))  # the first evaluation must be exact
    # Later bounds are the running personal bests: never rising, and each the lowest value
    # that particle has had so far.
    best = seen[0][0]
    for f, bound in seen[1:]:
        np.testing.assert_array_equal(bound, best)
        best = np.minimum(best, f)
    skipped = sum(int((f >= b).sum()) for f, b in seen[1:])
    assert skipped > 0.3 * opts.particles * (len(seen) - 1)  # the case it exists for
