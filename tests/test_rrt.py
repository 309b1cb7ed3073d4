"""The compiled RRT-Connect's certified lines (planners.kernels.rrt.certified) against the
world query on fine samples of the same lines."""

import numpy as np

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


def test_certified_lines_are_free_and_free_lines_are_certified():
    """A line it certifies keeps its slack on 2,000 samples (to within MIN_STEP, below which it
    samples); a line whose every sample has slack is certified; and what it rejects has a
    sample without slack."""
    robot = get_robot("puma560")
    model = CollisionModel.make(robot, _clutter())
    margins = Margins(0.02, 0.01, 0.005)
    m = np.array([margins.obstacle, margins.floor, margins.self])
    n = robot.n
    work = kworld.scratch(n, model.kernel_world.cap_frame.shape[0], len(model.obstacles))
    line = np.empty((1, n))
    rng = np.random.default_rng(21)
    t = np.linspace(0.0, 1.0, 2000)
    kinds = {"certified": 0, "rejected": 0}
    for _ in range(300):
        a = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1])
        b = a + rng.normal(0.0, 0.4, n)
        fine = model.slack(a + t[:, None] * (b - a), margins).min()
        ok = krrt.certified(robot.chain, model.kernel_world, a, b, model.lever, m,
                            float(margins.obstacle), line, work)  # fmt: skip
        if ok:
            assert fine >= -krrt.MIN_STEP
            kinds["certified"] += 1
        else:
            assert fine < 1e-3
            kinds["rejected"] += 1
        if fine > 1e-4:
            assert ok
    assert min(kinds.values()) > 30, kinds
