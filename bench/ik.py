"""PSO inverse kinematics: 1,000 reachable full-pose targets per arm (fkine of uniform random q
within limits, seed 0), side by side with pyswarms (global-best PSO on the identical objective,
same particles and iterations) and the Robotics Toolbox's ``ikine_LM``.

Run: ``python bench/ik.py`` (``--quick`` for 200 targets). Success is always judged by our
``fkine`` of the returned q, at the stated tolerances.
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _util import header  # noqa: E402

from planners import fkine, get_robot  # noqa: E402
from planners.ik import IKOptions, _Problem, _rotation_mode, solve_ik, solve_ik_batch  # noqa: E402
from planners.kinematics import orientation_error, position_error  # noqa: E402
from planners.transforms import invert_transform  # noqa: E402

N = 200 if "--quick" in sys.argv else 1000
N_SLOW = 50  # targets for the slow comparisons (pyswarms)
W = np.ones(6)
PAPER = dict(particles=50, max_iterations=500)  # within the paper's ranges


def errors(robot, q, T):
    Tq = fkine(robot, q)
    return position_error(Tq, T), orientation_error(Tq, T)


def rate(pe, oe, tp, to):
    return 100.0 * np.mean((pe <= tp) & (oe <= to))


header(f"IK: {N} full-pose targets per arm")
for name in ("puma560", "vx300"):
    robot = get_robot(name)
    rng = np.random.default_rng(0)
    q_true = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(N, robot.n))
    T = fkine(robot, q_true)
    print(f"## {name} ({robot.n}-DOF)")

    # 1. PSO + refinement, one target per call.
    times, qs = [], []
    for k in range(N):
        t0 = time.perf_counter()
        res = solve_ik(robot, T[k], weights=W, seed=k)
        times.append(time.perf_counter() - t0)
        qs.append(res.q)
    pe, oe = errors(robot, np.array(qs), T)
    med = np.median(times)
    print(
        f"PSO+LM, single    success {rate(pe, oe, 1e-6, 1e-6):6.2f} % at 1e-6 m/1e-6 rad   "
        f"median {1e3 * med:6.2f} ms  p90 {1e3 * np.percentile(times, 90):6.2f} ms  "
        f"max err {pe.max():.1e} m"
    )

    # 2. Batch: all targets in one vectorised call.
    t0 = time.perf_counter()
    batch = solve_ik_batch(robot, T, weights=W, seed=0)
    tb = time.perf_counter() - t0
    pe_b, oe_b = errors(robot, np.stack([r.q for r in batch]), T)
    print(
        f"PSO+LM, batch     success {rate(pe_b, oe_b, 1e-6, 1e-6):6.2f} %   amortised {1e3 * tb / N:6.3f} ms/target "
        f"({med / (tb / N):.1f}x faster than single)"
    )

    # 3. Pure PSO (the paper's method alone), batched, paper parameters.
    opts = IKOptions(refine=False, stall_iterations=None, **PAPER)
    t0 = time.perf_counter()
    pure = solve_ik_batch(robot, T, weights=W, seed=0, options=opts)
    tp = time.perf_counter() - t0
    pe_p, oe_p = errors(robot, np.stack([r.q for r in pure]), T)
    hist = np.stack([r.history["position_error"] for r in pure])
    reach_mm = np.argmax(hist <= 1e-3, axis=1).astype(float)
    reach_mm[~(hist <= 1e-3).any(axis=1)] = np.nan
    print(
        f"pure PSO {PAPER['particles']}x{PAPER['max_iterations']}  success {rate(pe_p, oe_p, 1e-3, 1e-2):6.2f} % at 1 mm/0.01 rad, "
        f"{rate(pe_p, oe_p, 1e-6, 1e-6):5.2f} % at 1e-6   median pos err {np.median(pe_p):.1e} m   "
        f"iterations to 1 mm: median {np.nanmedian(reach_mm):.0f}   {1e3 * tp / N:6.2f} ms/target (batched)"
    )
    curve = np.median(hist, axis=0)
    print(
        "  median position error [m] of the global best at iteration "
        + ", ".join(f"{i}: {curve[i]:.1e}" for i in (0, 10, 50, 100, 200, 500) if i < len(curve))
    )
    pos_only = solve_ik_batch(robot, T, weights=[1, 1, 1, 0, 0, 0], seed=0, options=opts)
    hist_p = np.stack([r.history["position_error"] for r in pos_only])
    ok_p = hist_p[:, -1] <= 1e-3
    print(
        f"  position-only pure PSO (the paper's Table 1 curve): {100 * ok_p.mean():.1f} % within 1 mm; median error at "
        + ", ".join(f"{i}: {np.median(hist_p[:, i]):.1e}" for i in (0, 50, 100, 200, 500))
    )

    # 4. pyswarms on the identical objective (same particles and iterations), a subset.
    try:
        import pyswarms as ps

        problem = _Problem(robot, invert_transform(T[:N_SLOW]), W, _rotation_mode(W), True)
        t_ps, q_ps = [], []
        t_ours = []
        for k in range(N_SLOW):

            def f(X, k=k, problem=problem):
                return problem.fitness_of(problem.tool(X[None], np.array([k]))[0])[0]

            opt = ps.single.GlobalBestPSO(
                n_particles=PAPER["particles"],
                dimensions=robot.n,
                options={"c1": 2.0, "c2": 2.0, "w": 0.65},
                bounds=(robot.qlim[:, 0], robot.qlim[:, 1]),
            )
            t0 = time.perf_counter()
            _, pos = opt.optimize(f, iters=PAPER["max_iterations"], verbose=False)
            t_ps.append(time.perf_counter() - t0)
            q_ps.append(pos)
            t0 = time.perf_counter()
            solve_ik(robot, T[k], weights=W, seed=k, options=opts)
            t_ours.append(time.perf_counter() - t0)
        pe_s, oe_s = errors(robot, np.array(q_ps), T[:N_SLOW])
        print(
            f"pyswarms {PAPER['particles']}x{PAPER['max_iterations']}  success {rate(pe_s, oe_s, 1e-3, 1e-2):6.2f} % at 1 mm/0.01 rad "
            f"({N_SLOW} targets)   median {1e3 * np.median(t_ps):7.1f} ms/target; our pure PSO single "
            f"{1e3 * np.median(t_ours):7.1f} ms -> ratio {np.median(t_ps) / np.median(t_ours):.2f}x"
        )
    except ImportError:
        print("pyswarms not installed (pip install -e '.[bench]'): skipped")

    # 5. Robotics Toolbox ikine_LM (default random restarts), same targets.
    try:
        import roboticstoolbox as rtb

        links = [
            rtb.RevoluteDH(a=a, alpha=al, d=d, offset=off, qlim=lim)
            for (a, al, d, off), lim in zip(robot.dh, robot.qlim, strict=True)
        ]
        arm = rtb.DHRobot(links, name=name)
        t_rt, q_rt, ok_rt = [], [], []
        for k in range(N):
            t0 = time.perf_counter()
            sol = arm.ikine_LM(T[k], seed=k)
            t_rt.append(time.perf_counter() - t0)
            q_rt.append(sol.q)
            ok_rt.append(sol.success)
        pe_r, oe_r = errors(robot, np.array(q_rt), T)
        within = robot.within_limits(np.array(q_rt), tol=1e-9)
        print(
            f"rtb ikine_LM      success {rate(pe_r, oe_r, 1e-6, 1e-6):6.2f} % at 1e-6 (its own flag: {100 * np.mean(ok_rt):.1f} %, "
            f"within limits {100 * within.mean():.1f} %, its successes' worst error {pe_r[np.array(ok_rt)].max():.1e} m)   "
            f"median {1e3 * np.median(t_rt):6.2f} ms -> ours/rtb {med / np.median(t_rt):.2f}x"
        )
    except ImportError:
        print("roboticstoolbox not installed (pip install -e '.[bench]'): skipped")
    print()
