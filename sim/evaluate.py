"""One scenario planned and simulated, nothing written: the run's core that ``armsim run``,
sweeps and tests share (:func:`evaluate`)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco

from planners.plan import PATH_NAMES, PlanResult, plan
from planners.scenario import Scenario
from sim.metrics import scenario_metrics
from sim.scene import compile_scene, scene_xml
from sim.simulate import SimResult, Simulator


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One scenario planned and simulated: the plan, the scene XML and its compiled model,
    both paths' simulations (by path name) and wall times [s] (``planning``,
    ``simulation``)."""

    result: PlanResult
    xml: str
    model: mujoco.MjModel
    sims: dict[str, SimResult]
    timing: dict[str, float]

    def metrics(self, study=None, extra_timing: dict | None = None) -> dict:
        """``metrics.json``'s content (README: metrics schema); ``study``: the pure-PSO IK
        study (:func:`planners.plan.pure_pso_study`), ``extra_timing``: more wall times."""
        return scenario_metrics(
            self.result, self.sims, study, {**self.timing, **(extra_timing or {})}
        )


def evaluate(scenario: Scenario) -> Evaluation:
    """Plan both paths and simulate them in the scene they were planned for."""
    timing = {}
    # The scene first: physics MuJoCo cannot build is refused before any planning.
    focus = [wp.position for wp in scenario.waypoints]  # the overview camera frames them too
    xml = scene_xml(scenario.robot, scenario.obstacles, focus)
    model = compile_scene(xml, scenario.robot)  # the model simulated is the file written
    t0 = time.perf_counter()
    result = plan(scenario)
    timing["planning"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulator = Simulator(model, scenario.robot)
    sims: dict[str, SimResult] = {}
    for name in PATH_NAMES:
        trajectory = result.path(name).trajectory
        # Nothing blocked: the avoiding path is the shortest path (the same trajectory), and
        # simulating it again would give the same bits.
        same = [sims[other] for other in sims if result.path(other).trajectory is trajectory]
        sims[name] = same[0] if same else simulator.run(trajectory)
    timing["simulation"] = time.perf_counter() - t0
    return Evaluation(result, xml, model, sims, timing)
