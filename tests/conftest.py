import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

# Property tests draw the same examples on every run (CI must not pass or fail by the draw);
# ``pytest --hypothesis-profile=explore`` draws fresh ones to hunt for new counterexamples,
# and any it finds belong in the test as an ``@example``.
settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


def plan_demos() -> dict:
    """Both demo scenarios planned: name -> (scenario, PlanResult). A plain function, so the
    golden-update script uses exactly what the fixtures use."""
    from planners.plan import plan
    from planners.scenario import demo_scenarios, load_scenario

    out = {}
    for path in demo_scenarios():
        scenario = load_scenario(path)
        out[scenario.name] = (scenario, plan(scenario))
    return out


def simulate_demos(plans: dict) -> dict:
    """Both paths of both demos simulated: name -> (scenario, PlanResult, model, sims)."""
    import mujoco

    from planners.plan import PATH_NAMES
    from sim.scene import scene_xml
    from sim.simulate import Simulator

    out = {}
    for name, (scenario, result) in plans.items():
        model = mujoco.MjModel.from_xml_string(scene_xml(scenario.robot, scenario.obstacles))
        simulator = Simulator(model, scenario.robot)
        sims = {p: simulator.run(result.path(p).trajectory) for p in PATH_NAMES}
        out[name] = (scenario, result, model, sims)
    return out


@pytest.fixture(scope="session")
def demo_plans():
    """Both demo scenarios planned once for the whole session."""
    return plan_demos()


@pytest.fixture(scope="session")
def demo_sims(demo_plans):
    """Both paths of both demos simulated once for the whole session."""
    return simulate_demos(demo_plans)
