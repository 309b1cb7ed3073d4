"""``rrt``: a certified-free joint path by the compiled RRT-Connect with shortcutting
(:mod:`planners.kernels.rrt`), its nodes the via points. Also the first stage of ``pso``."""

from __future__ import annotations

import numpy as np

from planners.kernels import as_input
from planners.kernels import rrt as krrt
from planners.search.base import SEARCH_MARGIN, SegmentSearch, register

STEP = 0.2  # [m of motion bound] the RRT's extension
NODES = 8000  # per tree
ROUNDS = 20_000  # narrow passages (reaching into a shelf) take thousands
# Random shortcut attempts on the path found. The swarm that follows (planners.search.pso) moves
# the via points anyway: measured on seeds 31 and 41's families (144 scenes), 50 attempts
# instead of 200 planned 8 % and 10 % faster in all (the RRT-Connect 3.7 -> 2.7 s on seed 41),
# with the avoiding paths' tool length -0.4 % and +0.1 % on average (p90 +1.4 % / +2.3 %) and
# their motion time -0.5 % (seed 31).
SHORTCUTS = 50
# [m] the extra clearance of the second try, where the search margin leaves no path. Measured on
# seeds 31 and 41's families: 4 of the 5 segments whose RRT-Connect failed at 5 mm (all shelf
# scenes) had a path at 1 mm, found in 0.2-0.5 s, where the swarm alone took 0.2-4.2 s.
NARROW_MARGIN = 0.001
# Rounds of the first try, at the search margin: a passage it needs more rounds for is narrow,
# and the second try searches it with NARROW_MARGIN instead (a superset of the free space, with
# ROUNDS). Measured on seeds 31, 41, 51 and 61's families (733 searches): half the successes took
# 15 rounds or fewer, 11 took more than 2,000, and the 10 failures (20,000 rounds each) were 4.4
# of the searches' 11.5 s; with 2,000 first rounds planning took 3 % and 9 % less on seeds 31 and
# 41 (p98 1.61 -> 0.90 s on 41), the paths' length and motion time the same on average.
FIRST_ROUNDS = 2000


def rrt_nodes(problem: SegmentSearch, rounds: int | None = None,
              extra: float = SEARCH_MARGIN) -> np.ndarray | None:  # fmt: skip
    """Nodes (k, n) from q_a to q_b of a path certified free with ``extra`` [m] more than the
    margins (where an end has less: half its slack more), or None where none was found in
    ``rounds`` (default ROUNDS)."""
    robot, coarse = problem.robot, problem.coarse
    wider = coarse.widened(extra)
    ends = np.stack([problem.q_a, problem.q_b])
    if np.any(wider.slack(ends) < krrt.MIN_SLACK):
        # The ends themselves must be free; the path between them still keeps some extra
        # clearance, or it grazes the margin and the dense check of the final trajectory (exact
        # distances, every millisecond) finds it a hair inside.
        extra = 0.5 * float(coarse.slack(ends).min())
        wider = coarse.widened(extra) if extra > 0.0 else coarse
    seed = int(np.random.default_rng([problem.scenario.planner.seed, problem.k]).integers(2**62))
    nodes, _ = krrt.rrt_connect(
        robot.chain, coarse.world.kernel_world, as_input(problem.q_a), as_input(problem.q_b),
        robot.lower, robot.upper, coarse.world.lever, coarse.world.part_lever, wider.margin_array,
        float(wider.margins.obstacle), STEP, NODES, ROUNDS if rounds is None else rounds,
        SHORTCUTS, seed,
    )  # fmt: skip
    return nodes if len(nodes) else None


def narrow_nodes(problem: SegmentSearch) -> np.ndarray | None:
    """:func:`rrt_nodes` in FIRST_ROUNDS rounds (at most ROUNDS), and where it finds nothing,
    again with NARROW_MARGIN of extra clearance in ROUNDS: a passage narrower than the search
    margin (the final trajectory is checked at the margins themselves)."""
    nodes = rrt_nodes(problem, rounds=min(FIRST_ROUNDS, ROUNDS))  # ROUNDS caps every try
    return nodes if nodes is not None else rrt_nodes(problem, extra=NARROW_MARGIN)


@register
class RRT:
    """The compiled RRT-Connect's shortcut path, timed (module docstring)."""

    name = "rrt"

    def available(self) -> str | None:
        return None

    def search(self, problem: SegmentSearch):
        nodes = narrow_nodes(problem)
        if nodes is not None:
            if len(nodes) == 2:  # the straight line is free: time it through its midpoint
                nodes = problem.straight_line()
            traj = problem.timed(nodes)
            if traj is not None:
                return traj, nodes[1:-1]
        raise problem.failure(f"from the RRT-Connect ({ROUNDS} rounds)")
