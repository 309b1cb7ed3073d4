"""The avoiding path's via-point search: one protocol, several methods.

A blocked segment of the shortest path (one that comes closer than a margin to something, or
leaves the joint range) is replaced by a detour through joint-space via points. The search
that finds them is a :class:`Method`: given a :class:`SegmentSearch` (the segment's ends, the
world's validity, the scenario's settings) it returns a free trajectory and its via points,
or None. The methods, in the registry :data:`METHODS` (``planner.method`` of a scenario):

* ``pso`` (default): the paper's PSO via-point search, started from a certified RRT-Connect
  path (:mod:`planners.search.pso`);
* ``rrt``: that RRT-Connect path alone, shortcut (:mod:`planners.search.rrt`);
* ``swarm``: the paper's swarm alone, without the RRT-Connect (:mod:`planners.search.pso`);
* ``rrtconnect``: OMPL's RRTConnect plus path simplification, the field's baseline
  (:mod:`planners.search.ompl`; ``pip install -e '.[ompl]'``).

Adding a method is adding a file: a class with ``name``, ``available()`` and ``search()``,
decorated with :func:`planners.search.base.register` and imported below (README: "how to add a
planner").
"""

from planners.search import ompl, pso, rrt  # noqa: F401  (each registers its method)
from planners.search.base import (
    METHODS,
    SEARCH_MARGIN,
    Method,
    SegmentSearch,
    method,
    method_names,
    register,
)

__all__ = ["METHODS", "SEARCH_MARGIN", "Method", "SegmentSearch", "method", "method_names",
           "register"]  # fmt: skip
