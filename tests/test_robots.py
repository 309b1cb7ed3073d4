import numpy as np
import pytest

from planners import RobotFileError, fkine, get_robot, load_robot, robot_names
from planners.robot_files import robot_from_dict


def test_builtin_names():
    assert robot_names() == ("panda", "puma560", "ur5e", "vx300")
    assert get_robot("puma560").n == 6
    assert get_robot("vx300").n == 5


def test_unknown_robot_lists_known_names():
    with pytest.raises(RobotFileError, match=r"unknown robot 'ur5'.*puma560.*vx300"):
        get_robot("ur5")


def test_puma_reference_flange_at_zero():
    T = fkine(get_robot("puma560"), np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [0.4521, -0.15005, 1.10363], atol=1e-12)


def test_vx300_zero_pose_matches_urdf_geometry():
    # URDF: shoulder 0.12675 up, upper arm 0.3 up + 0.05955 forward, forearm 0.3, wrist to tip
    # 0.06974 + 0.1072: at q = 0 the tip is 0.53649 forward, 0.42675 up, approach along +x.
    T = fkine(get_robot("vx300"), np.zeros(5))
    np.testing.assert_allclose(T[:3, 3], [0.05955 + 0.3 + 0.17694, 0.0, 0.42675], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)


def test_home_within_limits():
    for name in robot_names():
        r = get_robot(name)
        lo, hi = r.qlim.T
        for q in [r.home, *r.configurations.values()]:
            assert np.all((q >= lo) & (q <= hi))


def test_robot_arrays_are_read_only():
    r = get_robot("puma560")
    with pytest.raises(ValueError):
        r.dh[0, 0] = 1.0


GOOD = {
    "name": "planar2",
    "dh": [[0.3, 0.0, 0.0, 0.0], [0.2, 0.0, 0.0, 0.0]],
    "qlim": [[-3.0, 3.0], [-2.0, 2.0]],
    "max_velocity": [1.0, 1.0],
    "max_acceleration": [2.0, 2.0],
    "link_radii": [0.03, 0.02],
}


def _with(**changes):
    data = {k: v for k, v in GOOD.items()}
    data.update(changes)
    return data


def test_good_robot_file(tmp_path):
    text = "\n".join(
        [
            'name = "planar2"',
            "dh = [[0.3, 0.0, 0.0, 0.0], [0.2, 0.0, 0.0, 0.0]]",
            "qlim = [[-3.0, 3.0], [-2.0, 2.0]]",
            "max_velocity = [1.0, 1.0]",
            "max_acceleration = [2.0, 2.0]",
            "link_radii = [0.03, 0.02]",
            "base = {position = [0, 0, 0.1]}",
            "[configurations]",
            "home = [0.1, 0.2]",
        ]
    )
    path = tmp_path / "arm.toml"
    path.write_text(text)
    r = load_robot(path)
    assert r.n == 2
    np.testing.assert_allclose(fkine(r, [0.0, 0.0])[:3, 3], [0.5, 0.0, 0.1])
    np.testing.assert_allclose(r.home, [0.1, 0.2])


@pytest.mark.parametrize(
    "data, message",
    [
        (
            _with(dh=[[0.3, 0.0, 0.0], [0.2, 0.0, 0.0, 0.0]]),
            r"dh\[0\]: a row takes 4 values, got 3",
        ),
        (_with(qlim=[[3.0, -3.0], [-2.0, 2.0]]), r"qlim\[0\]: lower must be < upper"),
        (_with(max_velocity=[1.0, float("nan")]), r"max_velocity: every value must be finite"),
        (
            _with(max_velocity=[1.0, -1.0]),
            r"max_velocity\[1\]: -1 is outside the range \[0.01, 1000\]",
        ),
        (_with(max_velocity=[1.0, 1e300]), r"max_velocity\[1\]: 1e\+300 is outside the range"),
        (_with(force_limit=[10.0, 0.0]), r"force_limit\[1\]: 0 is outside the range \(0, 1e\+06\]"),
        (
            _with(link_mass=[1.0, 1.0], link_inertia=[[0.1, 0.1, 0.1], [-0.1, 0.1, 0.1]]),
            r"link_inertia\[1, 0\]|link_inertia\[1\]\[0\]",
        ),  # fmt: skip
        (
            _with(link_mass=[1.0, 1.0], link_inertia=[[0.1, 0.1, 0.1], [0.01, 0.01, 0.1]]),
            r"link_inertia\[1\]: .* is no real body's",
        ),  # fmt: skip
        (_with(density=1e-12), r"density: 1e-12 is outside the range \[1, 100000\]"),
        (_with(qlim=[[-1e300, 1.0], [-2.0, 2.0]]), r"qlim\[0\]\[0\]: -1e\+300 is outside"),
        (_with(link_radii=[0.03]), r"link_radii: expected shape \(2,\), got \(1,\)"),
        (_with(colour="red"), r"unknown keys \['colour'\]"),
        ({k: v for k, v in GOOD.items() if k != "qlim"}, r"missing required keys \['qlim'\]"),
        (_with(configurations={"home": [5.0, 0.0]}), r"configurations.home\[0\]: 5.0 is outside"),
        (_with(dh=[[0.3, 0.0, 0.0, "x"], [0.2, 0.0, 0.0, 0.0]]), r"dh: expected numbers"),
        (
            _with(base={"position": [0, 0], "rpy": [0, 0, 0]}),
            r"base.position: expected shape \(3,\)",
        ),
        (_with(name="my arm!"), r"name: expected letters"),
    ],
)
def test_bad_robot_files(data, message):
    with pytest.raises(RobotFileError, match=message) as info:
        robot_from_dict(data, source="arm.toml")
    assert str(info.value).startswith("arm.toml: ")


def test_bad_toml_syntax_names_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(RobotFileError, match="broken.toml: not valid TOML"):
        load_robot(path)


def test_missing_robot_file(tmp_path):
    with pytest.raises(RobotFileError, match="no such robot file"):
        load_robot(tmp_path / "nope.toml")
