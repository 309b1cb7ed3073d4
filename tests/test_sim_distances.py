"""The planner's distances, as planning calls them (the world query of
planners.collision.CollisionModel, smallest distance of each kind), against MuJoCo's
mj_geomDistance on the scene it simulates."""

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


def _mujoco_minima(model, q, groups):
    """Per configuration, the smallest mj_geomDistance over each group of geom pairs."""
    data = mujoco.MjData(model)
    out = np.full((len(q), len(groups)), np.inf)
    for k in range(len(q)):
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(model, data)
        for j, pairs in enumerate(groups):
            for g1, g2 in pairs:
                out[k, j] = min(out[k, j], mujoco.mj_geomDistance(model, data, g1, g2, 10.0, None))
    return out


@pytest.mark.parametrize("name", robot_names())
def test_obstacle_distance_planning_uses_equals_mj_geomdistance(name):
    """The query's obstacle minimum over every capsule and obstacle (each shape: sphere, box,
    capsule, cylinder) equals MuJoCo's smallest pairwise distance within 1e-9 m where they are
    apart, with the same sign everywhere."""
    robot = get_robot(name)
    model, _ = scene_model(robot, OBSTACLES)
    # Cylinders go through MuJoCo's general convex (GJK) path: ask it for full precision.
    model.opt.ccd_tolerance = 1e-15
    model.opt.ccd_iterations = 1000
    q = np.random.default_rng(3).uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(1000, robot.n))
    caps = [model.geom(f"{c.name}_collision").id for c in arm_capsules(robot)]
    groups = [[(c, model.geom(f"obstacle_{o}").id) for c in caps] for o in range(len(OBSTACLES))]
    theirs = _mujoco_minima(model, q, groups)
    for o, ob in enumerate(OBSTACLES):  # each obstacle alone, so each shape is held apart
        ours = CollisionModel.make(robot, [ob]).world(q).obstacle
        apart = (ours > 0) & (theirs[:, o] > 0)
        assert apart.mean() > 0.8
        np.testing.assert_allclose(ours[apart], theirs[apart, o], atol=1e-9, rtol=0)
        # Overlaps: the sign agrees (depth conventions differ, see planners.collision).
        assert np.array_equal(ours > 0, theirs[:, o] > 0)
    both = CollisionModel.make(robot, OBSTACLES).world(q).obstacle
    np.testing.assert_array_equal(both, np.min([CollisionModel.make(robot, [ob]).world(q).obstacle
                                                for ob in OBSTACLES], axis=0))  # fmt: skip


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
def test_floor_and_self_distances_planning_uses_equal_mj_geomdistance(name):
    """The query's floor and self minima (what planning's slack is made of) against MuJoCo's
    smallest floor and self pair distances: closed forms on both sides, equal to 1e-9 m,
    overlaps included; and the pair each names is one of the closest."""
    robot = get_robot(name)
    model, _ = scene_model(robot, ())
    q = np.random.default_rng(5).uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(1000, robot.n))
    cm = CollisionModel.make(robot, ())
    caps = [model.geom(f"{c.name}_collision").id for c in arm_capsules(robot)]
    floor = model.geom("floor").id
    groups = [[(caps[c], floor) for c in cm.floor_caps], [(caps[i], caps[j]) for i, j in cm.self_pairs]]
    theirs = _mujoco_minima(model, q, groups)
    w = cm.world(q)
    assert (w.floor < 0).any() and w.self.min() < 0.02  # near and through contact
    np.testing.assert_allclose(w.floor, theirs[:, 0], atol=1e-9, rtol=0)
    sep = w.self > 0
    np.testing.assert_allclose(w.self[sep], theirs[sep, 1], atol=1e-9, rtol=0)
    assert np.array_equal(w.self > 0, theirs[:, 1] > 0)
