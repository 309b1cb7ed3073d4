"""Compiling (or loading) every kernel a run needs before the run, in groups that worker
processes take in different orders.

A first run on a machine compiles the kernels (numba, cached on disk afterwards). Workers that
start together (``armsim run``'s, a sweep's) would each compile the same kernels; the kernels'
cross-process lock (:func:`planners.kernels.kernel`) makes one compile while the others wait,
and :func:`warm` gives each worker its own group to start with, so that they compile
different kernels at the same time. Each group calls the kernels through the same doors a run
does, on a small fixed problem, so it compiles exactly the signatures a run needs (a test
plans after :func:`warm` and sees no compilation). Where the kernels are cached, warming only
loads them, which the run would do anyway.
"""

from __future__ import annotations

import numpy as np

# Compile seconds of each group, each after the groups before it in this order (measured in one
# process on an empty cache, two runs, 2026-12-24, after the callees' own machine code was no
# longer built: the RRT-Connect compiles most of the world query as its callees; the world group
# is the search's fitness, planners.kernels.polyline, and the rest of the query). Workers that
# start together are dealt the groups longest first, each to the least loaded (:func:`deal`):
# the demos' two get the RRT-Connect, the dense checks and the rest of the world query (13.8 s),
# and the line tracker, IK, the renderer's filter and the stopping quintics (13.7 s).
COMPILE_S = {"rrt": 8.7, "ik": 5.7, "line": 6.5, "world": 2.4, "minima": 2.7, "timing": 0.7,
             "continuous": 1.4, "optimal": 1.8}  # fmt: skip
GROUPS = tuple(COMPILE_S)


def _robot():
    from planners.robot_files import get_robot

    return get_robot("puma560")


def _ik() -> None:
    """The waypoints' IK, single and batched (a target written out: the batched forward
    kinematics is the line group's, which a joint-mode run does not need)."""
    from planners.ik import POSITION_ONLY, solve_ik, solve_ik_batch

    robot = _robot()
    target = np.array([[0.0, 0.0, 1.0, 0.5], [0.0, -1.0, 0.0, 0.1], [1.0, 0.0, 0.0, 0.4],
                       [0.0, 0.0, 0.0, 1.0]])  # fmt: skip
    solve_ik(robot, target, q0=robot.home, seed=0)
    solve_ik_batch(robot, target[None], weights=POSITION_ONLY, seed=0)


def _world_model():
    """A Puma among one obstacle of each shape, three configurations and zero margins."""
    from planners.collision import CollisionModel, Margins
    from planners.geometry import Obstacle

    robot = _robot()
    obstacles = [
        Obstacle.make("sphere", [0.5, 0.0, 0.5], [0.05]),
        Obstacle.make("box", [0.0, 0.5, 0.5], [0.05, 0.05, 0.05]),
        Obstacle.make("capsule", [-0.5, 0.0, 0.5], [0.03, 0.05]),
        Obstacle.make("cylinder", [0.0, -0.5, 0.5], [0.03, 0.05]),
    ]
    return CollisionModel.make(robot, obstacles), np.tile(robot.home, (3, 1)), Margins()


def _world() -> None:
    world, q, margins = _world_model()
    world.world(q)
    world.slack_and_tool(q, margins)
    world.tool_positions(q)
    # The via-point search's fitness (planners.search.pso.polyline_fitness): one via point.
    world.polyline_fitness(
        q[0], q[2], q[1:2], np.zeros(1), np.zeros(1), np.full(1, np.inf), np.arange(3),
        (10.0, 1000.0), margins, 0.02,
    )  # fmt: skip


def _minima() -> None:
    """The dense checks (:meth:`planners.collision.CollisionModel.minima`), both modes."""
    world, q, margins = _world_model()
    world.minima(q, np.zeros(3, dtype=np.int64), 1)
    world.minima(q, margins=margins)


def _line() -> None:
    from planners.ik import POSITION_ONLY, default_weights
    from planners.kinematics import fkine
    from planners.path import track_cartesian_line
    from planners.timing import path_time_law

    robot = _robot()
    q = robot.home
    end = fkine(robot, q + 0.05)
    for weights in (default_weights(robot), POSITION_ONLY):
        path = track_cartesian_line(robot, q, end, weights=weights)
    # The line's time laws (planners.timing): its quintics in a path coordinate, checked by the
    # limit ratio in one compiled pass (past the quintic's gate: the optimal group's).
    path_time_law(path, robot.limits)


def _nodes():
    robot = _robot()
    return robot, np.stack([robot.home, robot.home + 0.2, robot.home + 0.3])


def _timing() -> None:
    """Quintics that stop at their ends, and the simulator's reference torque."""
    from planners.dynamics import inverse_dynamics
    from planners.trajectory import joint_trajectory

    robot, nodes = _nodes()
    joint_trajectory(nodes, robot.limits, via="stop", dt=0.001, joint_limits=robot.qlim)
    q = nodes[:2]
    inverse_dynamics(robot, q, q, q)  # (its chain's frames)


def _continuous() -> None:
    """Quintics through their via points (``via = "continuous"``): the tightest duration with
    given end velocities, and its exact peaks."""
    from planners.trajectory import joint_trajectory

    robot, nodes = _nodes()
    joint_trajectory(nodes, robot.limits, via="continuous", dt=0.001, joint_limits=robot.qlim)


def _optimal() -> None:
    """The time-optimal law's kernels: every segment's under ``[timing] method =
    "time_optimal"``, and under the quintic a Cartesian line's past the quintic's gate (with the
    quintic in the optimal law's time). Not warmed for a quintic run: none of the demos' lines
    needs it; where a line does (on 12 of 20 of seed 9797's wall scenes for the ViperX), it
    compiles when it comes."""
    from planners.path import JointLine
    from planners.timing import QuinticOptimalLaw, time_optimal_law

    robot = _robot()
    law = time_optimal_law(JointLine(robot.home, robot.home + 0.2), robot.limits)
    QuinticOptimalLaw(law, 2.0 * law.duration)(np.zeros(1))


def _rrt() -> None:
    """The compiled RRT-Connect (the ``pso`` search's first stage and the ``rrt`` method) on
    a segment blocked by a sphere, through :func:`planners.search.rrt.rrt_nodes`."""
    from planners.plan import validity_of
    from planners.scenario import scenario_from_dict
    from planners.search import SegmentSearch
    from planners.search.rrt import rrt_nodes

    table = {
        "name": "warmup",
        "robot": "puma560",
        "waypoints": [{"position": [0.5, -0.3, 0.4]}, {"position": [0.5, 0.3, 0.4]}],
        "obstacles": [{"shape": "sphere", "position": [0.5, 0.0, 0.4], "size": [0.08]}],
    }
    scenario = scenario_from_dict(table, source="warmup")
    validity = validity_of(scenario)
    q_a = scenario.robot.home
    q_b = q_a + np.where(np.arange(scenario.robot.n) == 0, 0.6, 0.0)
    problem = SegmentSearch(scenario, validity, validity.coarse(20), q_a, q_b, 0)
    rrt_nodes(problem, rounds=50)


_RUN = {"ik": _ik, "world": _world, "minima": _minima, "line": _line, "timing": _timing,
        "continuous": _continuous, "rrt": _rrt, "optimal": _optimal}  # fmt: skip


def deal(groups, workers: int, seconds=COMPILE_S) -> list[list[str]]:
    """``groups`` dealt to ``workers`` workers, longest compile first (``seconds``, default
    COMPILE_S; ties in GROUPS order), each to the least loaded so far (the first among equals):
    a list of groups per worker."""
    own: list[list[str]] = [[] for _ in range(max(1, workers))]
    load = [0.0] * len(own)
    rank = {g: k for k, g in enumerate(GROUPS)}
    for group in sorted(set(groups), key=lambda g: (-seconds[g], rank.get(g, len(rank)), g)):
        w = min(range(len(own)), key=lambda i: load[i])
        own[w].append(group)
        load[w] += seconds[group]
    return own


def warm(groups=GROUPS, worker: int = 0, workers: int = 1, extra=None) -> None:
    """Compile or load the kernels of ``groups`` (of :data:`GROUPS`, or of ``extra``: kernels
    outside this package, ``{name: (compile seconds, function that compiles them)}``, as the
    renderer's). Worker ``worker`` of ``workers`` started together takes its own groups
    (:func:`deal`) first, then the rest, so that on a first run they compile different kernels
    at once."""
    extra = dict(extra or {})
    seconds = {**COMPILE_S, **{name: s for name, (s, _) in extra.items()}}
    run = {**_RUN, **{name: fn for name, (_, fn) in extra.items()}}
    own = deal(groups, workers, seconds)[worker % max(1, workers)]
    rest = [g for g in deal(groups, 1, seconds)[0] if g not in own]
    for group in own + rest:
        run[group]()
