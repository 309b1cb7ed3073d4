import time

import numpy as np
import pytest

from planners import IKError, fkine, get_robot
from planners.ik import default_weights, solve_ik, solve_ik_batch
from planners.kinematics import orientation_error, position_error
from planners.transforms import pose

ROBOTS = [get_robot("puma560"), get_robot("vx300")]


def _targets(robot, m, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(m, robot.n))
    return q, fkine(robot, q)



def _in_range(robot, q) -> bool:
    """q (n,) inside the joint range, compared directly (no tolerance)."""
    return bool(np.all((q >= robot.qlim[:, 0]) & (q <= robot.qlim[:, 1])))

@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_round_trip_full_pose(robot):
    _, T = _targets(robot, 40, seed=5)
    for k in range(40):
        res = solve_ik(robot, T[k], weights=np.ones(6), seed=k)
        assert res.success, (k, res.position_error, res.orientation_error)
        T_q = fkine(robot, res.q)  # checked by forward kinematics, not by the solver's cost
        assert position_error(T_q, T[k]) <= 1e-6
        assert orientation_error(T_q, T[k]) <= 1e-6
        assert _in_range(robot, res.q)


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_batch_mode(robot):
    _, T = _targets(robot, 60, seed=9)
    results = solve_ik_batch(robot, T, weights=np.ones(6), seed=0)
    assert len(results) == 60
    assert all(r.success for r in results)
    q = np.stack([r.q for r in results])
    np.testing.assert_array_less(position_error(fkine(robot, q), T), 1e-6)


def test_determinism():
    robot = ROBOTS[0]
    _, T = _targets(robot, 3, seed=2)
    for k in range(3):
        a = solve_ik(robot, T[k], seed=11)
        b = solve_ik(robot, T[k], seed=11)
        assert np.array_equal(a.q, b.q)
        assert np.array_equal(a.history["fitness"], b.history["fitness"])


def test_warm_start_fewer_iterations_same_branch():
    robot = ROBOTS[0]
    q_true, T = _targets(robot, 10, seed=4)
    cold_its, warm_its = [], []
    for k in range(10):
        cold = solve_ik(robot, T[k], seed=100 + k)
        warm = solve_ik(robot, T[k], q0=q_true[k] + 0.02, seed=100 + k)
        assert warm.success
        # Close to q0: the same branch as the configuration the target came from.
        np.testing.assert_allclose(warm.q, q_true[k], atol=1e-5)
        assert warm.refine_iterations <= max(cold.refine_iterations, 8)
        cold_its.append(cold.refine_iterations)
        warm_its.append(warm.refine_iterations)
    assert np.sum(warm_its) < np.sum(cold_its)


def test_q0_wins_among_equal_solutions():
    robot = ROBOTS[0]
    q_a = np.array([0.3, 0.8, -2.5, 0.4, 0.6, 0.2])
    T = fkine(robot, q_a)
    res = solve_ik(robot, T, q0=q_a, seed=0)
    np.testing.assert_allclose(res.q, q_a, atol=1e-9)


def test_pure_pso_converges_and_history_is_table_1():
    # The paper's Table 1: position error of pure PSO falls to ~0 within a few hundred
    # iterations (position-only; full-pose pure PSO is far weaker, see bench/README.md).
    robot = ROBOTS[0]
    _, T = _targets(robot, 1, seed=3)
    res = solve_ik(
        robot,
        T[0],
        weights=[1, 1, 1, 0, 0, 0],
        refine=False,
        particles=50,
        max_iterations=300,
        stall_iterations=None,
        seed=1,
    )
    h = res.history
    assert res.refine_iterations == 0
    assert h["fitness"].shape == h["position_error"].shape == (301,)
    assert np.all(np.diff(h["fitness"]) <= 0)
    assert h["position_error"][-1] < 1e-6 < h["position_error"][0]
    assert res.success
    assert res.position_error == pytest.approx(h["position_error"][-1])


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_limits_never_violated(robot):
    rng = np.random.default_rng(0)
    for k in range(10):
        T = pose(rng.uniform(-0.8, 0.8, 3) + [0, 0, 0.5], rng.uniform(-3, 3, 3))
        res = solve_ik(robot, T, seed=k)
        assert _in_range(robot, res.q)


def test_unreachable_target_fails_quickly():
    robot = ROBOTS[1]
    t0 = time.perf_counter()
    res = solve_ik(robot, pose([3.0, 0.0, 0.5]), seed=0)
    assert time.perf_counter() - t0 < 5.0
    assert not res.success
    assert res.position_error > 2.0


def test_five_dof_cannot_reach_any_orientation():
    robot = ROBOTS[1]
    # The approach axis pointing sideways out of the arm's vertical plane is unreachable
    # for a 5-DOF arm at this position; dropping rz does not help, so this must fail honestly.
    T = pose([0.4, 0.0, 0.3], [np.pi / 2, 0.0, 0.0])
    res = solve_ik(robot, T, seed=0)
    assert not res.success
    assert res.orientation_error > 1e-3


def test_five_dof_default_weights_ignore_roll_about_approach():
    robot = ROBOTS[1]
    assert default_weights(robot).tolist() == [1, 1, 1, 1, 1, 0]
    q = np.array([0.4, 0.2, 0.3, -0.5, 0.0])
    T = fkine(robot, q)
    spin = np.eye(4)
    spin[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90 deg about the approach axis
    res = solve_ik(robot, T @ spin, seed=0)
    assert res.success
    np.testing.assert_allclose(fkine(robot, res.q)[:3, 2], T[:3, 2], atol=1e-6)


def test_position_only():
    robot = ROBOTS[0]
    res = solve_ik(robot, pose([0.5, 0.2, 0.6]), weights=[1, 1, 1, 0, 0, 0], seed=0)
    assert res.success and res.orientation_error == 0.0
    assert position_error(fkine(robot, res.q), pose([0.5, 0.2, 0.6])) < 1e-6


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"weights": [1, 1, 1, 1, 0, 0]}, "rotation gains"),
        ({"weights": [1, 1, 1]}, "6 finite gains"),
        ({"weights": [0, 0, 0, 1, 1, 1]}, "6 finite gains"),
        ({"bogus": 3}, "unknown IK options"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(IKError, match=match):
        solve_ik(ROBOTS[0], np.eye(4), **kwargs)


def test_bad_target_shape():
    with pytest.raises(IKError, match="target"):
        solve_ik(ROBOTS[0], np.eye(3))
    with pytest.raises(IKError, match="targets"):
        solve_ik_batch(ROBOTS[0], np.full((2, 4, 4), np.nan))


def test_a_near_miss_is_not_a_success():
    """Half a millimetre beyond the vx300's full stretch: the best answer misses by that much,
    and a solver judged at 1e-6 m must say it failed (a looser tolerance would call it done)."""
    robot = get_robot("vx300")
    q = np.random.default_rng(0).uniform(robot.qlim[:, 0], robot.qlim[:, 1], (200_000, 5))
    shoulder = np.array([0.0, 0.0, robot.d[0]])
    p = fkine(robot, q)[:, :3, 3] - shoulder
    k = int(np.argmax(np.linalg.norm(p, axis=1)))
    reach = float(np.linalg.norm(p[k]))
    assert reach == pytest.approx(robot.a[1] + robot.a[2] + robot.d[4], abs=1e-4)  # straight arm
    target = shoulder + p[k] / reach * (reach + 5e-4)
    res = solve_ik(robot, pose(target), weights=[1, 1, 1, 0, 0, 0], seed=0)
    assert not res.success
    assert 4e-4 < res.position_error < 6e-4
