import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planners import PlanningError, fkine, get_robot
from planners.plan import plan, validity_of
from planners.scenario import demo_scenarios, load_scenario, scenario_from_dict
from planners.shortest import visiting_order


@pytest.fixture(params=["puma_shelf", "vx300_table"])
def demo(request, demo_plans):
    return demo_plans[request.param]


def test_demo_shortest_collides_obstacle_path_clears(demo):
    scenario, result = demo
    assert result.shortest.min_clearance < 0  # the point of the demo
    assert result.avoiding.min_clearance >= scenario.planner.clearance
    every = validity_of(scenario).distances(result.avoiding.dense.q)  # every sample, measured
    assert np.all(every.obstacle >= scenario.planner.clearance)
    assert every.obstacle.min() == result.avoiding.min_clearance
    assert result.length_overhead > 1.0
    assert len(result.shortest.segment_durations) == len(result.avoiding.segment_durations) == 4
    assert result.shortest.total_time == pytest.approx(result.shortest.segment_durations.sum())
    # Segments that did not collide are kept as they were.
    for k in range(4):
        if result.shortest.segment_clearance[k] >= scenario.planner.clearance:
            assert len(result.avoiding.via_points[k]) == 0
            assert result.avoiding.segment_durations[k] == pytest.approx(
                result.shortest.segment_durations[k], rel=1e-12
            )
        else:
            assert len(result.avoiding.via_points[k]) >= 1


def test_demo_waypoints_reached(demo):
    scenario, result = demo
    for path in (result.shortest, result.avoiding):
        q_at, _, _ = path.trajectory.at(path.trajectory.node_times[path.waypoint_index])
        ee = fkine(scenario.robot, q_at)[:, :3, 3]
        for wp in scenario.waypoints:
            assert np.min(np.linalg.norm(ee - wp.position, axis=1)) < 1e-6


def test_dense_sampling_is_dense(demo):
    scenario, result = demo
    dense = result.avoiding.dense
    assert np.max(np.diff(dense.t)) <= 0.001 + 1e-12
    assert np.max(np.linalg.norm(np.diff(dense.ee, axis=0), axis=1)) <= 0.005 + 1e-9


def test_deterministic(demo_plans):
    path = next(p for p in demo_scenarios() if p.stem == "vx300_table")
    a = demo_plans["vx300_table"][1]
    b = plan(load_scenario(path))
    assert np.array_equal(a.avoiding.trajectory.q, b.avoiding.trajectory.q)
    assert a.avoiding.ee_path_length == b.avoiding.ee_path_length


def _two_point(robot="vx300", **extra):
    data = {
        "name": "t",
        "robot": robot,
        "interpolation": "joint",
        "waypoints": [{"position": [0.35, -0.2, 0.2]}, {"position": [0.35, 0.2, 0.2]}],
        "planner": {"particles": 20, "iterations": 60, "clearance": 0.01},
    }
    data.update(extra)
    return scenario_from_dict(data, source="t.toml")


def test_waypoint_in_collision_reported_before_search():
    sc = _two_point(obstacles=[{"shape": "sphere", "position": [0.35, 0.2, 0.2], "size": [0.05]}])
    with pytest.raises(
        PlanningError, match=r"waypoint 2 at \[0.35, 0.2, 0.2\] is in collision.*obstacle_0"
    ):
        plan(sc)


def test_waypoint_beyond_reach_rejected_before_ik():
    sc = _two_point(waypoints=[{"position": [0.35, -0.2, 0.2]}, {"position": [2.0, 0.0, 0.2]}])
    with pytest.raises(PlanningError, match=r"waypoint 2 .* out of reach .* beyond 0.9\d* m"):
        plan(sc)


def test_unreachable_waypoint_within_the_reach_bound_named():
    # Inside the reach sphere's bound but not reachable with this orientation by a 5-DOF arm:
    # IK runs and reports its (finite) best error.
    sc = _two_point(
        waypoints=[
            {"position": [0.35, -0.2, 0.2]},
            {"position": [0.35, 0.2, 0.2], "rpy": [1.2, 0.3, 0.0]},
        ]
    )
    with pytest.raises(PlanningError, match=r"waypoint 2 .* is unreachable .* best IK error \d"):
        plan(sc)


def test_search_that_fails_raises_naming_the_segment(monkeypatch):
    # A search starved of RRT rounds, particles and iterations does not get round the ball (for
    # this seed: a 2-particle swarm still finds a detour by luck for some): it must say so
    # (naming the segment and the best clearance), never hand back a colliding path.
    import planners.search.rrt

    monkeypatch.setattr(planners.search.rrt, "ROUNDS", 0)
    sc = _two_point(
        obstacles=[{"shape": "sphere", "position": [0.35, 0.0, 0.2], "size": [0.12]}],
        planner={
            "particles": 2,
            "iterations": 1,
            "clearance": 0.01,
            "max_via_points": 1,
            "seed": 1,
        },
    )
    with pytest.raises(
        PlanningError,
        match=r"segment 1 \(waypoint 1 -> 2\).*best one found has link\d -?\d.* from obstacle_0",
    ):
        plan(sc)


def test_order_shortest():
    data = {
        "name": "t",
        "robot": "puma560",
        "order": "shortest",
        "waypoints": [
            {"position": [0, 0, 0]},
            {"position": [3, 0, 0]},
            {"position": [1, 0, 0]},
            {"position": [2, 0, 0]},
            {"position": [4, 0, 0]},
        ],
    }
    assert visiting_order(scenario_from_dict(data)) == (0, 2, 3, 1, 4)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.25, 0.75), st.floats(0.03, 0.06), st.integers(0, 2**16))
def test_property_clear_path_or_planning_error(frac, radius, seed):
    robot = get_robot("vx300")
    a, b = np.array([0.35, -0.2, 0.2]), np.array([0.35, 0.2, 0.2])
    centre = a + frac * (b - a)
    sc = _two_point(
        obstacles=[{"shape": "sphere", "position": centre.tolist(), "size": [radius]}],
        planner={"particles": 20, "iterations": 60, "clearance": 0.01, "seed": seed},
    )
    try:
        result = plan(sc)
    except PlanningError:
        # A small ball across an open line has an obvious detour over it: that must be found.
        assert radius >= 0.045
        return
    assert np.all(validity_of(sc).distances(result.avoiding.dense.q).obstacle >= 0.01)
    lo, hi = robot.qlim.T
    assert np.all((result.avoiding.dense.q >= lo - 1e-9) & (result.avoiding.dense.q <= hi + 1e-9))


def test_obstacle_path_robust_to_the_seed(demo_plans):
    scenario, reference = demo_plans["vx300_table"]
    lengths = [reference.avoiding.ee_path_length]
    for seed in (1, 2):
        result = plan(scenario.with_seed(seed))
        assert result.avoiding.min_clearance >= scenario.planner.clearance
        # The same poses (the 5-DOF arm's wrist roll about the approach axis is free, so the
        # joints themselves may differ there), and the same shortest path length.
        np.testing.assert_allclose(
            fkine(scenario.robot, result.shortest.q_waypoints)[:, :3, 3],
            fkine(scenario.robot, reference.shortest.q_waypoints)[:, :3, 3],
            atol=1e-6,
        )
        assert result.shortest.ee_path_length == pytest.approx(
            reference.shortest.ee_path_length, rel=1e-6
        )
        lengths.append(result.avoiding.ee_path_length)
    assert max(lengths) / min(lengths) < 1.1, lengths


def test_waypoint_ik_takes_the_nearest_turn_only_on_joints_that_turn_twice():
    """A UR5e (+-2 pi joints, as planned: narrowed by the joint margin) moves a joint by a
    whole turn towards the previous waypoint's value; the Puma's 532 deg wrist never moves."""
    from planners.shortest import nearest_turn

    ur5e = get_robot("ur5e").with_joint_margin(0.01)
    q = np.array([1.25, -0.05, 0.13, 2.7, -1.77, 0.0])
    turned = nearest_turn(ur5e, q, np.array([3.98, 0.03, -0.94, -0.9, -5.55, 0.0]))
    np.testing.assert_allclose(turned, [1.25, -0.05, 0.13, 2.7 - 2 * np.pi, -1.77, 0.0])
    np.testing.assert_array_equal(fkine(ur5e, turned), fkine(ur5e, turned))
    assert np.abs(fkine(ur5e, turned) - fkine(ur5e, q)).max() < 1e-12  # the same pose
    puma = get_robot("puma560").with_joint_margin(0.01)
    q = np.array([0.0, 0.5, 0.0, 0.0, 0.0, 3.5])
    np.testing.assert_array_equal(nearest_turn(puma, q, np.array([0, 0.5, 0, 0, 0, -2.5])), q)


@pytest.mark.parametrize("interpolation, via", [("cartesian", "stop"), ("cartesian", "continuous"),
                                                ("joint", "continuous")])  # fmt: skip
def test_with_nothing_blocked_the_avoiding_path_is_the_shortest_measured_once(interpolation, via):
    """A scene whose shortest path keeps every margin: the avoiding path is that path, its
    measures taken over (not measured again), and they are what measuring it anew gives. Also
    where the shortest path rests where the scenario asked for continuous via points (its
    Cartesian lines rest at the waypoints): joined anew it is the same samples."""
    from dataclasses import replace

    from planners.plan import summarise
    from planners.trajectory import concatenate, unsampled
    from planners.validity import DENSE_DT

    sc = replace(load_scenario(demo_scenarios()[0]), obstacles=(), interpolation=interpolation, via=via)
    result = plan(sc)
    short, avoid = result.shortest, result.avoiding
    assert avoid.name == "avoiding" and short.name == "shortest"
    assert avoid.trajectory is short.trajectory and all(len(v) == 0 for v in avoid.via_points)
    # The path joined anew from its kept segments, and measured: the same bits.
    tr = short.trajectory
    pieces = [unsampled([seg], tr.nodes[k : k + 2], DENSE_DT, tr.kind, "stop")
              for k, seg in enumerate(tr.segments)]  # fmt: skip
    joined = concatenate(pieces, via=sc.via)
    assert np.array_equal(joined.q, tr.q) and np.array_equal(joined.t, tr.t)
    robot = sc.robot.with_joint_margin(sc.planner.joint_margin)
    anew = summarise("avoiding", validity_of(replace(sc, robot=robot)), joined, tr.nodes,
                     list(avoid.via_points))  # fmt: skip
    assert anew.min_clearance == avoid.min_clearance
    assert anew.ee_path_length == avoid.ee_path_length
    assert np.array_equal(anew.segment_clearance, avoid.segment_clearance)
