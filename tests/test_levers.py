"""Levers (planners.levers): each joint's bound of a point's speed against the point's real
distance from that joint's axis, measured from the frames at random configurations."""

import numpy as np

from planners import get_robot
from planners.collision import CollisionModel
from planners.kernels import as_input
from planners.kernels import chain as kchain
from planners.levers import _down, _up, moving, still

ARMS = ("puma560", "vx300", "panda", "ur5e")


def _radial(frames, frame, p, i):
    """(m,) the distance of the point p fixed in X_frame from joint i's axis (the z axis of
    X_i through its origin), from every configuration's frames (m, n + 1, 4, 4)."""
    x = frames[:, frame, :3, :3] @ p + frames[:, frame, :3, 3]
    d = x - frames[:, i, :3, 3]
    z = frames[:, i, :3, 2]
    return np.linalg.norm(np.cross(d, z), axis=1)


def _points(robot):
    """Every capsule endpoint (frame, point (3,)) of the arm, and its tool's origin."""
    w = CollisionModel.make(robot, []).kernel_world
    out = [(int(f), p) for fs, ps in zip(w.cap_frame, w.cap_point, strict=True) for f, p in zip(fs, ps, strict=True)]
    return out + [(robot.n, np.asarray(robot.chain.tool)[:3, 3])]


def test_levers_bound_the_distance_from_each_axis_and_equal_it_where_it_is_constant():
    """moving(...)[i] is at least a moved point's distance from joint i's axis in every
    configuration, and that distance itself where the joints between cannot change it;
    still(...)[i] the same for the points joint i does not move. Each rule is exact somewhere on
    every arm here (a bound that were only ever loose would pass the first part alone)."""
    rng = np.random.default_rng(11)
    for name in ARMS:
        robot = get_robot(name)
        q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (300, robot.n))
        frames = kchain.all_frames(robot.chain, as_input(q))
        exact = {"moving": 0, "still": 0}
        for frame, p in _points(robot):
            go, stay = moving(robot.chain, robot.qlim, frame, p), still(robot.chain, robot.qlim, frame, p)
            for i in range(robot.n):
                r = _radial(frames, frame, p, i)
                if i < frame:
                    assert np.all(r <= go[i] + 1e-12), (name, frame, i)
                    assert stay[i] == 0.0
                    if _down(robot.chain, robot.qlim, frame, p, i + 1) is not None:
                        np.testing.assert_allclose(r, go[i], atol=1e-9)
                        exact["moving"] += 1
                else:
                    assert np.all(r <= stay[i] + 1e-12), (name, frame, i)
                    assert go[i] == 0.0
                    if _up(robot.chain, robot.qlim, frame, p, i) is not None:
                        np.testing.assert_allclose(r, stay[i], atol=1e-9)
                        exact["still"] += 1
        assert exact["moving"] and exact["still"], (name, exact)


def test_a_pair_with_one_capsule_on_a_joint_s_axis_has_no_lever_there():
    """The base column stands on the first joint's axis: turning that joint moves every other
    capsule about the column, so their distance stays (to rounding) and the pair lever is 0;
    without the still rule it would be the moving capsule's whole lever."""
    from test_collision import _pair_distance

    rng = np.random.default_rng(12)
    for name in ("puma560", "vx300", "ur5e"):
        robot = get_robot(name)
        model = CollisionModel.make(robot, [])
        pairs = model.kernel_world.pairs
        column = np.flatnonzero(pairs[:, 0] == 0)  # capsule 0: the column, fixed in X_0
        assert column.size and np.all(model.kernel_world.cap_frame[0] == 0), name
        assert np.all(model.pair_lever[column, 0] == 0.0), name
        assert np.all(model.capsule_lever[pairs[column, 1], 0] > 0.1), name
        a = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (200, robot.n))
        b = a.copy()
        b[:, 0] += rng.normal(0.0, 1.0, 200)
        (pa0, pa1, r), (pb0, pb1, _) = model.capsule_segments(a), model.capsule_segments(b)
        for i, j in pairs[column]:
            before, after = _pair_distance(pa0, pa1, r, i, j), _pair_distance(pb0, pb1, r, i, j)
            np.testing.assert_allclose(after, before, atol=1e-12)
