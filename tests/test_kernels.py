"""The compiled kernels against independent computations: scipy's rotation log, finite
differences of the IK error, the DH product written out in plain Python, and the numpy-level
collision queries built on other kernels; and the rules the kernels are written by (no
threading runtime, one compilation per kernel)."""

import inspect
import math
from pathlib import Path

import numpy as np
import pytest
from kernel_entry import entry
from scipy.spatial.transform import Rotation

from planners import kernels
from planners.collision import CollisionModel, Margins
from planners.generate import SuiteOptions, generate_suite
from planners.ik import IKProblem, LMOptions, default_weights
from planners.kernels import chain as kchain
from planners.kernels import compiling, libraries
from planners.kernels import ik as kik
from planners.kernels import quintic as kquintic
from planners.kinematics import fkine
from planners.robot_files import get_robot
from planners.scenario import scenario_from_dict
from planners.transforms import rotation_log


def test_rotation_log_matches_scipy_everywhere_including_near_pi():
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(400, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate(
        [rng.uniform(0, np.pi, 100), np.pi - 10.0 ** -rng.uniform(1, 12, 200), np.zeros(100)]
    )
    rv = axes * angles[:, None]
    R = Rotation.from_rotvec(rv).as_matrix()
    ours = rotation_log(R)
    # Near pi the sign of the axis is a free choice: compare the rotations the vectors make.
    np.testing.assert_allclose(Rotation.from_rotvec(ours).as_matrix(), R, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(ours, axis=1), angles, atol=1e-9)
    away = angles < np.pi - 1e-3
    np.testing.assert_allclose(ours[away], rv[away], atol=1e-9)


def _dh_frames_plain(robot, q):
    """Eq. 1 frame by frame in plain Python floats (IEEE doubles, no fused multiply-add): A_i =
    Rz(theta) Tz(d) Tx(a) Rx(alpha) entry by entry, then frame i-1 @ A_i row by row."""
    frames = [np.array(robot.base, dtype=float)]
    for i in range(robot.n):
        a, alpha, d, off = (float(x) for x in robot.dh[i])
        ct, st = math.cos(float(q[i]) + off), math.sin(float(q[i]) + off)
        ca, sa = math.cos(alpha), math.sin(alpha)
        A = [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d]]
        P, out = frames[-1], np.zeros((4, 4))
        for r in range(3):
            t0, t1, t2 = float(P[r, 0]), float(P[r, 1]), float(P[r, 2])
            for c in range(4):
                out[r, c] = t0 * A[0][c] + t1 * A[1][c] + t2 * A[2][c]
            out[r, 3] += float(P[r, 3])
        out[3, 3] = 1.0
        frames.append(out)
    return np.stack(frames)


@pytest.mark.parametrize("name", ["puma560", "vx300"])
def test_the_chain_is_the_dh_product_bit_for_bit(name):
    """The general chain (Rz(theta) F_i formed from F's rows) gives a DH table's frames bit for
    bit (the docstring of planners.kernels.chain), at random configurations and at the exact
    zeros and limits where signed zeros arise."""
    robot = get_robot(name)
    rng = np.random.default_rng(3)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    q = np.concatenate([rng.uniform(lo, hi, (200, robot.n)), np.zeros((1, robot.n)), [lo], [hi]])
    got = kchain.all_frames(robot.chain, q)
    want = np.stack([_dh_frames_plain(robot, qk) for qk in q])
    assert np.array_equal(got + 0.0, want + 0.0)  # + 0.0: -0 and 0 compare equal bitwise too


@pytest.mark.parametrize("name, weights", [("puma560", None), ("vx300", None), ("vx300", [1, 1, 1, 0, 0, 0])])
def test_ik_error_jacobian_matches_finite_differences(name, weights):
    """The LM's analytic Jacobian of the IK error (every rotation mode) against central
    differences of the compiled error itself: the position rows everywhere; the rotation rows
    are the Jacobian at the solution (exact as the error goes to 0), so near it."""
    robot = get_robot(name)
    rng = np.random.default_rng(1)
    q_t = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (20, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q_t), weights)
    for spread, rows, atol in ((0.3, slice(0, 3), 1e-6), (1e-4, slice(3, 6), 1e-3)):
        _check_jacobian(robot, problem, q_t + rng.normal(0.0, spread, q_t.shape), rows, atol)


def _check_jacobian(robot, problem, q, rows, atol):
    frames = np.empty((robot.n + 1, 4, 4))
    T, E = np.empty((4, 4)), np.empty((4, 4))
    J = np.empty((6, robot.n))
    e = np.empty(6)
    h = 1e-6
    for b in range(len(q)):
        entry(kik.cost)(robot.chain, q, b, problem.target_inv[b], problem.mode,
                        np.sqrt(problem.weights), frames, T, E, e)  # fmt: skip
        entry(kik.error_jacobian)(robot.chain, frames, T, problem.target_inv[b], E, problem.mode, J)
        steps = q[b] + h * np.eye(robot.n)[:, None, :] * np.array([1.0, -1.0])[None, :, None]
        err = problem.errors(steps.reshape(1, -1, robot.n), np.array([b])).reshape(robot.n, 2, 6)
        fd = ((err[:, 0] - err[:, 1]) / (2 * h)).T
        np.testing.assert_allclose(J[rows], fd[rows], atol=atol)


def test_the_slack_pass_equals_the_full_world_query():
    """The fused one-pass slack (the swarm's fitness) equals world().slack on random scenes, and
    with a cutoff it is exact wherever it matters (slack < 0) and never flips a free sign."""
    for name in ("puma560", "vx300"):
        for table in generate_suite(SuiteOptions(robot=name, obstacles=2), 3, seed=9):
            sc = scenario_from_dict(table, source="x")
            cm = CollisionModel.make(sc.robot, sc.obstacles)
            r = sc.robot
            q = np.random.default_rng(2).uniform(r.qlim[:, 0], r.qlim[:, 1], (3000, r.n))
            margins = Margins(0.02, 0.01, 0.01)
            exact = cm.world(q).slack(margins)
            slack, tool = cm.slack_and_tool(q, margins)
            np.testing.assert_allclose(slack, exact, atol=1e-12)
            np.testing.assert_allclose(tool, fkine(r, q)[:, :3, 3], atol=1e-12)
            cut, _ = cm.slack_and_tool(q, margins, cutoff=margins.obstacle)
            hit = exact < 0
            assert hit.any() and (~hit).any()
            np.testing.assert_allclose(cut[hit], exact[hit], atol=1e-12)
            assert np.all(cut[~hit] >= 0)


def test_bounded_violations_stop_only_where_the_penalty_cannot_win():
    """The search's clearance penalty per particle: where it takes every sample, its violations
    are max(-slack, 0) of the full pass bit for bit; where it stops, its lower bound reached
    the bound and the full penalty is no smaller (so no personal best could have moved)."""
    w = (10.0, 1000.0)
    for name in ("puma560", "vx300"):
        for table in generate_suite(SuiteOptions(robot=name, obstacles=2), 3, seed=19):
            sc = scenario_from_dict(table, source="x")
            cm = CollisionModel.make(sc.robot, sc.obstacles)
            r = sc.robot
            rng = np.random.default_rng(4)
            L, N = 60, 41
            q = rng.uniform(r.qlim[:, 0], r.qlim[:, 1], (L, N, r.n))
            margins = Margins(0.02, 0.01, 0.01)
            v_all = np.maximum(-cm.slack(q.reshape(-1, r.n), margins, cutoff=0.02), 0.0)
            v_all = v_all.reshape(L, N)
            base = rng.uniform(0.5, 1.5, L)
            penalty = base + w[0] * v_all.mean(axis=1) + w[1] * v_all.max(axis=1)
            bound = np.where(rng.random(L) < 0.5, np.inf, penalty * rng.uniform(0.5, 1.5, L))
            order = rng.permutation(N)
            v, done, lower, _ = cm.bounded_violations(q, order, base, bound, w, margins, 0.02)
            assert done.any() and (~done).any()
            np.testing.assert_array_equal(v[done], v_all[done])
            assert np.all(done[np.isinf(bound)])
            assert np.all(lower[~done] >= bound[~done]) and np.all(penalty[~done] >= bound[~done])
            assert np.all(lower[~done] <= penalty[~done] * (1 + 1e-12))
            taken = v[~done] > 0
            assert np.all(v_all[~done][taken] == v[~done][taken])  # what it took is exact


def test_bounded_violations_skip_only_samples_their_neighbours_certify():
    """On sampled polylines (the search's particles: neighbouring samples close in joint space),
    skipping samples whose neighbour's slack covers the motion changes no bit of the
    violations, the stops or the bounds against measuring every sample (ceiling 0 never
    skips); and it does skip, more the higher the ceiling."""
    w = (10.0, 1000.0)
    skipped = {}
    for name in ("puma560", "vx300"):
        for table in generate_suite(SuiteOptions(robot=name, obstacles=3), 3, seed=23):
            sc = scenario_from_dict(table, source="x")
            cm = CollisionModel.make(sc.robot, sc.obstacles)
            r = sc.robot
            rng = np.random.default_rng(5)
            L, V, S = 40, 3, 24
            start = rng.uniform(r.qlim[:, 0], r.qlim[:, 1], (L, 1, r.n))
            nodes = np.clip(start + rng.normal(0.0, 0.3, (L, V + 2, r.n)), *r.qlim.T)
            s = np.linspace(0.0, 1.0, S, endpoint=False)
            a, b = nodes[:, :-1], nodes[:, 1:]
            q = (a[:, :, None] + s[None, None, :, None] * (b - a)[:, :, None]).reshape(L, -1, r.n)
            q = np.concatenate([q, nodes[:, -1:]], axis=1)
            N = q.shape[1]
            k = np.arange(N)
            order = np.argsort(np.abs(k % S - S / 2) + (k == N - 1) * S, kind="stable")
            margins = Margins(0.02, 0.01, 0.01)
            base = rng.uniform(0.5, 1.5, L)
            bound = np.where(rng.random(L) < 0.5, np.inf, base + rng.uniform(0.0, 50.0, L))
            every = cm.bounded_violations(q, order, base, bound, w, margins, 0.02, ceiling=0.0)
            assert np.all(every[3][every[1]] == N)  # ceiling 0: nothing certified, all measured
            for ceiling in (0.05, 0.3):
                got = cm.bounded_violations(q, order, base, bound, w, margins, 0.02, ceiling)
                for x, y in zip(got[:3], every[:3], strict=True):
                    np.testing.assert_array_equal(x, y)
                skipped[ceiling] = skipped.get(ceiling, 0) + int((every[3] - got[3]).sum())
    assert 0 < skipped[0.05] < skipped[0.3]


def test_lm_answers_do_not_depend_on_the_batch():
    """Each target's LM stops on its own: solving it alone or among others gives the same bits."""
    robot = get_robot("puma560")
    rng = np.random.default_rng(3)
    q_t = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (6, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q_t), default_weights(robot))
    starts = q_t[:, None] + rng.normal(0, 0.2, (6, 3, robot.n))
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    together, _, its, *_ = problem.refine(np.clip(starts, lo, hi), np.arange(6), 1e-6, 1e-6, 30)
    for b in range(6):
        alone, _, its_b, *_ = problem.refine(
            np.clip(starts[b : b + 1], lo, hi), np.array([b]), 1e-6, 1e-6, 30
        )
        assert np.array_equal(alone[0], together[b]) and its_b[0] == its[b]


@pytest.mark.parametrize("name", ["puma560", "vx300"])
def test_the_lm_abandons_only_stalled_starts(name):
    """The stall rule (LMOptions) on one random start per target, against the same starts
    without it: it changes nothing before it fires; it fires only where the cost is above
    ratio x the cost window iterations before; and what it stops would nearly always have
    failed anyway (measured: 0.5 % of targets solved by another start; here at most 10 % of
    the stopped starts may have converged later)."""
    robot = get_robot(name)
    rng = np.random.default_rng(8)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    N, its = 300, 25
    problem = IKProblem.make(robot, fkine(robot, rng.uniform(lo, hi, (N, robot.n))), np.ones(6))
    starts = rng.uniform(lo, hi, (N, 1, robot.n))
    stall = LMOptions().stall
    q_a, _, n_a, tr_a, last_a, _ = problem.refine(starts, np.arange(N), 1e-6, 1e-6, its)
    q_s, _, n_s, tr_s, last_s, e_s = problem.refine(starts, np.arange(N), 1e-6, 1e-6, its, stall)
    # The errors the LM returns are those of its answers, bit for bit (solve_ik_batch uses them
    # instead of evaluating the answers again).
    assert np.array_equal(e_s, problem.errors(q_s, np.arange(N)))
    converged = last_a < its  # stopped before the budget: only on success without the rule
    stopped = n_s < n_a
    assert stopped.sum() >= 20

    def cost(tr, b, k):
        return np.sum(tr[b, k] ** 2)  # unit weights

    for b in range(N):
        k = last_s[b]
        np.testing.assert_array_equal(tr_s[b, : k + 1], tr_a[b, : k + 1])  # the same path
        if stopped[b]:
            assert k >= stall[0] and cost(tr_s, b, k) > stall[2] * cost(tr_s, b, k - stall[1])
        else:
            assert np.array_equal(q_s[b], q_a[b]) and n_s[b] == n_a[b]
    assert np.mean(converged[stopped]) <= 0.10


def test_ik_batches_in_threads_or_not_give_the_same_bits():
    """A large batch is split into blocks of targets run in threads (planners.kernels.
    map_blocks): the errors and the LM's answers are the same bits as in one block, and a
    target's do not depend on the block it falls in."""
    from planners.ik import PARALLEL_TARGETS

    robot = get_robot("vx300")
    rng = np.random.default_rng(8)
    B, K = 1201, 8  # block boundaries inside the batch, and B K above the threshold
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (B, K, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q[:, 0]), default_weights(robot))
    rows = np.arange(B)
    try:
        kernels.set_threads(3)
        threaded = problem.errors(q, rows)
        lm_threaded = problem.refine(q[:, 1:3] * 0.999, rows, 1e-6, 1e-6, 10)
        kernels.set_threads(1)
        serial = problem.errors(q, rows)
        lm_serial = problem.refine(q[:, 1:3] * 0.999, rows, 1e-6, 1e-6, 10)
    finally:
        kernels.set_threads(None)
    assert B >= PARALLEL_TARGETS
    np.testing.assert_array_equal(threaded, serial)
    for a, b in zip(lm_threaded, lm_serial, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(threaded[:, 0], 0.0, atol=1e-12)  # q[:, 0] are the targets
    np.testing.assert_array_equal(problem.errors(q[:5], np.arange(5)), serial[:5])


def test_quintic_peaks_and_tight_duration_against_dense_sampling():
    """The compiled peaks of a quintic with boundary velocities (a quartic velocity with up to
    three extremes in [0, 1]) are the true maxima: never below a 200,001-sample maximum and
    within 1e-9 of it; and the tight duration is the boundary of feasibility (feasible at T,
    infeasible 1e-9 below it) on random segments."""
    from planners.segments import QuinticSegment

    rng = np.random.default_rng(11)
    vmax, amax = np.full(6, 1.5), np.full(6, 3.0)
    def within(q0, q1, t, v0, v1):
        v, a = QuinticSegment.make(q0, q1, t, v0, v1).peaks()
        return bool(np.all(v <= vmax * (1 + 1e-12)) and np.all(a <= amax * (1 + 1e-12)))

    for _ in range(60):
        q0, q1 = rng.normal(0, 1, 6), rng.normal(0, 1, 6)
        v0, v1 = rng.uniform(-1.5, 1.5, 6), rng.uniform(-1.5, 1.5, 6)
        T = rng.uniform(0.3, 3.0)
        seg = QuinticSegment.make(q0, q1, T, v0, v1)
        pv, pa = seg.peaks()
        _, qd, qdd = seg.evaluate(np.linspace(0.0, T, 200_001))
        sv, sa = np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)
        assert np.all(pv >= sv * (1 - 1e-12)) and np.all(pv <= sv * (1 + 1e-9))
        assert np.all(pa >= sa * (1 - 1e-12)) and np.all(pa <= sa * (1 + 1e-9))
        Tt = kquintic.tight_duration(q0, q1, v0, v1, vmax, amax, 1.0)
        assert within(q0, q1, Tt, v0, v1) and not within(q0, q1, Tt * (1 - 1e-9), v0, v1)


def test_compiled_quintic_evaluation_is_numpy_horner_to_the_bit():
    """planners.quintic.evaluate (compiled, what trajectories sample with) gives the bits of
    polyval's numpy Horner rule for q, qd and qdd: random coefficients over 6 decades, random
    durations and sample times, 1 to 7 joints, a single sample and an empty batch among them."""
    from planners.quintic import evaluate, polyval

    rng = np.random.default_rng(5)
    for trial in range(200):
        n, N = int(rng.integers(1, 8)), [0, 1, int(rng.integers(2, 4000))][min(trial, 2)]
        b = rng.normal(size=(6, n)) * 10.0 ** rng.uniform(-3, 3)
        T = float(10.0 ** rng.uniform(-2, 1))
        tau = np.sort(rng.uniform(0.0, T, N))
        for got, want in zip(evaluate(b, T, tau), polyval(b, T, tau)[:3], strict=True):
            assert got.shape == want.shape == (N, n)
            assert got.tobytes() == want.tobytes()


def _threaded_ik_errors():
    """IK errors of 4,096 configurations, in threads (planners.kernels.map_blocks)."""
    robot = get_robot("vx300")
    rng = np.random.default_rng(3)
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(64, 64, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q[:, 0]))
    return problem.errors(q, np.arange(q.shape[0]))


def _child_runs_a_threaded_batch(queue):
    queue.put(_threaded_ik_errors().tobytes())


def test_a_process_forked_after_planning_runs_kernels_and_no_threading_layer_is_started():
    """A user's multiprocessing Pool (fork, Linux's default) after planning in the parent: the
    child runs the kernels, a threaded batch included, with the parent's bits. armsim starts
    no numba threading layer (the layer a venv fell back to, GNU OpenMP, aborts a forked child:
    "fork() called from a process already using GNU OpenMP"), and its batch threads live only
    for the call."""
    import multiprocessing as mp
    import threading

    from numba.np.ufunc import parallel

    from planners.plan import plan
    from planners.scenario import demo_scenarios, load_scenario

    plan(load_scenario(demo_scenarios()[1]))
    expected = _threaded_ik_errors()
    assert not parallel._is_initialized, "a kernel started numba's threading layer"
    assert threading.active_count() == 1  # the batch's threads are gone
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_child_runs_a_threaded_batch, args=(queue,))
    child.start()
    child_errors = queue.get(timeout=60)  # before join: the pipe holds 200 kB
    child.join(60)
    assert child.exitcode == 0
    assert child_errors == expected.tobytes()


def _dispatchers():
    """Every kernel of every module of planners.kernels, by its full name."""
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(kernels.__path__):
        module = importlib.import_module(f"planners.kernels.{info.name}")
        for name, obj in inspect.getmembers(module):
            if hasattr(obj, "signatures") and hasattr(obj, "py_func"):
                yield f"{module.__name__}.{name}", obj


_COMPILE_ONCE = """
from dataclasses import replace
from planners.plan import plan, pure_pso_study
from planners.scenario import demo_scenarios, load_scenario
from planners.warmup import warm
from sim.evaluate import evaluate
import test_kernels
warm()
warmed = {name: set(d.overloads) for name, d in test_kernels._dispatchers()}
for path in demo_scenarios():
    scenario = load_scenario(path)
    pure_pso_study(evaluate(scenario).result)
    plan(replace(scenario, interpolation="joint", via="continuous", timing="time_optimal"))
for name, d in test_kernels._dispatchers():
    if len(d.signatures) > 1:
        print(name, d.signatures)
later = sorted(name for name, d in test_kernels._dispatchers() if set(d.overloads) - warmed[name])
if later:
    print("compiled or loaded after warm():", later)
"""


def test_every_kernel_compiles_once_and_warm_covers_what_runs_need():
    """In a fresh process, planners.warmup.warm() and then everything a run does (the demos
    planned, searched around their obstacles and simulated, a joint-mode continuous variant
    under time_optimal, the pure-PSO study): no kernel is compiled or loaded after warm() (it
    covers what runs need, so workers that warm first compile everything a run needs, each
    kernel once, and a run starts on loaded kernels), whatever the cache holds, and each
    kernel has one type signature.
    A second signature means a caller passes other array types (read-only, non-contiguous) or
    a literal constant, and the first run compiles that kernel again."""
    import subprocess
    import sys
    from pathlib import Path

    out = subprocess.run(
        [sys.executable, "-c", _COMPILE_ONCE], capture_output=True, text=True, timeout=600,
        cwd=Path(__file__).parent,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout == "", out.stdout[-3000:]


_LOAD_WITHOUT_REFRESH = """
import numba
import numpy as np
from numba.core import base

calls = []
refresh = base.BaseContext.refresh
base.BaseContext.refresh = lambda self: (calls.append(1), refresh(self))[1]
from planners.plan import plan
from planners.scenario import demo_scenarios, load_scenario
import test_kernels

for path in demo_scenarios():
    r = plan(load_scenario(path))
    a, b = r.avoiding, r.shortest
    print(repr(a.total_time), repr(a.ee_path_length), repr(b.total_time))
loaded = sum(sum(d._cache_hits.values()) for _, d in test_kernels._dispatchers())
compiled = sum(sum(d._cache_misses.values()) for _, d in test_kernels._dispatchers())
print("refreshed", len(calls), "loaded", loaded, "compiled", compiled)
import sys
from numba.core import environment, serialize
print("numba's array module imported", "numba.np.arrayobj" in sys.modules)
named = [e for e in list(environment.Environment._memo.values()) if list(e.globals) == ["__name__"]]
print("by name", len(named) > 0, all(serialize.loads(serialize.dumps(e)) is e for e in named))
print("new", numba.njit(lambda n: np.ones(n).sum() * 2.0)(3))
print("refreshed after compiling", len(calls) > 0)
"""


def _fresh_after_warm(script: str):
    """``script`` run in a fresh process once ``warm()`` has cached every kernel (in another
    process), from this folder: its completed process (exit 0 asserted)."""
    import subprocess
    import sys
    from pathlib import Path

    here = Path(__file__).parent
    for code in ("from planners.warmup import warm; warm()", script):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=600, cwd=here)  # fmt: skip
        assert out.returncode == 0, out.stderr[-2000:]
    return out


def test_kernels_load_from_the_cache_without_numba_registries_and_plan_the_same_bits():
    """A fresh process whose kernels are all in the cache (``warm()`` in another process
    first) plans both demos without numba's context refresh (planners.kernels.
    load_without_refresh: 0.21 s of a fresh process), to the bits of this process, whatever
    loaded or compiled them here; and a function compiled after the loads still compiles and
    runs (numba's compiler refreshes the context for itself). The loads import none of numba's
    implementation modules (planners.kernels.libraries._environments_without_imports: 90 ms): their
    environments are rebuilt by name, pickle back to themselves, and serve a function compiled
    later that inlines the same implementations (np.ones)."""
    from planners.plan import plan
    from planners.scenario import demo_scenarios, load_scenario

    out = _fresh_after_warm(_LOAD_WITHOUT_REFRESH)
    lines = out.stdout.splitlines()
    expected = []
    for path in demo_scenarios():
        r = plan(load_scenario(path))
        a, b = r.avoiding, r.shortest
        expected.append(f"{a.total_time!r} {a.ee_path_length!r} {b.total_time!r}")
    assert lines[:2] == expected
    words = lines[2].split()
    assert words[1] == "0" and int(words[3]) > 0 and words[5] == "0", lines[2]
    assert lines[3:] == ["numba's array module imported False", "by name True True", "new 6.0",
                         "refreshed after compiling True"]


_LAZY_BITCODE = """
import llvmlite.binding as ll
import numba
import numpy as np
from numba.core import codegen

from planners.kernels import libraries, quintic
from planners.plan import plan
from planners.scenario import demo_scenarios, load_scenario

states = []
lazy = codegen.CPUCodeLibrary._unserialize.__func__
codegen.CPUCodeLibrary._unserialize = classmethod(
    lambda cls, cg, state: (states.append(state), lazy(cls, cg, state))[1])
for path in demo_scenarios():
    plan(load_scenario(path))
objects = [s for s in states if s[1] == "object"]
same = 0
for name, kind, (obj, bitcode) in objects:
    module = ll.parse_bitcode(bitcode)
    theirs = {g.name for gs in (module.functions, module.global_variables) for g in gs
              if not g.is_declaration}
    same += libraries._elf_defined_symbols(obj) == theirs
print("libraries", len(objects), "names as numba's", same)
b = np.zeros((6, 1))
b[1, 0] = 17.0  # q = 17 t / T
tau, q, qd, qdd = np.ones(1), np.empty((1, 1)), np.empty((1, 1)), np.empty((1, 1))
quintic.evaluate(b, 1.0, tau, q, qd, qdd)  # loaded from the cache: its bitcode not parsed
library = quintic.evaluate.overloads[quintic.evaluate.signatures[0]].library
print("parsed before linking", "_armsim_bitcode" not in library.__dict__)


def doubled(b, tau, q, qd, qdd):
    quintic.evaluate(b, 1.0, tau, q, qd, qdd)
    return 2.0 * q[0, 0]


twice = numba.njit(doubled)  # links the loaded kernel
print("linked", twice(b, tau, q, qd, qdd), "parsed after linking",
      "_armsim_bitcode" not in library.__dict__, "overloads", len(quintic.evaluate.overloads))
"""


def test_cached_kernels_parse_their_bitcode_only_when_linked():
    """A cached kernel loads from its machine code alone (planners.kernels.libraries.
    _parse_bitcode_when_linked: numba parsed every kernel's bitcode, 6 ms each, to list its
    symbols): the names read from the ELF object are numba's own, for every library the demos
    load; and a function compiled later that calls a loaded kernel links against it (its
    bitcode parsed then) and runs."""
    out = _fresh_after_warm(_LAZY_BITCODE)
    lines = out.stdout.splitlines()
    words = lines[0].split()
    assert int(words[1]) >= 10 and words[1] == words[-1], lines[0]
    assert lines[1:] == ["parsed before linking False",
                         "linked 34.0 parsed after linking True overloads 1"]


def test_a_signal_during_a_kernel_load_is_delivered_after_it():
    """A Ctrl-C that comes while a cached kernel loads (here: sent by the load itself) raises
    only once the load has returned, never between llvmlite's calls inside it (a double free
    at exit, planners.kernels.libraries._signals_held); and the signal mask is as it was."""
    import contextlib
    import os
    import signal

    from numba.core.registry import cpu_target

    steps = []

    class Cache:
        @contextlib.contextmanager
        def _guard_against_spurious_io_errors(self):
            yield

        def _load_overload(self, sig, target_context):
            os.kill(os.getpid(), signal.SIGINT)
            for k in range(1000):  # Python bytecodes where the handler would otherwise run
                steps.append(k)
            return "loaded"

    cache = Cache()
    libraries.load_without_refresh(cache)
    before = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    # Python's own Ctrl-C handler, whatever this process was started with: a shell starts a
    # background job with SIGINT ignored, and Python then leaves it ignored.
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            try:
                cache.load_overload(None, cpu_target.target_context)
            finally:
                steps.append("returned")
    finally:
        signal.signal(signal.SIGINT, handler)
    assert steps == list(range(1000)) + ["returned"]
    assert signal.pthread_sigmask(signal.SIG_BLOCK, []) == before


_WARM_AND_COUNT = """
import sys
from planners.warmup import warm
import test_kernels
warm(worker=int(sys.argv[1]), workers=2)
for name, d in test_kernels._dispatchers():
    for sig, n in d._cache_misses.items():
        print(name + str(sig).replace(" ", ""), n)  # per signature: a callee may have two
"""


def test_workers_that_start_together_compile_each_kernel_once(tmp_path):
    """Two processes warming at once on an empty cache (armsim run's two workers on a first
    run): every kernel is compiled by one of them (a cache miss), the other waits on the
    kernel's lock and loads it (a cache hit); and every kernel, callees included, with one
    type signature (a literal constant passed to a callee compiles it once more per value)."""
    import os
    import subprocess
    import sys
    from collections import Counter
    from pathlib import Path

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    procs = [
        subprocess.Popen([sys.executable, "-c", _WARM_AND_COUNT, str(w)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env, cwd=Path(__file__).parent)
        for w in range(2)
    ]  # fmt: skip
    outputs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [err[-2000:] for _, err in outputs]
    misses = Counter()
    for out, _ in outputs:
        for line in out.splitlines():
            name, n = line.split()
            misses[name] += int(n)
    assert misses and max(misses.values()) == 1, {k: v for k, v in misses.items() if v > 1}
    signatures = Counter(name.split("(", 1)[0] for name in misses)
    assert max(signatures.values()) == 1, sorted(k for k, v in signatures.items() if v > 1)
    both = [set(line.split()[0] for line in out.splitlines()) for out, _ in outputs]
    assert both[0] and both[1]  # each compiled some: they shared the work


def test_warm_up_groups_are_dealt_once_each_longest_first_to_the_least_loaded():
    """Every group a run needs goes to exactly one worker (a run without obstacles or lines
    deals only what it needs); no worker's load exceeds Graham's bound for list scheduling
    (total / W + the longest group x (1 - 1 / W)), and the most loaded of two is within the
    shortest group of half the total; one worker takes everything, longest first."""
    from planners.warmup import COMPILE_S, GROUPS, deal

    needs = ("ik", "world", "minima", "timing")
    for groups in (GROUPS, needs, (*needs, "line", "optimal"), (*needs, "optimal")):
        for workers in (1, 2, 3, 8):
            own = deal(groups, workers)
            dealt = [g for w in own for g in w]
            assert sorted(dealt) == sorted(groups) and len(own) == workers
            cost = [COMPILE_S[g] for g in groups]
            loads = [sum(COMPILE_S[g] for g in w) for w in own]
            assert max(loads) <= sum(cost) / workers + max(cost) * (1 - 1 / workers) + 1e-9
            if workers == 2:
                assert max(loads) <= sum(cost) / 2 + min(cost) + 1e-9
    assert deal(GROUPS, 1) == [sorted(GROUPS, key=lambda g: -COMPILE_S[g])]
    # a group from outside the package (the renderer's) is dealt by its own seconds
    seconds = {**COMPILE_S, "render": 30.0}
    assert deal((*needs, "render"), 2, seconds) == [["render"], sorted(needs, key=lambda g: -COMPILE_S[g])]


def test_warm_runs_each_group_once_its_own_first_extra_groups_included():
    from planners.warmup import warm

    calls = []
    extra = {name: (s, lambda name=name: calls.append(name)) for name, s in (("a", 1.0), ("b", 2.0), ("c", 3.0))}
    warm(("a", "b", "c"), worker=1, workers=2, extra=extra)
    assert calls == ["b", "a", "c"]  # worker 1 of 2 was dealt b and a (c went to worker 0)


def test_numpy_sum_is_numpys_own_row_sum_to_the_bit():
    """The polyline kernel sums as np.add.reduce sums a contiguous row (NumPy 2's pairwise
    sum), through its 8-way block and its split above PAIRWISE_BLOCK values; a sequential sum
    differs from it on most rows this long."""
    from planners.kernels import polyline as kpolyline

    rng = np.random.default_rng(8)
    sequential_differs = 0
    for m in [1, 2, 7, 8, 9, 15, 16, 17, 63, 64, 65, 127, 128, 129, 130, 255, 256, 257, 600, 1500]:
        for _ in range(20):
            a = rng.uniform(0.0, 1.0, m) * 10.0 ** rng.uniform(-3, 3, m)
            assert entry(kpolyline.numpy_sum)(a, m) == np.add.reduce(a), m
            sequential_differs += sum(a.tolist()) != np.add.reduce(a)
    assert sequential_differs > 100


def test_compiled_polyline_fitness_is_numpys_composition_bit_for_bit():
    """planners.search.pso.polyline_fitness (one kernel a swarm step) gives the bits of the
    NumPy composition it replaced (tool_positions twice, NumPy's norms and sums,
    bounded_violations) on random particles in unseen clutter, shelf and wall scenes, with no
    bound, bounds around the fitness (every early exit taken) and 1, 2 and 3 via points."""
    from planners.plan import validity_of
    from planners.search.base import SEARCH_MARGIN
    from planners.search.pso import polyline_fitness, polyline_fitness_numpy

    exits = set()
    for family, name in (("clutter", "puma560"), ("shelf", "vx300"), ("wall", "puma560")):
        for table in generate_suite(SuiteOptions(robot=name, family=family), 2, seed=99):
            sc = scenario_from_dict(table, source=table["name"])
            coarse = validity_of(sc).coarse(20).widened(SEARCH_MARGIN)
            robot, rng = sc.robot, np.random.default_rng(1)
            lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
            for V, S in ((1, 16), (2, 24), (3, 64)):
                q_a, q_b = rng.uniform(lo, hi, (2, robot.n))
                ours = polyline_fitness(robot, coarse, q_a, q_b, V, S)
                numpy = polyline_fitness_numpy(robot, coarse, q_a, q_b, V, S)
                X = rng.uniform(np.tile(lo, V), np.tile(hi, V), (16, V * robot.n))
                free = numpy(X, np.full(16, np.inf))
                for bound in (np.full(16, np.inf), free * rng.uniform(0.5, 1.5, 16)):
                    got, want = ours(X, bound.copy()), numpy(X, bound.copy())
                    assert np.array_equal(got, want), (table["name"], V, S)
                    exits.update(np.sign(got - free).tolist())  # early exits give less
    assert exits == {-1.0, 0.0}


def test_a_kernel_that_calls_itself_compiles_under_the_compile_lock(tmp_path):
    """A kernel whose recursive call has other argument types (the first call an int, the
    recursive ones a float) compiles its second signature while the lock of its first compile
    is held. Within one process the lock is taken once (planners.kernels.compiling._held); before, the
    second flock on the same file waited on the first forever (as planners.kernels.polyline's
    pairwise sum did, when a literal 1 started its recursion). Compiled from an empty cache in
    a process of its own, so that a hang fails on the timeout instead of stopping the suite."""
    import os
    import subprocess
    import sys

    (tmp_path / "countdown.py").write_text(
        "from planners.kernels import kernel\n\n\n@kernel\ndef count_down(x, n):\n"
        "    if n <= 0:\n        return x + 0.5\n    return count_down(x * 1.0, n - 1)\n"
    )
    script = "from countdown import count_down; print(count_down(3, 4))"
    root = Path(__file__).parents[1]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), str(root)]))  # fmt: skip
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, env=env, cwd=root)  # fmt: skip
    assert out.returncode == 0 and out.stdout.strip() == "3.5", out.stderr[-2000:]


def _references_outside_kernels(path, modules: dict) -> set[tuple[str, str]]:
    """(kernel module, name) of every kernel that Python code in ``path`` refers to, outside
    the bodies of kernels: ``kworld.scratch`` (a module imported under any name), a name
    imported from a kernel module, or, in a kernel module, one of its own kernels."""
    import ast

    tree = ast.parse(path.read_text())
    own = path.stem if path.resolve().parent == Path(kernels.__file__).parent else None
    aliases, names = {}, {}
    if own is not None:
        names = {n: (own, n) for n in modules.get(own, ())}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == "planners.kernels":
            aliases |= {a.asname or a.name: a.name for a in node.names if a.name in modules}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("planners.kernels."):
            m = node.module.rsplit(".", 1)[1]
            names |= {a.asname or a.name: (m, a.name) for a in node.names if a.name in modules.get(m, ())}
    inside = set()
    for node in tree.body:
        decorators = getattr(node, "decorator_list", [])
        if any("kernel" in ast.unparse(d) for d in decorators):
            inside |= {id(n) for n in ast.walk(node)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in inside:
            continue
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases:
            m = aliases[node.value.id]
            if node.attr in modules[m]:
                found.add((m, node.attr))
        elif isinstance(node, ast.Name) and node.id in names and isinstance(node.ctx, ast.Load):
            found.add(names[node.id])
    return found


def test_kernels_without_a_python_entry_are_called_only_by_kernels():
    """A kernel compiled for other kernels only (``kernel(entry=False)``: no Python entry to
    compile) raises TypeError when Python calls it, where numba would call the missing entry
    and crash the process; a compiled caller still calls it (tests/kernel_entry.py); no code
    of the package, the application or the benchmarks refers to one outside a kernel's body;
    and no kernel builds numba's C-ABI wrapper."""
    from planners.kernels import world as kworld

    every = dict(_dispatchers())
    only = {name: d for name, d in every.items() if isinstance(d, compiling._KernelsOnly)}
    assert len(only) >= 40, sorted(only)
    assert all(d.targetoptions.get("no_cpython_wrapper") for d in only.values())
    # and no kernel builds numba's C-ABI wrapper for first-class function values
    assert all(d.targetoptions.get("no_cfunc_wrapper") for d in every.values())
    assert not isinstance(kworld.query, compiling._KernelsOnly)  # what planning calls stays
    with pytest.raises(TypeError, match="planners.kernels.world.scratch is compiled to be called by other"):
        kworld.scratch(kworld.World(*[np.zeros(0)] * len(kworld.World._fields)), 3)
    modules = {}
    for name, _ in _dispatchers():
        module, kernel_name = name.rsplit(".", 1)
        modules.setdefault(module.rsplit(".", 1)[1], set()).add(kernel_name)
    root = Path(kernels.__file__).parents[2]
    called = set()
    for path in [*root.glob("planners/**/*.py"), *root.glob("sim/**/*.py"), *root.glob("bench/*.py")]:
        called |= _references_outside_kernels(path, modules)
    wrong = sorted(f"planners.kernels.{m}.{n}" for m, n in called if f"planners.kernels.{m}.{n}" in only)
    assert wrong == []
    assert ("world", "query") in called and ("ik", "_lm_refine") in called  # the scan sees calls


_LINKED_ONLY = """
import ctypes
import sys

from kernel_entry import entry
from numba.core.registry import cpu_target

import test_kernels
from planners.kernels import distance, quintic
from planners.warmup import warm

args = (0.3, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # the point 0.5 from the segment
print("through a caller", entry(distance.point_segment)(*args))
engine = cpu_target.target_context.codegen()._engine
(result,) = distance.point_segment.overloads.values()
library, name = result.library, result.fndesc.mangled_name
print("linked only", library.__dict__["_armsim_linked_only"], engine.is_symbol_defined(name),
      "loaded", sum(distance.point_segment._cache_hits.values()))
if sys.argv[1] == "address":  # asked for an address, it is built: numba's native ABI
    native = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_double),
                              ctypes.c_void_p, *[ctypes.c_double] * 9)
    out = ctypes.c_double()
    status = native(library.get_pointer_to_function(name))(ctypes.byref(out), None, *args)
    print("built", status, out.value, library.__dict__["_armsim_linked_only"],
          engine.is_symbol_defined(name))
if sys.argv[1] == "warm":  # every callee only linked, every kernel Python calls built
    warm()
    jit = {}
    for full, d in test_kernels._dispatchers():
        for r in d.overloads.values():
            jit[full] = not r.library.__dict__.get("_armsim_linked_only", False)
    only = sorted(n for n, d in test_kernels._dispatchers() if "no_cpython_wrapper" in d.targetoptions)
    print("callees built", [n for n in only if jit.get(n)], "of", len(only),
          "entries linked only", [n for n, built in jit.items() if not built and n not in only])
    print("top level", jit["planners.kernels.quintic.evaluate"], len(jit))
"""


def test_callees_are_linked_into_their_callers_and_their_own_machine_code_is_never_built(tmp_path):
    """A library only ever linked into other code (a ``kernel(entry=False)`` callee; numba's own
    overloads) is finalised without going to the JIT, and cached as bitcode
    (planners.kernels.libraries._linked_only_code: 164 libraries' machine code built for 33
    used): a compiled caller gets the right answer; asked for an address, the library builds
    its machine code then, which runs; a fresh process loads it from the cache linked only; and
    after warm() on an empty cache no callee's machine code is built, while every kernel that
    Python calls has its own."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}

    def run(mode):
        out = subprocess.run([sys.executable, "-c", _LINKED_ONLY, mode], capture_output=True,
                             text=True, timeout=600, env=env, cwd=Path(__file__).parent)  # fmt: skip
        assert out.returncode == 0, out.stderr[-2000:]
        return out.stdout.splitlines()

    assert run("address") == ["through a caller 0.5", "linked only True False loaded 0",
                              "built 0 0.5 False True"]  # fmt: skip
    assert run("load")[1] == "linked only True False loaded 1"  # from the cache, as bitcode
    lines = run("warm")
    assert lines[2].startswith("callees built [] of ") and lines[2].endswith("entries linked only []")
    assert int(lines[2].split(" of ")[1].split()[0]) >= 40
    assert lines[3].startswith("top level True")
