"""Our numpy distances against MuJoCo's mj_geomDistance on the generated scene."""

import mujoco
import numpy as np
import pytest

from planners import get_robot, robot_names
from planners.collision import CollisionModel
from planners.geometry import Obstacle, arm_capsules
from sim.scene import scene_model

OBSTACLES = [
    Obstacle.make("sphere", [0.4, 0.1, 0.5], [0.08], name="obstacle_0"),
    Obstacle.make("box", [0.3, -0.3, 0.3], [0.05, 0.08, 0.1], euler=[0.1, 0.2, 0.3]),
    Obstacle.make("capsule", [0.0, 0.4, 0.4], [0.04, 0.1], euler=[0.5, 0.2, 0.0]),
    Obstacle.make("cylinder", [-0.3, -0.2, 0.5], [0.05, 0.1], euler=[0.3, 0.1, 0.2]),
]


@pytest.mark.parametrize("name", robot_names())
def test_distances_equal_mj_geomdistance(name):
    robot = get_robot(name)
    model, _ = scene_model(robot, OBSTACLES)
    # Cylinders go through MuJoCo's general convex (GJK) path: ask it for full precision.
    model.opt.ccd_tolerance = 1e-12
    model.opt.ccd_iterations = 500
    data = mujoco.MjData(model)
    q = np.random.default_rng(3).uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(1000, robot.n))
    ours = CollisionModel.make(robot, OBSTACLES).distances(q)
    caps = [model.geom(f"{c.name}_collision").id for c in arm_capsules(robot)]
    obs = [model.geom(f"obstacle_{k}").id for k in range(len(OBSTACLES))]
    theirs = np.empty_like(ours)
    for k in range(len(q)):
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(model, data)
        for c, g1 in enumerate(caps):
            for o, g2 in enumerate(obs):
                theirs[k, c, o] = mujoco.mj_geomDistance(model, data, g1, g2, 10.0, None)
    separated = (ours > 0) & (theirs > 0)
    assert separated.mean() > 0.8
    np.testing.assert_allclose(ours[separated], theirs[separated], atol=1e-6, rtol=0)
    # Overlaps: the sign agrees everywhere (depth conventions differ, see planners.collision).
    assert np.array_equal(ours > 0, theirs > 0)
