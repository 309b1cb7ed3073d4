import numpy as np
import pytest

from planners import ScenarioError
from planners.scenario import demo_scenarios, load_scenario, scenario_from_dict

BASE = {
    "name": "t",
    "robot": "puma560",
    "waypoints": [
        {"position": [0.5, 0.0, 0.5]},
        {"position": [0.5, 0.2, 0.5], "rpy": [0, 3.14, 0]},
    ],
    "obstacles": [{"shape": "sphere", "position": [0.5, 0.1, 0.5], "size": [0.05]}],
}


def _with(**changes):
    d = {k: v for k, v in BASE.items()}
    d.update(changes)
    return d


def test_demos_load():
    names = {load_scenario(p).name for p in demo_scenarios()}
    assert names == {"puma_shelf", "vx300_table"}
    for p in demo_scenarios():
        sc = load_scenario(p)
        assert len(sc.waypoints) == 5 and len(sc.obstacles) >= 2
        assert [o.name for o in sc.obstacles] == [f"obstacle_{k}" for k in range(len(sc.obstacles))]


def test_defaults_and_limits_override():
    sc = scenario_from_dict(_with(limits={"max_velocity": [1, 1, 1, 2, 2, 2]}))
    assert sc.interpolation == "cartesian" and sc.via == "stop" and sc.order == "given"
    np.testing.assert_allclose(sc.robot.max_velocity, [1, 1, 1, 2, 2, 2])
    assert sc.waypoints[0].rpy is None and sc.planner.clearance == 0.02


@pytest.mark.parametrize(
    "data, message",
    [
        (
            _with(obstacles=[{"shape": "sphere", "position": [0, 0, 0], "size": [1, 2, 3]}]),
            r"obstacles\[0\]\.size: a sphere takes 1 value \[r\], got 3",
        ),
        (
            _with(obstacles=[{"shape": "cone", "position": [0, 0, 0], "size": [1]}]),
            r"obstacles\[0\]\.shape",
        ),
        (
            _with(obstacles=[{"shape": "box", "position": [0, 0], "size": [1, 1, 1]}]),
            r"obstacles\[0\]\.position: expected 3 values, got 2",
        ),
        (
            _with(obstacles=[{"shape": "box", "position": [0, 0, 0], "size": [1, -1, 1]}]),
            r"size: every value must be > 0",
        ),
        (
            _with(
                obstacles=[
                    {"shape": "sphere", "position": [0, 0, 0], "size": [1], "euler": [0, 0, 1]}
                ]
            ),
            r"a sphere takes no orientation",
        ),
        (_with(waypoints=[{"position": [0, 0, 0]}]), r"waypoints: expected at least 2"),
        (
            _with(waypoints=[{"position": [0, 0, 0]}, {"position": [0, 0, "x"]}]),
            r"waypoints\[1\]\.position",
        ),
        (
            _with(waypoints=[{"position": [0, 0, 0]}, {"pos": [0, 0, 0]}]),
            r"waypoints\[1\]: unknown keys \['pos'\]",
        ),
        (_with(robot="ur5"), r"robot: unknown robot 'ur5'"),
        (_with(interpolation="spline"), r"interpolation: expected one of \['cartesian', 'joint'\]"),
        (_with(limits={"max_velocity": [1, 1]}), r"limits.max_velocity: expected 6 values, got 2"),
        (
            _with(limits={"max_velocity": [1e-9] * 6}),
            r"limits.max_velocity\[0\]: 1e-09 is outside the range",
        ),
        (
            _with(limits={"max_acceleration": [1e300] * 6}),
            r"limits.max_acceleration\[0\]: 1e\+300 is outside",
        ),
        (_with(planner={"clearance": -1}), r"planner.clearance"),
        (_with(planner={"particles": 1.5}), r"planner.particles: expected an integer"),
        (_with(planner={"speed": 1}), r"planner: unknown keys \['speed'\]"),
        (_with(colour="red"), r"scenario: unknown keys \['colour'\]"),
        ({"name": "x", "robot": "puma560"}, r"missing required keys \['waypoints'\]"),
        (_with(name="a b"), r"name: expected letters"),
    ],
)
def test_errors_name_the_key(data, message):
    with pytest.raises(ScenarioError, match=message) as info:
        scenario_from_dict(data, source="bad.toml")
    assert str(info.value).startswith("bad.toml: ")


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ScenarioError, match="bad.toml: not valid TOML"):
        load_scenario(bad)


def test_robot_path_relative_to_scenario(tmp_path):
    (tmp_path / "arm.toml").write_text(
        'name = "two"\ndh = [[0.3, 0, 0, 0], [0.2, 0, 0, 0]]\nqlim = [[-3, 3], [-3, 3]]\n'
        "max_velocity = [1, 1]\nmax_acceleration = [1, 1]\nlink_radii = [0.02, 0.02]\n"
    )
    (tmp_path / "s.toml").write_text(
        'name = "s"\nrobot = "arm.toml"\n[[waypoints]]\nposition = [0.4, 0.1, 0]\n'
        "[[waypoints]]\nposition = [0.3, 0.2, 0]\n"
    )
    assert load_scenario(tmp_path / "s.toml").robot.name == "two"
