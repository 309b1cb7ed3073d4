"""The compiled RRT-Connect's certified lines (planners.kernels.rrt.certified) against the
world query on fine samples of the same lines."""

import numpy as np
from kernel_entry import entry

from planners import get_robot
from planners.collision import CollisionModel, Margins
from planners.geometry import Obstacle
from planners.kernels import rrt as krrt
from planners.kernels import world as kworld


def _clutter():
    return [
        Obstacle.make("box", [0.45, 0.1, 0.35], [0.06, 0.2, 0.05], [0.0, 0.3, 0.5]),
        Obstacle.make("cylinder", [-0.2, 0.45, 0.3], [0.04, 0.25]),
        Obstacle.make("sphere", [0.3, -0.4, 0.6], [0.07]),
        Obstacle.make("box", [0.0, -0.45, 0.3], [0.3, 0.01, 0.25]),  # a plate
    ]


def _parts(model):
    return entry(kworld.parts)(model.part_lever)


def test_certified_lines_are_free_and_free_lines_are_certified():
    """A line it certifies keeps its slack on 2,000 samples (to within MIN_STEP, below which it
    samples); a line whose every sample has slack is certified; and what it rejects has a
    sample without slack."""
    certified, queue_rows, motion_bound = (entry(krrt.certified), entry(krrt.queue_rows),
                                           entry(kworld.motion_bound))
    robot = get_robot("puma560")
    model = CollisionModel.make(robot, _clutter())
    margins = Margins(0.02, 0.01, 0.005)
    m = np.array([margins.obstacle, margins.floor, margins.self])
    n = robot.n
    work = entry(kworld.scratch)(model.kernel_world, n)
    line = np.empty((1, n))
    rng = np.random.default_rng(21)
    t = np.linspace(0.0, 1.0, 2000)
    kinds = {"certified": 0, "rejected": 0}
    for _ in range(300):
        a = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1])
        b = a + rng.normal(0.0, 0.4, n)
        fine = model.slack(a + t[:, None] * (b - a), margins).min()
        queue = np.empty((queue_rows(motion_bound(model.lever, a, b)), 4))
        ok = certified(robot.chain, model.kernel_world, a, b, model.lever, m,
                       float(margins.obstacle), line, work, queue, _parts(model))  # fmt: skip
        if ok:  # a queue too short for the line: not certified, whatever the line
            short = np.empty((queue_rows(motion_bound(model.lever, a, b)) - 1, 4))
            assert not certified(robot.chain, model.kernel_world, a, b, model.lever, m,
                                 float(margins.obstacle), line, work, short, _parts(model))  # fmt: skip
        if ok:
            assert fine >= -krrt.MIN_STEP
            kinds["certified"] += 1
        else:
            assert fine < 1e-3
            kinds["rejected"] += 1
        if fine > 1e-4:
            assert ok
    assert min(kinds.values()) > 30, kinds


def test_a_reach_keeps_every_part_s_slack_and_is_never_shorter_than_one_bound_for_all():
    """A configuration's reach along a line (the fraction of it certified on either side) is
    at most each capsule's obstacle slack, each floor capsule's and each pair's slack (exact)
    over that part's own motion bound along the line; at least half its slack over the arm's
    largest motion bound; mostly far more than the old rule (its slack over that bound, the
    arm's own pairs' halved); and its slack is the world query's. On configurations where each
    kind binds in turn."""
    from planners.kernels.distance import capsule_obstacle

    capsule_obstacle = entry(capsule_obstacle)

    margins = Margins(0.02, 0.01, 0.005)
    m = np.array([margins.obstacle, margins.floor, margins.self])
    binds = {"obstacle": 0, "floor": 0, "self": 0}
    longer = 0
    for name in ("puma560", "vx300"):
        robot = get_robot(name)
        model = CollisionModel.make(robot, _clutter())
        kw = model.kernel_world
        work = entry(kworld.scratch)(kw, robot.n)
        rng = np.random.default_rng(3)
        q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (600, robot.n))
        exact = model.world(q)
        slack = exact.slack(margins)
        p0, p1, r = model.capsule_segments(q)
        for k in np.flatnonzero(slack >= 0.0):
            b = q[k] + rng.normal(0.0, 0.3, robot.n)
            pt = _parts(model)
            d = np.abs(b - q[k])
            obstacle = np.array([min(capsule_obstacle(*p0[k, c], *p1[k, c], r[c], kw.shape, kw.position,
                                                      kw.rotation, kw.size, o, kw.iterations, np.inf)
                                     for o in range(len(kw.shape))) for c in range(len(r))])  # fmt: skip
            floor = np.minimum(p0[k, kw.floor_caps, 2], p1[k, kw.floor_caps, 2]) - r[kw.floor_caps]
            own = np.array([_pair_distance(p0[k], p1[k], r, i, j) for i, j in kw.pairs])
            parts = [(obstacle - m[0], model.capsule_lever @ d), (floor - m[1], model.floor_lever @ d),
                     (own - m[2], model.pair_lever @ d)]  # fmt: skip
            for cutoff in (np.inf, m[0]):  # exact obstacle distances, or above the clearance bounds
                entry(kworld.part_bounds)(pt, q[k], b)
                s, reach = entry(krrt._clearance)(robot.chain, kw, q, k, m, cutoff, work, pt)
                if cutoff == np.inf:
                    assert s == slack[k]
                assert 0.0 <= s <= slack[k] + 1e-12
                for part_slack, bound in parts:
                    assert np.all(reach * bound <= part_slack + 1e-12), name
                assert reach >= 0.5 * s / (model.lever @ d) * (1.0 - 1e-12)  # half the slack
                old = min(s, 0.5 * (exact.self[k] - m[2])) / (model.lever @ d)
                longer += reach > 1.5 * old
            kinds = [exact.obstacle[k] - m[0], exact.floor[k] - m[1], 0.5 * (exact.self[k] - m[2])]
            binds[("obstacle", "floor", "self")[int(np.argmin(kinds))]] += 1
    assert min(binds.values()) > 5, binds
    assert longer > sum(binds.values())  # what it is for: most reaches well beyond the old rule


def _pair_distance(p0, p1, r, i, j) -> float:
    from planners.kernels.distance import segment_segment

    return entry(segment_segment)(*p0[i], *p1[i], *p0[j], *p1[j]) - r[i] - r[j]


def test_an_end_short_of_the_search_margin_still_gets_extra_clearance(monkeypatch):
    """Where an end has less slack than SEARCH_MARGIN, the RRT-Connect certifies its path with
    half that slack more than the margins (with none, it grazed the margins, and the dense
    check of the timed path found it a hair inside); with room, SEARCH_MARGIN more."""
    import planners.search.rrt as srrt
    from planners.plan import validity_of
    from planners.scenario import scenario_from_dict
    from planners.search import SegmentSearch
    from planners.search.base import SEARCH_MARGIN

    table = {
        "name": "t",
        "robot": "puma560",
        "waypoints": [{"position": [0.5, -0.3, 0.4]}, {"position": [0.5, 0.3, 0.4]}],
        "obstacles": [{"shape": "sphere", "position": [0.5, 0.0, 0.4], "size": [0.08]}],
    }
    sc = scenario_from_dict(table, source="t.toml")
    validity = validity_of(sc)
    coarse = validity.coarse(20)
    robot = sc.robot
    q_b = robot.home + np.where(np.arange(robot.n) == 0, 0.6, 0.0)
    # q_a: on the line from home towards a blocked configuration, 2 mm of slack left.
    blocked = robot.home.copy()
    lo, hi = 0.0, 1.0
    for trial in np.random.default_rng(0).uniform(robot.qlim[:, 0], robot.qlim[:, 1], (50, robot.n)):
        if coarse.slack(trial[None])[0] < 0:
            blocked = trial
            break
    assert coarse.slack(robot.home[None])[0] > SEARCH_MARGIN and coarse.slack(blocked[None])[0] < 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        s = coarse.slack((robot.home + mid * (blocked - robot.home))[None])[0]
        lo, hi = (mid, hi) if s > 0.002 else (lo, mid)
    q_a = robot.home + lo * (blocked - robot.home)
    end_slack = float(coarse.slack(np.stack([q_a, q_b])).min())
    assert 0.0 < end_slack < SEARCH_MARGIN
    seen = []
    real = srrt.krrt.rrt_connect

    def spy(chain, world, a, b, lower, upper, lever, part_lever, margins, *rest):
        seen.append(margins.copy())
        return real(chain, world, a, b, lower, upper, lever, part_lever, margins, *rest)

    monkeypatch.setattr(srrt.krrt, "rrt_connect", spy)
    srrt.rrt_nodes(SegmentSearch(sc, validity, coarse, q_a, q_b, 0), rounds=10)
    srrt.rrt_nodes(SegmentSearch(sc, validity, coarse, robot.home, q_b, 0), rounds=10)
    bare = coarse.margin_array
    np.testing.assert_allclose(seen[0], bare + 0.5 * end_slack, atol=1e-12)
    np.testing.assert_allclose(seen[1], bare + SEARCH_MARGIN, atol=1e-12)


def test_a_passage_narrower_than_the_search_margin_is_tried_at_the_narrow_margin(monkeypatch):
    """Where the RRT-Connect finds nothing with the search margin, it tries once more with
    NARROW_MARGIN of extra clearance, and only then."""
    import planners.search.rrt as srrt

    calls = []

    def fake(problem, rounds=None, extra=srrt.SEARCH_MARGIN):
        calls.append(extra)
        return None if extra == srrt.SEARCH_MARGIN else np.zeros((2, 3))

    monkeypatch.setattr(srrt, "rrt_nodes", fake)
    assert srrt.narrow_nodes(None) is not None and calls == [srrt.SEARCH_MARGIN, srrt.NARROW_MARGIN]
    calls.clear()
    monkeypatch.setattr(srrt, "rrt_nodes", lambda p, rounds=None, extra=0: calls.append(extra) or np.ones((2, 3)))
    assert srrt.narrow_nodes(None)[0, 0] == 1.0 and len(calls) == 1


def test_a_detour_only_open_at_a_joint_limit_is_found():
    """A plate across the swing of joint 1 that the arm clears by 1 mm only with joint 2 at its
    upper limit (2 mm below it, it is blocked): a passage of measure zero to uniform sampling
    (without the box's faces, 5 of these 8 seeds found nothing in 20,000 rounds). Each seed
    finds it within 2,000 rounds, and its path is certified: every fine sample keeps the
    margins."""
    robot = get_robot("puma560")
    home = robot.home.copy()
    lower, upper = home.copy(), home.copy()  # two joints free, the others fixed at home
    lower[:2] = -1.0, home[1] - 0.3
    upper[:2] = 1.0, home[1] + 0.6
    margins = Margins(0.02, 0.01, 0.005)
    m = np.array([margins.obstacle, margins.floor, margins.self])

    def plate(h):
        return CollisionModel.make(robot, [Obstacle.make("box", [0.55, 0.0, h / 2], [0.35, 0.01, h / 2])])

    def swing_slack(model, q1):
        q = np.tile(home, (801, 1))
        q[:, 0], q[:, 1] = np.linspace(-1.0, 1.0, 801), q1
        return model.slack(q, margins).min()

    lo, hi = 0.1, 2.0
    for _ in range(50):  # the plate's top where the swing at the limit keeps 1 mm of slack
        h = 0.5 * (lo + hi)
        lo, hi = (h, hi) if swing_slack(plate(h), upper[1]) > 0.001 else (lo, h)
    model = plate(lo)
    assert swing_slack(model, upper[1] - 0.002) < 0.0 < swing_slack(model, upper[1])
    q_a, q_b = home.copy(), home.copy()
    q_a[:2], q_b[:2] = (-0.9, lower[1]), (0.9, lower[1])
    t = np.linspace(0.0, 1.0, 400)[:, None]
    for seed in range(8):
        nodes, rounds = krrt.rrt_connect(
            robot.chain, model.kernel_world, q_a, q_b, lower, upper, model.lever, model.part_lever,
            m, float(margins.obstacle), 0.2, 8000, 2000, 50, seed,
        )  # fmt: skip
        assert len(nodes) and rounds <= 2000, seed
        fine = np.concatenate([a + t * (b - a) for a, b in zip(nodes[:-1], nodes[1:], strict=True)])
        assert model.slack(fine, margins).min() >= -krrt.MIN_STEP
