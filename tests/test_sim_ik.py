"""IK answers checked by MuJoCo's own kinematics (independent of our fkine and the solver)."""

import mujoco
import numpy as np
import pytest

from planners import fkine, get_robot, robot_names
from planners.ik import solve_ik_batch
from sim.scene import scene_model


@pytest.mark.parametrize("name", robot_names())
def test_ik_solutions_reach_the_target_in_mujoco(name):
    robot = get_robot(name)
    rng = np.random.default_rng(21)
    targets = fkine(robot, rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(30, robot.n)))
    results = solve_ik_batch(robot, targets, weights=np.ones(6), seed=4)
    model, _ = scene_model(robot)
    data = mujoco.MjData(model)
    site = model.site("attachment_site").id
    for T, res in zip(targets, results, strict=True):
        assert res.success
        data.qpos[:] = res.q
        mujoco.mj_kinematics(model, data)
        assert np.linalg.norm(data.site_xpos[site] - T[:3, 3]) <= 1e-6
        R = data.site_xmat[site].reshape(3, 3).T @ T[:3, :3]
        angle = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
        assert angle <= 2e-6  # arccos near 1 amplifies rounding; the IK tolerance is 1e-6 rad
        lo, hi = model.jnt_range.T
        assert np.all(res.q >= lo) and np.all(res.q <= hi)
