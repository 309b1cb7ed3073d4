"""The ``pso`` via-point search (planners.search.pso): what it tries, in which order, and when
it stops; and ``swarm``, the paper's swarm alone."""

import numpy as np
import pytest

import planners.search.pso as spso
from planners.errors import PlanningError
from planners.plan import validity_of
from planners.scenario import scenario_from_dict
from planners.search import METHODS, SegmentSearch


def _problem(obstacles):
    """Segment 1 of a Puma scenario, from home to home with joint 1 turned by 0.6 rad."""
    table = {
        "name": "search",
        "robot": "puma560",
        "waypoints": [{"position": [0.5, -0.3, 0.4]}, {"position": [0.5, 0.3, 0.4]}],
        "obstacles": obstacles,
    }
    scenario = scenario_from_dict(table, source="search.toml")
    validity = validity_of(scenario)
    q_a = scenario.robot.home
    q_b = q_a + np.where(np.arange(scenario.robot.n) == 0, 0.6, 0.0)
    return SegmentSearch(scenario, validity, validity.coarse(20), q_a, q_b, 0)


def _blocked_problem():
    """The segment with a sphere on the straight joint line's tool path."""
    from planners.kinematics import fkine

    problem = _problem([])
    middle = fkine(problem.robot, 0.5 * (problem.q_a + problem.q_b))[:3, 3]
    return _problem([{"shape": "sphere", "position": middle.tolist(), "size": [0.06]}])


def _never(*args, **kwargs):
    raise AssertionError("not to be called")


def test_where_the_rrt_finds_no_path_the_segment_fails_at_once_naming_what_blocks_it(monkeypatch):
    """The RRT-Connect found nothing in both its tries: no swarm alone (it searches a smaller
    space, and found none of 8 such segments on 960 unseen scenes), and the message names the
    RRT-Connect and what blocks the straight joint line."""
    problem = _blocked_problem()
    monkeypatch.setattr(spso, "narrow_nodes", lambda p: None)
    monkeypatch.setattr(spso, "swarm_alone", _never)
    with pytest.raises(PlanningError) as err:
        METHODS["pso"].search(problem)
    message = str(err.value)
    assert "segment 1 (waypoint 1 -> 2) from the RRT-Connect" in message
    assert f"{spso.FIRST_ROUNDS} + {spso.ROUNDS} rounds" in message
    assert "obstacle_0" in message and "nowhere near free" not in message


def test_where_the_rrt_finds_no_path_but_the_straight_joint_line_is_free_it_is_taken(monkeypatch):
    """Free space without the RRT's extra clearance: the straight joint line, timed and checked
    as every avoiding path is, through its midpoint."""
    problem = _problem([])
    monkeypatch.setattr(spso, "narrow_nodes", lambda p: None)
    monkeypatch.setattr(spso, "swarm_alone", _never)
    traj, vias = METHODS["pso"].search(problem)
    np.testing.assert_allclose(vias, 0.5 * (problem.q_a + problem.q_b)[None])
    assert problem.validity.free(traj).free


def test_where_the_rrt_path_does_not_time_free_the_swarm_searches_alone(monkeypatch):
    problem = _blocked_problem()
    nodes = np.stack([problem.q_a, problem.q_b])
    answer = object()
    monkeypatch.setattr(spso, "narrow_nodes", lambda p: nodes)
    monkeypatch.setattr(spso, "seeded", lambda p, n: None if n is nodes else _never())
    monkeypatch.setattr(spso, "swarm_alone", lambda p: answer)
    assert METHODS["pso"].search(problem) is answer
    monkeypatch.setattr(spso, "swarm_alone", lambda p: None)
    with pytest.raises(PlanningError, match="with up to 2 via points"):
        METHODS["pso"].search(problem)


def test_the_swarm_method_finds_a_free_detour_without_the_rrt(monkeypatch):
    """``planner.method = "swarm"``: the paper's search alone plans the blocked segment; its
    trajectory keeps every margin at every dense sample."""
    problem = _blocked_problem()
    assert problem.timed(problem.straight_line()) is None  # the straight joint line is blocked
    monkeypatch.setattr(spso, "narrow_nodes", _never)
    traj, vias = METHODS["swarm"].search(problem)
    assert vias.shape[1] == problem.robot.n and problem.validity.free(traj).free



def test_the_polish_takes_any_swarm_size_the_scenario_allows():
    """The polish starts at most its own particles near the RRT's path, whatever
    ``planner.particles`` is (a quarter of it, up to the polish's 12): 80 particles used to ask
    for 20 starts and fail with a PSOError."""
    from dataclasses import replace

    problem = _blocked_problem()
    nodes = spso.narrow_nodes(problem)
    assert nodes is not None and len(nodes) > 2
    for particles in (2, 40, 80, 10_000):
        scenario = replace(problem.scenario, planner=replace(problem.scenario.planner, particles=particles))
        found = spso.seeded(replace(problem, scenario=scenario), nodes)
        assert found is not None and problem.validity.free(found[0]).free, particles
