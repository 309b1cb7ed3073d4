"""Every choice a scenario, the CLI or a suite offers, and every planner default, in one place:
the scenario reader, the generator, the CLI's help and the README are written from these.
(The planner methods are listed once too: their registry, :data:`planners.search.METHODS`.)"""

from __future__ import annotations

from dataclasses import dataclass

INTERPOLATIONS = ("cartesian", "joint")  # straight tool lines (IK per point), or joint lines
VIAS = ("stop", "continuous")  # rest at every waypoint, or move through it
ORDERS = ("given", "shortest")  # the waypoints' visiting order
TIMING_METHODS = ("quintic", "time_optimal")  # the paper's, or TOPP-RA's
# Obstacle shapes (MuJoCo geom semantics) and how many size values each takes.
SHAPE_SIZES = {"sphere": 1, "box": 3, "capsule": 2, "cylinder": 2}
SHAPES = tuple(SHAPE_SIZES)
SIZE_FORMS = {"sphere": "[r]", "box": "[hx, hy, hz]", "capsule": "[r, half_length]",
              "cylinder": "[r, half_length]"}  # fmt: skip
FAMILIES = ("path", "clutter", "wall", "shelf", "pose", "low")  # armsim generate --family
ANTIALIAS = ("fxaa", "msaa", "none")  # armsim run --antialias: the videos' edge smoothing


@dataclass(frozen=True)
class PlannerSettings:
    """A scenario's ``[planner]`` table, with its defaults.

    ``clearance`` [m] every arm capsule keeps from every obstacle, ``floor_margin`` [m] from
    the floor, ``self_margin`` [m] between link capsules that can collide, ``joint_margin``
    [rad] from every joint limit (the servos lag their reference by a few mrad, so a plan
    that rides on a limit would drive the simulated arm into it); ``method``: the via-point
    search (:data:`planners.search.METHODS`); ``seed``, ``particles`` and ``iterations`` of
    its swarm; ``max_via_points`` per segment for the swarm."""

    clearance: float = 0.02
    floor_margin: float = 0.01
    self_margin: float = 0.01
    joint_margin: float = 0.01
    method: str = "pso"
    seed: int = 0
    particles: int = 40
    iterations: int = 200
    max_via_points: int = 2
