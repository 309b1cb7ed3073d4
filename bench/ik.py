"""PSO inverse kinematics: 1,000 reachable targets per arm (fkine of uniform random q within
limits, seed 0): PSO+LM single and batched; pure PSO (Algorithm I as written and the
ring-constriction variant) position-only at 50 x 100 and full pose at 100 x 500; pyswarms'
GlobalBestPSO and LocalBestPSO on the identical objective; the Robotics Toolbox's ``ikine_LM``.

Run: ``python bench/ik.py`` (``--quick`` for 200 targets). Success is always judged by our
``fkine`` of the returned q, at the stated tolerances.
"""

import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _util import header  # noqa: E402

from planners import fkine, get_robot  # noqa: E402
from planners.ik import POSITION_ONLY, IKOptions, IKProblem, solve_ik, solve_ik_batch  # noqa: E402
from planners.kinematics import orientation_error, position_error  # noqa: E402
from planners.pso import ALGORITHM_I, RING_CONSTRICTION  # noqa: E402
from planners.validity import range_violation  # noqa: E402

N = 200 if "--quick" in sys.argv else 1000
N_SLOW = 50  # targets for the slow comparisons (pyswarms)
W = np.ones(6)
ROT_W = 0.01  # (0.1 m/rad)^2: 1 rad of rotation error weighs as 10 cm, as 0.01 rad to 1 mm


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

    # 2. Batch: all targets in one vectorised call (after an untimed batch of 200: blocks of a
    #    large batch run in threads, planners.kernels.map_blocks), the median of 5 calls (the
    #    same seed, the same answers): one call moved by 10-30 % on this VM from run to run.
    solve_ik_batch(robot, T[:200], weights=W, seed=0)
    t_batch = []
    for _ in range(5):
        t0 = time.perf_counter()
        batch = solve_ik_batch(robot, T, weights=W, seed=0)
        t_batch.append(time.perf_counter() - t0)
    tb = float(np.median(t_batch))
    pe_b, oe_b = errors(robot, np.stack([r.q for r in batch]), T)
    print(
        f"PSO+LM, batch     success {rate(pe_b, oe_b, 1e-6, 1e-6):6.2f} %   amortised {1e3 * tb / N:6.3f} ms/target "
        f"(median of 5 calls, {1e3 * min(t_batch) / N:.3f}-{1e3 * max(t_batch) / N:.3f}; "
        f"{med / (tb / N):.1f}x faster than single)"
    )

    # 3. Pure PSO (no refinement), batched: Algorithm I as written against RING_CONSTRICTION.
    #    Position only at 50 x 100 (the paper's Table 1), and the full pose at 100 x 500, the
    #    latter also with the rotation gains scaled to the success criteria (ROT_W).
    cases = [
        ("position", POSITION_ONLY, (50, 100), 1e-3, np.inf),
        ("full pose", W, (100, 500), 1e-3, 1e-2),
        ("full pose, rot x0.01", np.r_[1.0, 1, 1, ROT_W, ROT_W, ROT_W], (100, 500), 1e-3, 1e-2),
    ]
    for label, weights, (P_, I_), tp_, to_ in cases:
        for vname, variant in (("Algorithm I", ALGORITHM_I), ("ring-constriction", RING_CONSTRICTION)):
            opts = IKOptions(pso=replace(variant, particles=P_, max_iterations=I_), refine=False)
            t0 = time.perf_counter()
            pure = solve_ik_batch(robot, T, weights=weights, seed=0, options=opts)
            tp = time.perf_counter() - t0
            pe_p, oe_p = errors(robot, np.stack([r.q for r in pure]), T)
            if not np.isfinite(to_):
                oe_p = np.zeros_like(oe_p)
            hist = np.stack([r.history["position_error"] for r in pure])
            print(
                f"pure PSO {label:21s} {P_:3d}x{I_:<3d} {vname:17s} within 1 mm{'' if not np.isfinite(to_) else '/0.01 rad'}: "
                f"{rate(pe_p, oe_p, tp_, to_):6.2f} %   median pos err {np.median(pe_p):.1e} m   "
                f"median error at it 0/25/50/100: " + "/".join(f"{np.median(hist[:, i]):.0e}" for i in (0, 25, 50, 100))
                + f"   {1e3 * tp / N:5.2f} ms/target"
            )

    # 4. pyswarms' GlobalBestPSO and LocalBestPSO on the identical objective (IKProblem's
    #    compiled fitness), same particles and iterations, a subset of the targets.
    try:
        import pyswarms as ps

        for label, weights, (P_, I_), tp_, to_ in cases[::2]:
            problem = IKProblem.make(robot, T[:N_SLOW], weights)
            for cls, extra in ((ps.single.GlobalBestPSO, {}), (ps.single.LocalBestPSO, {"k": 7, "p": 2})):
                t_ps, q_ps = [], []
                for k in range(N_SLOW):

                    def f(X, k=k, problem=problem):
                        return problem.fitness(X[None], np.array([k]))[0]

                    opt = cls(
                        n_particles=P_,
                        dimensions=robot.n,
                        options={"c1": 2.0, "c2": 2.0, "w": 0.65, **extra},
                        bounds=(robot.qlim[:, 0], robot.qlim[:, 1]),
                    )
                    t0 = time.perf_counter()
                    _, pos = opt.optimize(f, iters=I_, verbose=False)
                    t_ps.append(time.perf_counter() - t0)
                    q_ps.append(pos)
                pe_s, oe_s = errors(robot, np.array(q_ps), T[:N_SLOW])
                if not np.isfinite(to_):
                    oe_s = np.zeros_like(oe_s)
                print(
                    f"pyswarms {cls.__name__:14s} {label:21s} {P_:3d}x{I_:<3d} ({N_SLOW} targets): "
                    f"{rate(pe_s, oe_s, tp_, to_):6.2f} %   median {1e3 * np.median(t_ps):6.1f} ms/target"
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
        within = range_violation(np.array(q_rt), robot.qlim) <= 1e-9
        print(
            f"rtb ikine_LM      success {rate(pe_r, oe_r, 1e-6, 1e-6):6.2f} % at 1e-6 (its own flag: {100 * np.mean(ok_rt):.1f} %, "
            f"within limits {100 * within.mean():.1f} %, its successes' worst error {pe_r[np.array(ok_rt)].max():.1e} m)   "
            f"median {1e3 * np.median(t_rt):6.2f} ms -> ours/rtb {med / np.median(t_rt):.2f}x"
        )
    except ImportError:
        print("roboticstoolbox not installed (pip install -e '.[bench]'): skipped")
    print()
