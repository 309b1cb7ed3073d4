"""The compiled kernels against independent computations: scipy's rotation log, finite
differences of the IK error, and the numpy-level collision queries built on other kernels."""

import importlib.metadata

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planners import kernels
from planners.collision import CollisionModel, Margins
from planners.generate import SuiteOptions, generate_suite
from planners.ik import IKProblem, LMOptions, default_weights
from planners.kinematics import fkine
from planners.robots import get_robot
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


@pytest.mark.parametrize("name", ["puma560", "vx300"])
def test_the_chain_is_the_dh_product_bit_for_bit(name):
    """_chain keeps each link transform in registers; it must give the bits of
    _affine_product(frame, dh_matrix(...)) step by step (its docstring's claim), at random
    configurations and at the exact zeros and limits where signed zeros arise."""
    robot = get_robot(name)
    rng = np.random.default_rng(3)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    q = np.concatenate([rng.uniform(lo, hi, (200, robot.n)), np.zeros((1, robot.n)), [lo], [hi]])
    ca, sa = np.cos(robot.alpha), np.sin(robot.alpha)
    got = kernels.dh_frames(q, robot.offset, robot.a, robot.alpha, robot.d, robot.base)
    A, want = np.empty((4, 4)), np.empty_like(got)
    for k in range(len(q)):
        want[k, 0] = robot.base
        for i in range(robot.n):
            kernels.dh_matrix(q[k, i] + robot.offset[i], robot.a[i], ca[i], sa[i], robot.d[i], A)
            kernels._affine_product(want[k, i], A, want[k, i + 1])
    assert np.array_equal(got.view(np.int64), want.view(np.int64))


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
        kernels._residual(
            q[b], problem.target_inv[b], robot.offset, robot.a, np.cos(robot.alpha),
            np.sin(robot.alpha), robot.d, robot.base,
            robot.tool, problem.mode, np.sqrt(problem.weights), frames, T, E, e, J,
        )  # fmt: skip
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
            v, done, lower = cm.bounded_violations(q, order, base, bound, w, margins, 0.02)
            assert done.any() and (~done).any()
            np.testing.assert_array_equal(v[done], v_all[done])
            assert np.all(done[np.isinf(bound)])
            assert np.all(lower[~done] >= bound[~done]) and np.all(penalty[~done] >= bound[~done])
            assert np.all(lower[~done] <= penalty[~done] * (1 + 1e-12))
            taken = v[~done] > 0
            assert np.all(v_all[~done][taken] == v[~done][taken])  # what it took is exact


def test_lm_answers_do_not_depend_on_the_batch():
    """Each target's LM stops on its own: solving it alone or among others gives the same bits."""
    robot = get_robot("puma560")
    rng = np.random.default_rng(3)
    q_t = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (6, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q_t), default_weights(robot))
    starts = q_t[:, None] + rng.normal(0, 0.2, (6, 3, robot.n))
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    together, _, its, *_ = problem.refine(np.clip(starts, lo, hi), np.arange(6), lo, hi, 1e-6, 1e-6, 30)
    for b in range(6):
        alone, _, its_b, *_ = problem.refine(
            np.clip(starts[b : b + 1], lo, hi), np.array([b]), lo, hi, 1e-6, 1e-6, 30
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
    q_a, _, n_a, tr_a, last_a, _ = problem.refine(starts, np.arange(N), lo, hi, 1e-6, 1e-6, its)
    q_s, _, n_s, tr_s, last_s, e_s = problem.refine(
        starts, np.arange(N), lo, hi, 1e-6, 1e-6, its, stall
    )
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


def test_ik_errors_threaded_or_not_give_the_same_bits():
    """A swarm's batch runs threaded above PARALLEL_CONFIGURATIONS: the same bits as serially,
    and a target's errors do not depend on the block it falls in."""
    robot = get_robot("vx300")
    rng = np.random.default_rng(8)
    B, K = 301, 8  # a block boundary inside the batch, and B K above the threshold
    assert B * K >= kernels.PARALLEL_CONFIGURATIONS
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (B, K, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q[:, 0]), default_weights(robot))
    args = problem._args(np.arange(B))
    threaded = kernels.ik_errors(q, *args)
    serial = kernels._ik_errors_serial(q, *args)
    np.testing.assert_array_equal(threaded, serial)
    np.testing.assert_allclose(threaded[:, 0], 0.0, atol=1e-12)  # q[:, 0] are the targets
    few = kernels.ik_errors(q[:5], *problem._args(np.arange(5)))
    np.testing.assert_array_equal(few, serial[:5])


def test_quintic_peaks_and_tight_duration_against_dense_sampling():
    """The compiled peaks of a quintic with boundary velocities (a quartic velocity with up to
    three extremes in [0, 1]) are the true maxima: never below a 200,001-sample maximum and
    within 1e-9 of it; and the tight duration is the boundary of feasibility (feasible at T,
    infeasible 1e-9 below it) on random segments."""
    from planners.trajectory import QuinticSegment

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
        Tt = kernels.tight_duration(q0, q1, v0, v1, vmax, amax, 1.0)
        assert within(q0, q1, Tt, v0, v1) and not within(q0, q1, Tt * (1 - 1e-9), v0, v1)


def _installed(distribution: str) -> bool:
    try:
        importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


def _threaded_ik_errors():
    """IK errors of 4,096 configurations (above PARALLEL_CONFIGURATIONS: the threaded kernel)."""
    robot = get_robot("vx300")
    rng = np.random.default_rng(3)
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(64, 64, robot.n))
    problem = IKProblem.make(robot, fkine(robot, q[:, 0]))
    assert q.shape[0] * q.shape[1] >= kernels.PARALLEL_CONFIGURATIONS
    return problem.errors(q, np.arange(q.shape[0]))


def _child_runs_a_parallel_kernel(queue):
    import numba

    errors = _threaded_ik_errors()
    queue.put((numba.threading_layer(), errors.tobytes()))


def test_a_process_forked_after_a_parallel_kernel_runs_one_in_the_chosen_layer():
    """A user's multiprocessing Pool (fork, Linux's default) after planning in the parent: the
    child runs a threaded kernel in the layer armsim chose (TBB, loaded by its path, since a
    virtual environment hides it from the loader; numba's own workqueue where TBB is missing),
    never GNU OpenMP, which aborts a forked child ("fork() called from a process already using
    GNU OpenMP")."""
    import multiprocessing as mp
    import platform

    import numba

    expected = _threaded_ik_errors()
    layer = numba.threading_layer()
    if platform.machine() in ("x86_64", "AMD64") and _installed("tbb"):
        assert kernels.TBB_LOADED, "the tbb wheel is installed but libtbb.so.12 did not load"
    assert layer == ("tbb" if kernels.TBB_LOADED else "workqueue")
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_child_runs_a_parallel_kernel, args=(queue,))
    child.start()
    child_layer, child_errors = queue.get(timeout=60)  # before join: the pipe holds 200 kB
    child.join(60)
    assert child.exitcode == 0
    assert child_layer == layer
    assert child_errors == expected.tobytes()
