from functools import partial

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from planners import get_robot
from planners.collision import (
    CollisionModel,
    box_sdf,
    cylinder_sdf,
    point_segment_distance,
    segment_segment_distance,
)
from planners.geometry import Obstacle, arm_capsules

vec = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)


def _brute_segment_segment(p1, q1, p2, q2, n=801):
    s = np.linspace(0, 1, n)
    A = p1 + s[:, None] * (q1 - p1)
    B = p2 + s[:, None] * (q2 - p2)
    return np.min(np.linalg.norm(A[:, None] - B[None], axis=-1))


@settings(max_examples=100, deadline=None)
@given(vec, vec, vec, vec)
@example(  # a hair from parallel, meeting at an end: once answered 6.7e-9 instead of 0
    np.array([0.0, 0.0, 6.747997929302151e-09]),
    np.array([1.0, 0.0, 0.0]),
    np.array([0.0, 0.0, 0.0]),
    np.array([1.0, 0.0, 0.0]),
)
@example(  # a hair from parallel, crossing inside both 1 mm apart
    np.array([-1.0, -1e-8, 0.0]),
    np.array([1.0, 1e-8, 0.0]),
    np.array([-1.0, 1e-8, 1e-3]),
    np.array([1.0, -1e-8, 1e-3]),
)
def test_segment_segment_vs_brute_force(p1, q1, p2, q2):
    d = segment_segment_distance(p1, q1, p2, q2)
    brute = _brute_segment_segment(p1, q1, p2, q2)
    assert d <= brute + 1e-12
    assert brute - d < 5e-3  # the grid's resolution


def test_segment_segment_parallel_and_degenerate():
    a = np.array([0.0, 0, 0])
    assert segment_segment_distance(a, [1.0, 0, 0], [0.0, 1, 0], [1.0, 1, 0]) == 1.0
    assert segment_segment_distance(a, [1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]) == 1.0
    assert segment_segment_distance(a, a, [0.0, 0, 2], [0.0, 0, 2]) == 2.0
    assert (
        abs(point_segment_distance(np.array([0.5, 3.0, 0]), a, np.array([1.0, 0, 0])) - 3.0) < 1e-15
    )


def test_sdfs_closed_forms():
    half = np.array([1.0, 2.0, 3.0])
    assert box_sdf(np.array([2.0, 0.0, 0.0]), half) == 1.0
    assert box_sdf(np.array([0.0, 0.0, 0.0]), half) == -1.0
    assert abs(box_sdf(np.array([2.0, 3.0, 0.0]), half) - np.sqrt(2)) < 1e-15
    assert cylinder_sdf(np.array([3.0, 0, 0]), 1.0, 2.0) == 2.0
    assert cylinder_sdf(np.array([0.0, 0, 0]), 1.0, 2.0) == -1.0
    assert abs(cylinder_sdf(np.array([2.0, 0, 3.0]), 1.0, 2.0) - np.sqrt(2)) < 1e-15


def _brute_capsule_obstacle(a, b, r, sdf, n=4001):
    s = np.linspace(0, 1, n)
    return np.min(sdf(a + s[:, None] * (b - a))) - r


def test_box_and_cylinder_match_dense_search():
    """The query's obstacle distance (the one planning calls) of each box and cylinder, alone in
    its world, against a dense search along every capsule axis of the box's or cylinder's
    closed-form SDF."""
    rng = np.random.default_rng(0)
    robot = get_robot("puma560")
    obs = [
        Obstacle.make("box", [0.3, 0.1, 0.5], [0.05, 0.1, 0.15], euler=[0.3, -0.2, 0.8]),
        Obstacle.make("cylinder", [0.2, -0.3, 0.4], [0.06, 0.12], euler=[0.5, 0.1, 0.0]),
    ]
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(30, robot.n))
    for ob in obs:
        cm = CollisionModel.make(robot, [ob])
        ours = cm.world(q).obstacle
        p0, p1, radii = cm.capsule_segments(q)
        if ob.shape == "box":
            sdf = partial(box_sdf, half=ob.size)
        else:
            sdf = partial(cylinder_sdf, radius=ob.size[0], half_length=ob.size[1])
        for k in range(30):
            brute = min(
                _brute_capsule_obstacle(ob.rotation.T @ (p0[k, c] - ob.position),
                                        ob.rotation.T @ (p1[k, c] - ob.position), radii[c], sdf)
                for c in range(len(radii))
            )  # fmt: skip
            assert ours[k] <= brute + 1e-12
            assert brute - ours[k] < 1e-6


def test_cutoff_keeps_everything_below_it_exact():
    """With a cutoff, what lies below it is exact and what lies above is a lower bound that
    stays above it (so no free configuration looks blocked)."""
    robot = get_robot("vx300")
    obs = [
        Obstacle.make("box", [0.3, 0.0, 0.3], [0.05, 0.05, 0.05]),
        Obstacle.make("cylinder", [0.0, 0.3, 0.3], [0.04, 0.1]),
    ]
    cm = CollisionModel.make(robot, obs)
    q = np.random.default_rng(1).uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(400, robot.n))
    exact = cm.world(q).obstacle
    cut = cm.world(q, cutoff=0.05).obstacle
    below = exact <= 0.05
    assert below.any() and (~below).any()
    np.testing.assert_allclose(cut[below], exact[below], atol=1e-12)
    assert np.all(cut <= exact + 1e-12) and np.all(cut[~below] > 0.05 - 1e-12)


def test_capsule_count_and_shapes():
    robot = get_robot("puma560")
    caps = arm_capsules(robot)
    # Puma: link1 d, link2 a, link3 d and a, link4 d; links 5 and 6 are a pure wrist.
    assert [c.name for c in caps] == ["link1_d", "link2_a", "link3_d", "link3_a", "link4_d"]
    cm = CollisionModel.make(robot, [Obstacle.make("sphere", [5.0, 0, 0], [0.1])])
    p0, p1, radii = cm.capsule_segments(robot.home[None])
    assert p0.shape == p1.shape == (1, 5, 3) and radii.shape == (5,)
    assert CollisionModel.make(robot, []).world(robot.home[None]).obstacle[0] == np.inf


def test_tool_positions_are_the_slack_pass_tool_positions_bit_for_bit():
    """The polyline fitness takes its tool path from tool_positions and its slack from a
    second pass: both passes must agree on the tool to the bit."""
    from planners.collision import CollisionModel, Margins

    for name in ("puma560", "vx300"):
        robot = get_robot(name)
        q = np.random.default_rng(5).uniform(robot.qlim[:, 0], robot.qlim[:, 1], (300, robot.n))
        world = CollisionModel.make(robot, (Obstacle.make("box", [0.4, 0, 0.3], [0.1, 0.1, 0.1]),))
        _, tool = world.slack_and_tool(q, Margins())
        assert np.array_equal(world.tool_positions(q), tool)


def test_the_compiled_slack_equals_the_distances_minus_their_margins():
    """CollisionModel.slack (one compiled pass) equals world(q).slack(margins) (the distances of
    each kind less its margin), every kind binding somewhere: obstacles, floor and self."""
    from planners.collision import Margins

    margins = Margins(0.03, 0.02, 0.015)
    for name in ("puma560", "vx300", "panda"):
        robot = get_robot(name)
        model = CollisionModel.make(robot, [Obstacle.make("sphere", [0.35, 0.0, 0.3], [0.08])])
        rng = np.random.default_rng(4)
        q = robot.qlim[:, 0] + rng.random((3000, robot.n)) * np.ptp(robot.qlim, axis=1)
        world = model.world(q)
        np.testing.assert_allclose(world.slack(margins), model.slack(q, margins), atol=1e-12)
        binding = np.argmin(np.stack([world.obstacle - margins.obstacle, world.floor - margins.floor,
                                      world.self - margins.self]), axis=0)  # fmt: skip
        if model.self_pairs.size:
            assert set(binding.tolist()) == {0, 1, 2}, name
