from functools import partial

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from kernel_entry import entry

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


def _wandering(robot, rng, m, holds=True):
    """m joint samples (m, n) of a path that wanders through random configurations in small
    steps, resting now and then (repeated rows), as a trajectory's dense samples do."""
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    knots = rng.uniform(lo, hi, (6, robot.n))
    s = np.linspace(0.0, len(knots) - 1, m)
    q = np.stack([np.interp(s, np.arange(len(knots)), knots[:, j]) for j in range(robot.n)], 1)
    if holds:
        rest = rng.integers(0, m - 40)
        q[rest : rest + 30] = q[rest]
    return q


def _worlds():
    """Worlds of every shape, one with a box against the base (whose capsule no joint moves:
    the same distance at every sample, so a minimum held by many samples at once)."""
    return {
        "puma560": [
            Obstacle.make("box", [0.45, 0.1, 0.35], [0.06, 0.2, 0.05], [0.0, 0.3, 0.5]),
            Obstacle.make("cylinder", [-0.2, 0.45, 0.3], [0.04, 0.25]),
            Obstacle.make("sphere", [0.3, -0.4, 0.6], [0.07]),
            Obstacle.make("capsule", [0.0, -0.5, 0.2], [0.03, 0.2], [0.7, 0.0, 0.0]),
        ],
        "vx300": [
            Obstacle.make("box", [0.12, 0.0, 0.05], [0.03, 0.1, 0.05]),  # beside the base
            Obstacle.make("box", [0.3, 0.25, 0.2], [0.01, 0.2, 0.2]),  # a thin wall
        ],
        "panda": [Obstacle.make("cylinder", [0.4, 0.0, 0.4], [0.05, 0.3], [1.2, 0.0, 0.0])],
    }


def test_minima_are_those_of_measuring_every_sample():
    """CollisionModel.minima (branch and bound on certified motion) gives, per segment, the
    same minimum of every kind, and of the slack, as the world query of every sample, and the
    same first sample holding it, to the bit; while solving the obstacles at few samples, and
    posing the arm at fewer than all."""
    from planners.collision import Margins

    margins = Margins(0.02, 0.01, 0.005)
    rng = np.random.default_rng(11)
    solved = posed_all = total = 0
    for name, obstacles in _worlds().items():
        robot = get_robot(name)
        model = CollisionModel.make(robot, obstacles)
        for trial in range(3):
            q = _wandering(robot, rng, 3000)
            K = 4
            segment = np.sort(rng.integers(0, K, len(q)))
            segment[:K] = np.arange(K)  # every segment has samples
            segment = np.sort(segment)
            every = model.world(q)
            slack = model.slack(q, margins)
            best, at, measured, posed = model.minima(q, segment, K, stride=int(rng.integers(8, 100)))
            for c, kind in enumerate([every.obstacle, every.floor, every.self]):
                for k in range(K):
                    rows = np.flatnonzero(segment == k)
                    j = rows[np.argmin(kind[rows])]
                    assert best[k, c] == kind[j] and at[k, c] == j, (name, trial, c, k)
            one, first, _, posed_slack = model.minima(q, margins=margins)
            assert one[0, 0] == slack.min() and first[0, 0] == np.argmin(slack), (name, trial)
            solved += measured
            posed_all += posed + posed_slack
            total += len(q)
    assert solved < 0.5 * total  # what it is for: most samples' obstacles never solved
    assert posed_all < 1.5 * total  # and many samples never posed (of 2 x total)


def test_minima_of_an_empty_world_and_of_no_samples():
    robot = get_robot("vx300")
    model = CollisionModel.make(robot, [], floor=False)
    q = _wandering(robot, np.random.default_rng(2), 200)
    best, at, _, _ = model.minima(q)
    assert best[0, 0] == np.inf and at[0, 0] == -1 and best[0, 1] == np.inf
    assert best[0, 2] == model.world(q).self.min()
    best, at, measured, posed = CollisionModel.make(robot, _worlds()["vx300"]).minima(q[:0])
    assert np.all(best == np.inf) and np.all(at == -1) and measured == posed == 0


def _motions(rng, count, spread):
    """Per built-in arm (name, its CollisionModel without obstacles, a, b): ``count`` random
    configurations a (count, n) in its range and b = a + N(0, spread^2) [rad]."""
    for name in ("puma560", "vx300", "panda", "ur5e"):
        robot = get_robot(name)
        a = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (count, robot.n))
        yield name, CollisionModel.make(robot, []), a, a + rng.normal(0.0, spread, a.shape)


def _pair_distance(p0, p1, r, i, j):
    """Distances (m,) between capsules i and j of endpoints p0, p1 (m, C, 3), radii r (C,)."""
    from planners.kernels.distance import segment_segment_many

    ends = (np.ascontiguousarray(x[:, c]) for c in (i, j) for x in (p0, p1))
    return segment_segment_many(*ends) - r[i] - r[j]


def test_pair_and_floor_levers_bound_those_distances():
    """Between two configurations, a pair of the arm's capsules' distance changes by no more
    than sum_i pair_lever[p, i] |dq_i|, a floor capsule's floor distance by no more than
    floor_lever's (what the dense checks' unposed samples rest on), and both are tighter than
    the capsules' own levers: the joints that move a pair rigidly, and the vertical first axis
    for the floor, count for nothing."""
    for name, model, a, b in _motions(np.random.default_rng(4), 500, 0.3):
        pairs, floor = model.kernel_world.pairs, model.floor_caps
        assert len(pairs) and len(floor), name
        pa0, pa1, r = model.capsule_segments(a)
        pb0, pb1, _ = model.capsule_segments(b)

        for k, (i, j) in enumerate(pairs):
            change = np.abs(_pair_distance(pb0, pb1, r, i, j) - _pair_distance(pa0, pa1, r, i, j))
            assert np.all(change <= np.abs(b - a) @ model.pair_lever[k] + 1e-12), (name, k)
        for k, c in enumerate(floor):
            low_a = np.minimum(pa0[:, c, 2], pa1[:, c, 2])
            low_b = np.minimum(pb0[:, c, 2], pb1[:, c, 2])
            assert np.all(np.abs(low_b - low_a) <= np.abs(b - a) @ model.floor_lever[k] + 1e-12)
        assert np.all(model.floor_lever[:, 0] < 1e-9), name  # every arm here stands upright
        both = model.capsule_lever[pairs[:, 0]] + model.capsule_lever[pairs[:, 1]]
        assert np.all(model.pair_lever <= both) and np.any(model.pair_lever < both), name


def test_tool_lever_bounds_the_tool_s_motion():
    """No motion moves the tool point farther than sum_i tool_lever[i] |dq_i|, and the bound is
    not loose by orders (what a free check's skipped tool placements rest on)."""
    for name, model, a, b in _motions(np.random.default_rng(6), 2000, 0.05):
        moved = np.linalg.norm(model.tool_positions(b) - model.tool_positions(a), axis=1)
        bound = np.abs(b - a) @ model.tool_lever
        assert np.all(moved <= bound + 1e-12), name
        assert np.median(moved / bound) > 0.1, name


def test_a_free_check_samples_what_the_dense_check_samples():
    """Validity.free places the tool only where its motion bound could split a step: its
    samples are the dense check's, split where the tool moves more than DENSE_EE_STEP (a fast
    line that splits often, and a slow one that never does), and its slack is the minimum of
    the dense check's."""
    from dataclasses import replace

    from planners.collision import Margins
    from planners.trajectory import joint_trajectory
    from planners.validity import DENSE_DT, DENSE_EE_STEP, Validity

    robot = get_robot("puma560")
    validity = Validity.make(robot, _worlds()["puma560"], Margins(0.02, 0.01, 0.005))
    rng = np.random.default_rng(8)
    split = 0
    fast = replace(robot.limits, velocity=8.0 * robot.limits.velocity,
                   acceleration=64.0 * robot.limits.acceleration)  # fmt: skip
    for limits in (robot.limits, fast):
        nodes = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (3, robot.n))
        traj = joint_trajectory(nodes, limits, dt=DENSE_DT)
        t, q, ee = validity._samples(traj, DENSE_DT, DENSE_EE_STEP)
        t2, q2, ee2 = validity._samples(traj, DENSE_DT, DENSE_EE_STEP, tool=False)
        assert np.array_equal(t, t2) and np.array_equal(q, q2) and ee2 is None
        split += len(t) - len(traj.t)
        check = validity.free(traj)
        assert check.min_slack == float(validity.slack(q).min())
    assert split > 0


def test_capsule_lever_bounds_every_capsule_point():
    """No point of capsule c moves farther than sum_i capsule_lever[c, i] |dq_i| between two
    configurations (what the minima and the RRT's certified lines rest on); the capsules fixed
    in the base have a row of zeros, and lever is the largest over the capsules."""
    rng = np.random.default_rng(3)
    for name, model, a, b in _motions(rng, 500, 0.3):
        lever = model.capsule_lever
        pa0, pa1, _ = model.capsule_segments(a)
        pb0, pb1, _ = model.capsule_segments(b)
        u = rng.random((1, 1, 1))
        moved = np.linalg.norm((pb0 + u * (pb1 - pb0)) - (pa0 + u * (pa1 - pa0)), axis=-1)
        ends = np.maximum(np.linalg.norm(pb0 - pa0, axis=-1), np.linalg.norm(pb1 - pa1, axis=-1))
        bound = np.abs(b - a) @ lever.T  # (500, C)
        assert np.all(np.maximum(moved, ends) <= bound + 1e-12), name
        fixed = np.all(model.kernel_world.cap_frame == 0, axis=1)
        assert np.all(lever[fixed] == 0) and np.all(lever[~fixed].sum(axis=1) > 0)
        assert np.array_equal(model.lever, lever.max(axis=0))


def test_the_closest_pair_hint_changes_no_distance():
    """The query measures the previous configuration's closest pair first: a trajectory's
    samples queried together give the same bits as each sample queried alone."""
    rng = np.random.default_rng(8)
    for name, obstacles in _worlds().items():
        robot = get_robot(name)
        model = CollisionModel.make(robot, obstacles)
        q = _wandering(robot, rng, 400)
        together = model.world(q)
        alone = [model.world(row[None]) for row in q]
        for field in ("obstacle", "obstacle_index", "obstacle_link", "floor", "self"):
            assert np.array_equal(getattr(together, field),
                                  np.concatenate([getattr(w, field) for w in alone])), field  # fmt: skip


def test_box_and_cylinder_lower_bounds_stay_below_the_distance():
    """Beyond the cutoff a box or cylinder answers its lower bound, the SDF at the capsule's
    middle less half its length (the SDF is 1-Lipschitz): never above the exact distance, and
    never below the bounding sphere's bound (the distance of the middles less half the length
    and the obstacle's circumradius), which it replaced."""
    from planners.kernels import distance as kd

    rng = np.random.default_rng(9)
    obstacles = [Obstacle.make("box", [0.1, 0.0, 0.2], [0.02, 0.3, 0.2], [0.3, 0.2, 0.1]),
                 Obstacle.make("cylinder", [0.0, 0.2, 0.1], [0.05, 0.3], [1.0, 0.0, 0.0])]  # fmt: skip
    shape = np.array([kd.BOX, kd.CYLINDER])
    position = np.stack([o.position for o in obstacles])
    rotation = np.stack([o.rotation for o in obstacles])
    size = np.array([[0.02, 0.3, 0.2], [0.05, 0.3, 0.0]])
    circumradius = [np.linalg.norm(size[0]), np.hypot(0.05, 0.3)]
    tighter = 0
    for _ in range(1000):
        a, b = rng.uniform(-0.8, 0.8, 3), rng.uniform(-0.8, 0.8, 3)
        r = rng.uniform(0.0, 0.05)
        for o in range(2):
            exact = entry(kd.capsule_obstacle)(*a, *b, r, shape, position, rotation, size, o, 60, np.inf)
            lower = entry(kd.capsule_obstacle)(*a, *b, r, shape, position, rotation, size, o, 60, -np.inf)
            sphere = (np.linalg.norm(0.5 * (a + b) - position[o]) - 0.5 * np.linalg.norm(b - a)
                      - circumradius[o] - r)  # fmt: skip
            assert sphere - 1e-12 <= lower <= exact + 1e-12
            tighter += lower > sphere + 0.05
    assert tighter > 500  # by centimetres, mostly (the plate and the long cylinder)


def test_range_violation_is_the_worst_joint_s_excess_bit_for_bit():
    """validity.range_violation (joint by joint) equals the plain NumPy rule max(max(excess, 0))
    over the last axis to the bit: NaN carried, no -0.0 from a limit written -0, any leading
    shape."""
    from planners.validity import range_excess, range_violation

    rng = np.random.default_rng(9)
    qlim = np.stack([-rng.random(6) - 1.0, rng.random(6) + 1.0], axis=1)
    qlim[0, 0] = -0.0
    q = rng.normal(0.0, 1.2, (500, 6))
    q[5, 2], q[7] = np.nan, 0.0  # row 7 inside, at the -0 limit
    for x in (q, q[0], q.reshape(50, 10, 6)):
        want = np.maximum(range_excess(x, qlim), 0.0).max(axis=-1)
        got = range_violation(x, qlim)
        assert got.shape == want.shape
        assert np.array_equal(got, want, equal_nan=True) and np.array_equal(np.signbit(got), np.signbit(want))
    assert np.isnan(range_violation(q, qlim)[5]) and range_violation(q, qlim)[7] == 0.0


def test_pairs_left_at_their_bounding_spheres_gap_hold_lower_bounds_and_the_same_minimum():
    """The obstacle query passes over a (capsule, obstacle) pair whose bounding spheres lie
    farther apart than the smallest distance so far, leaving the spheres' gap as its value:
    every value it leaves is at most that pair's exact distance, the minimum is the exact
    minimum over every pair to the bit (the same pair), and in clutter most pairs are passed
    over (what it is for: a sphere's or capsule's distance was always exact before)."""
    from planners.kernels import world as kworld
    from planners.kernels.distance import capsule_obstacle

    capsule_obstacle, obstacle_distance = entry(capsule_obstacle), entry(kworld.obstacle_distance)

    rng = np.random.default_rng(21)
    kinds = [("sphere", [0.05]), ("box", [0.04, 0.2, 0.1]), ("cylinder", [0.05, 0.15]),
             ("capsule", [0.03, 0.1]), ("box", [0.3, 0.02, 0.2]), ("sphere", [0.1])]
    obstacles = [Obstacle.make(shape, rng.uniform([-0.6, -0.6, 0.0], [0.6, 0.6, 0.9]), size,
                               euler=None if shape == "sphere" else rng.uniform(-1, 1, 3))
                 for shape, size in kinds]  # fmt: skip
    passed = total = 0
    for name in ("puma560", "vx300", "panda"):
        robot = get_robot(name)
        model = CollisionModel.make(robot, obstacles)
        kw = model.kernel_world
        q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (400, robot.n))
        p0, p1, r = model.capsule_segments(q)
        for k in range(len(q)):
            exact = np.array([[capsule_obstacle(*p0[k, c], *p1[k, c], r[c], kw.shape, kw.position, kw.rotation,
                                                kw.size, o, kw.iterations, np.inf) for o in range(len(obstacles))]
                              for c in range(len(r))])  # fmt: skip
            pair = np.empty_like(exact)
            hint = np.array([-1, -1], dtype=np.int64)
            v, o, c = obstacle_distance(kw, np.ascontiguousarray(p0[k]), np.ascontiguousarray(p1[k]),
                                        np.inf, np.inf, hint, pair)  # fmt: skip
            assert v == exact.min() and (c, o) == np.unravel_index(np.argmin(exact), exact.shape)
            assert np.all(pair <= exact + 1e-12), name
            round_ones = np.isin(kw.shape, [0, 1])  # spheres and capsules: no bound of their own
            passed += int(np.sum((pair < exact - 1e-9)[:, round_ones]))
            total += int(exact[:, round_ones].size)
    assert passed > 0.3 * total, (passed, total)


def test_the_golden_section_search_stops_at_a_bound_above_its_cutoff_and_only_there():
    """min_sdf_along_segment with a cutoff: the same bits as without one wherever the minimum
    lies below the cutoff; above it, a lower bound of the minimum that exceeds the cutoff, found
    in fewer steps (the value differs from the search's own answer for most far segments)."""
    from planners.kernels.distance import BOX, CYLINDER, min_sdf_along_segment

    rng = np.random.default_rng(22)
    stopped = 0
    for _ in range(3000):
        shape = BOX if rng.random() < 0.5 else CYLINDER
        s0, s1, s2 = rng.uniform(0.02, 0.3, 3)
        a, b = rng.uniform(-0.6, 0.6, (2, 3))
        cutoff = rng.uniform(0.0, 0.1)
        exact = entry(min_sdf_along_segment)(shape, *a, *b, s0, s1, s2, 60, np.inf)
        cut = entry(min_sdf_along_segment)(shape, *a, *b, s0, s1, s2, 60, cutoff)
        if exact <= cutoff:
            assert cut == exact
        else:
            # the search's answer is within its bracket of the true minimum (GOLDEN^60 of 2 m)
            assert cut <= exact + 1e-12 and (cut > cutoff or cut == exact)
            stopped += cut < exact
    assert stopped > 1000, stopped
