"""The generator's families: each draws what its documentation says, deterministically, with
every waypoint reachable and clear of every obstacle."""

from dataclasses import replace

import numpy as np
import pytest

from planners.generate import (
    FAMILIES,
    LOW_BAND,
    MARGIN_SLACK,
    SuiteOptions,
    generate_suite,
    to_toml,
)
from planners.plan import validity_of
from planners.scenario import scenario_from_dict
from planners.shortest import solve_waypoints


@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_is_deterministic_and_its_waypoints_are_reachable_and_clear(family):
    opts = SuiteOptions(robot="vx300", family=family)
    tables = generate_suite(opts, 4, seed=5)
    assert [to_toml(t) for t in tables] == [to_toml(t) for t in generate_suite(opts, 4, seed=5)]
    for table in tables:
        sc = scenario_from_dict(table, source=table["name"])
        assert sc.obstacles
        # The planner's waypoint IK finds a solution of every waypoint that keeps every margin
        # (the generator drew each waypoint from such a configuration).
        narrowed = replace(sc, robot=sc.robot.with_joint_margin(sc.planner.joint_margin))
        validity = validity_of(narrowed)
        ik = solve_waypoints(narrowed, range(len(sc.waypoints)), validity)
        assert np.all(validity.valid(np.stack([r.q for r in ik]))) and all(r.success for r in ik)
        if family == "pose":
            assert all(wp.rpy is not None for wp in sc.waypoints)


def _shapes(table):
    return [o["shape"] for o in table["obstacles"]]


def test_family_specifics():
    clutter = generate_suite(SuiteOptions(robot="puma560", family="clutter"), 12, seed=1)
    counts = [len(t["obstacles"]) for t in clutter]
    assert min(counts) >= 4 and max(counts) <= 8 and len(set(counts)) > 2
    assert len({s for t in clutter for s in _shapes(t)}) == 4  # mixed shapes
    for t in generate_suite(SuiteOptions(robot="puma560", family="wall"), 6, seed=1):
        for o in t["obstacles"]:
            assert o["shape"] == "box" and min(o["size"]) <= 0.01 and max(o["size"]) >= 0.06
    for t in generate_suite(SuiteOptions(robot="puma560", family="shelf"), 6, seed=1):
        assert len(t["obstacles"]) == 5 and set(_shapes(t)) == {"box"}
    for t in generate_suite(SuiteOptions(robot="vx300", family="low"), 6, seed=1):
        z = [w["position"][2] for w in t["waypoints"]]
        assert min(z) >= LOW_BAND[0] and max(z) <= LOW_BAND[1]
        for o in t["obstacles"]:  # boxes standing on the floor (turned about z only)
            assert o["shape"] == "box" and o["position"][2] == pytest.approx(o["size"][2])
            assert o["euler"][0] == pytest.approx(0, abs=1e-12)
            assert o["euler"][1] == pytest.approx(0, abs=1e-12)
    assert MARGIN_SLACK > 0


def test_mode_pairs_are_drawn_as_pairs():
    opts = SuiteOptions(robot="vx300", modes=(("cartesian", "stop"), ("joint", "continuous")))
    pairs = {(t["interpolation"], t["via"]) for t in generate_suite(opts, 16, seed=2)}
    assert pairs == {("cartesian", "stop"), ("joint", "continuous")}


def test_generate_refuses_a_suite_folder_in_use_and_honours_mode_pairs(tmp_path, capsys):
    """armsim generate into a non-empty folder is refused (it mixed 3 new and 9 old files),
    --force replaces its scenarios; --modes pairs are drawn as given (joint/stop never appears
    from cartesian/stop,joint/continuous)."""
    import tomllib

    from sim.app.cli import main

    out = tmp_path / "suite"
    args = ["generate", "--robot", "vx300", "--count", "12", "--seed", "1", "--out", str(out),
            "--modes", "cartesian/stop,joint/continuous", "--quiet"]  # fmt: skip
    assert main(args) == 0
    modes = {(t["interpolation"], t["via"])
             for t in (tomllib.loads(p.read_text()) for p in out.glob("*.toml"))}  # fmt: skip
    assert modes == {("cartesian", "stop"), ("joint", "continuous")}
    fewer = ["generate", "--robot", "vx300", "--count", "3", "--seed", "2", "--out", str(out),
             "--quiet"]  # fmt: skip
    assert main(fewer) == 2
    assert "the folder is not empty" in capsys.readouterr().err
    assert len(list(out.glob("*.toml"))) == 12  # nothing written
    assert main([*fewer, "--force"]) == 0
    assert len(list(out.glob("*.toml"))) == 3  # replaced, not mixed
