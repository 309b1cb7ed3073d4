import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def demo_plans():
    """Both demo scenarios planned once for the whole session: name -> (scenario, PlanResult)."""
    from planners.paths import plan
    from planners.scenario import demo_scenarios, load_scenario

    out = {}
    for path in demo_scenarios():
        scenario = load_scenario(path)
        out[scenario.name] = (scenario, plan(scenario))
    return out


@pytest.fixture(scope="session")
def demo_sims(demo_plans):
    """Both paths of both demos simulated once: name -> (scenario, PlanResult, model, sims)."""
    import mujoco

    from sim.scene import scene_xml
    from sim.simulate import Simulator

    out = {}
    for name, (scenario, result) in demo_plans.items():
        model = mujoco.MjModel.from_xml_string(scene_xml(scenario.robot, scenario.obstacles))
        simulator = Simulator(model, scenario.robot)
        sims = {p: simulator.run(getattr(result, p).trajectory) for p in ("shortest", "obstacle")}
        out[name] = (scenario, result, model, sims)
    return out
