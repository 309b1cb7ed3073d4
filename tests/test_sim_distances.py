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


def _mujoco_collides(model, g1: int, g2: int) -> bool:
    """MuJoCo's own filter for a geom pair: contype/conaffinity bits, parent-child bodies,
    and the model's <exclude> list (read back from the compiled model)."""
    b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
    if b1 == b2:
        return False
    ct1, ca1 = model.geom_contype[g1], model.geom_conaffinity[g1]
    ct2, ca2 = model.geom_contype[g2], model.geom_conaffinity[g2]
    if not ((ct1 & ca2) or (ct2 & ca1)):
        return False
    if b1 and b2 and (model.body_parentid[b1] == b2 or model.body_parentid[b2] == b1):
        return False  # filterparent (on by default; the world body is exempt)
    lo, hi = min(b1, b2), max(b1, b2)
    signatures = set(int(s) for s in model.exclude_signature)
    return ((lo << 16) + hi) not in signatures


@pytest.mark.parametrize("name", robot_names())
def test_planner_world_is_the_scene_world(name):
    """The self pairs and floor capsules the planner keeps apart are exactly the geom pairs
    MuJoCo collides in the scene it simulates."""
    robot = get_robot(name)
    model, _ = scene_model(robot, OBSTACLES)
    cm = CollisionModel.make(robot, OBSTACLES)
    caps = [model.geom(f"{c.name}_collision").id for c in arm_capsules(robot)]
    floor = model.geom("floor").id
    theirs_self = {
        (i, j)
        for i in range(len(caps))
        for j in range(i + 1, len(caps))
        if _mujoco_collides(model, caps[i], caps[j])
    }
    assert {tuple(p) for p in cm.self_pairs.tolist()} == theirs_self
    theirs_floor = {i for i, g in enumerate(caps) if _mujoco_collides(model, g, floor)}
    assert set(cm.floor_caps.tolist()) == theirs_floor
    for o in range(len(OBSTACLES)):  # and every capsule collides with every obstacle
        g = model.geom(f"obstacle_{o}").id
        assert all(_mujoco_collides(model, c, g) for c in caps)


@pytest.mark.parametrize("name", robot_names())
def test_floor_and_self_distances_equal_mj_geomdistance(name):
    robot = get_robot(name)
    model, _ = scene_model(robot, ())
    data = mujoco.MjData(model)
    q = np.random.default_rng(5).uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(1000, robot.n))
    cm = CollisionModel.make(robot, ())
    from planners.geometry import capsule_segments
    from planners.kinematics import fkine_all

    p0, p1, radii = capsule_segments(robot, fkine_all(robot, q))
    ours_floor = cm.floor_distances(p0, p1, radii)
    ours_self = cm.self_distances(p0, p1, radii)
    caps = [model.geom(f"{c.name}_collision").id for c in arm_capsules(robot)]
    floor = model.geom("floor").id
    theirs_floor = np.empty_like(ours_floor)
    theirs_self = np.empty_like(ours_self)
    for k in range(len(q)):
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(model, data)
        for f, c in enumerate(cm.floor_caps):
            theirs_floor[k, f] = mujoco.mj_geomDistance(model, data, caps[c], floor, 10.0, None)
        for p, (i, j) in enumerate(cm.self_pairs):
            theirs_self[k, p] = mujoco.mj_geomDistance(model, data, caps[i], caps[j], 10.0, None)
    # Both kinds are closed forms here and in MuJoCo: equal to rounding, overlaps included.
    assert (ours_floor < 0).any() and ours_self.min() < 0.02  # near and through contact
    np.testing.assert_allclose(ours_floor, theirs_floor, atol=1e-9, rtol=0)
    sep = ours_self > 0
    np.testing.assert_allclose(ours_self[sep], theirs_self[sep], atol=1e-9, rtol=0)
    assert np.array_equal(ours_self > 0, theirs_self > 0)
    # The world summary picks the smallest of each kind.
    w = cm.world(q)
    np.testing.assert_allclose(w.floor, theirs_floor.min(axis=1), atol=1e-9)
    np.testing.assert_allclose(w.self, theirs_self.min(axis=1), atol=1e-9)
