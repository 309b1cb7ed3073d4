"""Robots from files: every arm (the paper's two, UR5e, Panda) from its TOML, URDF and MJCF is
the same chain, equal to MuJoCo's own kinematics; imported arms plan and simulate clean; a
real-world URDF (package:// meshes, a COLLADA visual) loads; bad files fail in one line."""

from __future__ import annotations

import importlib.util
import math
import re
import struct
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import sim.robot_import  # noqa: F401  (registers the URDF and MJCF readers)
from planners import RobotFileError, fkine, get_robot, load_robot
from planners.capsules import enclosing_capsule
from planners.collision import CollisionModel, point_segment_distance
from planners.ik import solve_ik_batch
from planners.robot_files import ROBOT_DIR
from planners.transforms import rotation_angle
from sim.scene import compile_scene, scene_xml

REPO = Path(__file__).resolve().parent.parent
FILES = {
    "puma560": [ROBOT_DIR / "puma560.urdf", ROBOT_DIR / "puma560.xml"],
    "vx300": [ROBOT_DIR / "vx300.urdf", ROBOT_DIR / "vx300.xml"],
    "ur5e": [ROBOT_DIR / "ur5e/ur5e.urdf", ROBOT_DIR / "ur5e/ur5e.xml"],
    "panda": [ROBOT_DIR / "panda/panda.urdf", ROBOT_DIR / "panda/panda.xml"],
}
ALL_FILES = [(name, path) for name, paths in FILES.items() for path in paths]


def _random_q(robot, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return robot.qlim[:, 0] + rng.random((count, robot.n)) * np.ptp(robot.qlim, axis=1)


def test_committed_models_are_what_the_script_writes():
    spec = importlib.util.spec_from_file_location("write_models", ROBOT_DIR / "write_models.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for path, text in module.models().items():
        assert path.read_text() == text, (
            f"{path} is stale: run python assets/robots/write_models.py"
        )


@pytest.mark.parametrize("name,path", ALL_FILES, ids=[p.name for _, p in ALL_FILES])
def test_forward_kinematics_equal_mujoco_and_the_toml_chain(name, path):
    """1,000 random configurations: the imported chain's tool pose equals MuJoCo's (the site,
    or the tool body for a URDF) within 1e-9 m / 1e-9 rad, and equals the TOML arm's."""
    robot = load_robot(path)
    reference = get_robot(name)
    assert robot.n == reference.n
    q = _random_q(robot, 1000, seed=11)
    T = fkine(robot, q)
    model = compile_scene(scene_xml(robot), robot)
    data = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "attachment_site")
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "tool")
    worst_p = worst_r = 0.0
    for k in range(len(q)):
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(model, data)
        if site >= 0:
            p, R = data.site_xpos[site], data.site_xmat[site].reshape(3, 3)
        else:
            p, R = data.xpos[body], data.xmat[body].reshape(3, 3)
        worst_p = max(worst_p, float(np.linalg.norm(T[k, :3, 3] - p)))
        worst_r = max(worst_r, float(rotation_angle(T[k, :3, :3].T @ R)))
    assert worst_p < 1e-9 and worst_r < 1e-9, (worst_p, worst_r)
    assert np.abs(T - fkine(reference, q)).max() < 1e-9


@pytest.mark.parametrize("name", ["panda", "ur5e"])
def test_ik_reaches_every_random_reachable_pose(name):
    """1,000 full poses of random configurations (7-DOF included): all within 1e-6 m and
    1e-6 rad."""
    robot = get_robot(name)
    q = _random_q(robot, 1000, seed=5)
    targets = fkine(robot, q)
    solved = np.array([r.q for r in solve_ik_batch(robot, targets, seed=2)])
    T = fkine(robot, solved)
    position = np.linalg.norm(T[:, :3, 3] - targets[:, :3, 3], axis=1)
    rotation = rotation_angle(np.swapaxes(T[:, :3, :3], 1, 2) @ targets[:, :3, :3])
    assert np.all(position < 1e-6) and np.all(rotation < 1e-6), (position.max(), rotation.max())
    assert np.all((solved >= robot.qlim[:, 0]) & (solved <= robot.qlim[:, 1]))


@pytest.mark.parametrize("name,path", ALL_FILES, ids=[p.name for _, p in ALL_FILES])
def test_capsules_enclose_every_collision_geom(name, path):
    """Points on each collision geom's surface (MuJoCo's own ray casts from its centre) lie
    inside the planner's capsule for that geom, at random configurations."""
    robot = load_robot(path)
    model = compile_scene(scene_xml(robot), robot)
    data = mujoco.MjData(model)
    caps = {c.kind: c for c in robot.capsules}
    cm = CollisionModel.make(robot, (), floor=False)
    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(200, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for q in _random_q(robot, 5, seed=4):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        p0, p1, radius = cm.capsule_segments(q)
        for k, cap in enumerate(robot.capsules):
            g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, cap.kind)  # named by its geom
            assert g >= 0, cap.kind
            centre = data.geom_xpos[g]
            geomid = np.array([-1], dtype=np.int32)
            for d in dirs:
                # A ray from outside towards the centre finds the geom's surface.
                start = centre + 2.0 * d
                dist = mujoco.mj_ray(model, data, start, -d, None, 1, -1, geomid)
                if geomid[0] != g or dist < 0:
                    continue
                hit = start - dist * d
                assert point_segment_distance(hit, p0[0, k], p1[0, k]) <= radius[k] + 1e-9
    assert caps


def test_enclosing_capsule_holds_every_point():
    rng = np.random.default_rng(0)
    for _ in range(50):
        pts = rng.normal(size=(300, 3)) * rng.uniform(0.01, 0.3, size=3)
        a, b, r = enclosing_capsule(pts)
        assert np.all(point_segment_distance(pts, a, b) <= r * (1 + 1e-9))
        # no bigger than the plain capsule on the principal axis (radius: the farthest point
        # from the axis; ends: the extreme projections), which the rule improves on
        c = pts.mean(axis=0)
        u = np.linalg.svd(pts - c)[2][0]
        t = (pts - c) @ u
        rho = np.linalg.norm(pts - c - t[:, None] * u, axis=1).max()
        plain = np.pi * rho**2 * np.ptp(t) + 4 / 3 * np.pi * rho**3
        assert np.pi * r * r * np.linalg.norm(b - a) + 4 / 3 * np.pi * r**3 <= plain * (1 + 1e-9)
        assert np.allclose(np.abs(np.cross(b - a, u)), 0, atol=1e-12)  # on the principal axis


def _binary_stl(path: Path, half: np.ndarray) -> None:
    """A box of half extents ``half`` as a binary STL (12 triangles)."""
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]  # fmt: skip
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(faces)))
        for a, b, c in faces:
            f.write(struct.pack("<3f", 0, 0, 0))
            for v in (a, b, c):
                f.write(struct.pack("<3f", *corners[v]))
            f.write(b"\0\0")


URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base_link"/>
  <link name="upper">
    <inertial><origin xyz="0 0 0.2"/><mass value="2"/>
      <inertia ixx="0.03" iyy="0.03" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://two_link_description/meshes/upper.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0.2"/>
      <geometry><mesh filename="package://two_link_description/meshes/upper.stl"/></geometry></collision>
  </link>
  <link name="fore">
    <inertial><origin xyz="0 0 0.15"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision>
  </link>
  <link name="finger_left"><inertial><mass value="0.05"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="finger_right"><inertial><mass value="0.05"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tcp"/>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="30" velocity="2"/></joint>
  <joint name="finger_left_joint" type="prismatic"><parent link="fore"/><child link="finger_left"/>
    <origin xyz="0 0.02 0.3"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="5" velocity="0.1"/></joint>
  <joint name="finger_right_joint" type="prismatic"><parent link="fore"/><child link="finger_right"/>
    <origin xyz="0 -0.02 0.3"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="5" velocity="0.1"/></joint>
  <joint name="tcp_joint" type="fixed"><parent link="fore"/><child link="tcp"/><origin xyz="0 0 0.32"/></joint>
</robot>
"""


def test_a_ros_style_urdf_loads_as_it_is(tmp_path, monkeypatch):
    """package:// meshes found beside the URDF, the COLLADA visual replaced (a note), the
    gripper's fingers held fixed (a note), the collision mesh inside its fitted capsule, and
    the arm planned and simulated clean."""
    pkg = tmp_path / "ws" / "two_link_description"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    _binary_stl(pkg / "meshes" / "upper.stl", np.array([0.05, 0.04, 0.2]))
    (pkg / "meshes" / "upper.dae").write_text("<COLLADA/>")
    path = pkg / "urdf" / "two_link.urdf"
    path.write_text(URDF)
    monkeypatch.setenv("ARMSIM_PACKAGE_PATH", str(tmp_path / "elsewhere"))
    robot = load_robot(path)  # found beside the URDF (its package folder)
    assert robot.n == 2 and robot.joint_names == ("shoulder", "elbow")
    assert any(".dae" in n for n in robot.notes) and any(
        "finger_left_joint" in n for n in robot.notes
    )
    np.testing.assert_allclose(robot.max_velocity, [2.0, 2.0])
    np.testing.assert_allclose(robot.force_limit, [50.0, 30.0])
    upper = [c for c in robot.capsules if c.link == 1]
    assert len(upper) == 1
    # The box's corners (in link 1's frame X_1 = ... at q = 0) lie inside the capsule.
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * [
        0.05,
        0.04,
        0.2,
    ]
    model = compile_scene(scene_xml(robot), robot)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cm = CollisionModel.make(robot, (), floor=False)
    p0, p1, r = cm.capsule_segments(np.zeros(2))
    k = robot.capsules.index(upper[0])
    world = data.xpos[model.body("upper").id] + corners + [0, 0, 0.2]
    assert np.all(point_segment_distance(world, p0[0, k], p1[0, k]) <= r[k] + 1e-9)
    tcp = fkine(robot, np.zeros(2))[:3, 3]
    np.testing.assert_allclose(tcp, [0, 0, 0.82], atol=1e-12)


def test_a_missing_collision_mesh_names_the_file_and_the_search_path(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(URDF)
    with pytest.raises(
        RobotFileError,
        match=r"robot.urdf: link 'upper' collision 0: mesh .*upper.stl.* not found.*ARMSIM_PACKAGE_PATH",
    ):
        load_robot(path)


@pytest.mark.parametrize(
    "xml,match",
    [
        (
            '<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>',
            "not a hinge or a slide",
        ),
        ("<mujoco><worldbody><body><geom size='0.1'/></body></worldbody></mujoco>", "no joints"),
        (
            "<mujoco><worldbody><body><joint/><geom size='0.1'/></body>"
            "<body><joint/><geom size='0.1'/></body></worldbody></mujoco>",
            "not one serial chain",
        ),
        (
            "<mujoco><worldbody><body><joint name='a'/><geom size='0.1'/></body>"
            "</worldbody><actuator><motor joint='a'/></actuator></mujoco>",
            "position servos",
        ),
        ("<mujoco><worldbody><body>", "MuJoCo cannot compile it"),
    ],
)
def test_bad_mjcf_is_one_clear_error(tmp_path, xml, match):
    path = tmp_path / "arm.xml"
    path.write_text(xml)
    with pytest.raises(RobotFileError, match=match) as info:
        load_robot(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_an_mjcf_without_actuators_gets_servos(tmp_path):
    """A Menagerie-style arm without actuators: the scene adds one position servo per joint
    (a note), critically damped at home: kv^2 = 4 kp M_jj."""
    text = (ROBOT_DIR / "ur5e/ur5e.xml").read_text()
    start, end = text.index("<actuator>"), text.index("</actuator>") + len("</actuator>")
    path = tmp_path / "ur5e_bare.xml"
    text = re.sub(r' ctrl="[^"]*"', "", text[:start] + text[end:])
    path.write_text(text)
    robot = load_robot(path)
    assert any("no actuators" in n for n in robot.notes)
    model = compile_scene(scene_xml(robot), robot)
    assert model.nu == robot.n
    data = mujoco.MjData(model)
    data.qpos[:] = robot.home
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    kp, kv = model.actuator_gainprm[:, 0], -model.actuator_biasprm[:, 2]
    np.testing.assert_allclose(kv**2, 4 * kp * np.diag(M), rtol=1e-9)


@pytest.mark.parametrize(
    "name,path", [("ur5e", ROBOT_DIR / "ur5e/ur5e.urdf"), ("panda", ROBOT_DIR / "panda/panda.xml")]
)
def test_cli_generate_and_run_an_imported_arm_clean_by_an_independent_replay(tmp_path, name, path):
    """``armsim generate --robot FILE`` then ``armsim run`` per scene: exit 0 (clean) or 2 (no
    path found, said in one line), at least one clean, and the shared replay tool (MuJoCo
    alone, on the scene.xml written) finds every avoiding path written clean."""
    import json

    suite = tmp_path / "suite"
    subprocess.run([sys.executable, "-m", "sim", "generate", "--robot", str(path), "--count", "3",
                    "--seed", "3", "--out", str(suite), "--quiet"], check=True)  # fmt: skip
    scenarios = sorted(suite.glob("*.toml"))
    assert len(scenarios) == 3 and all(p.name.startswith(name) for p in scenarios)
    replay = REPO.parent / "shared" / "tools" / "replay_check.py"
    clean = 0
    for scenario in scenarios:
        out = tmp_path / scenario.stem
        run = subprocess.run([sys.executable, "-m", "sim", "run", str(scenario), "--out", str(out),
                              "--no-render", "--no-plots", "--quiet"], capture_output=True, text=True)  # fmt: skip
        assert run.returncode in (0, 2), run.stderr
        if run.returncode == 2:
            assert "no collision-free path" in run.stderr and not out.exists()
            continue
        clean += 1
        if replay.exists():
            res = subprocess.run([sys.executable, str(replay), str(out)], capture_output=True,
                                 text=True, check=True)  # fmt: skip
            avoiding = [json.loads(x) for x in res.stdout.splitlines() if x.startswith("{")][-1][
                "avoiding"
            ]
            assert avoiding["replay_contact_steps"] == 0 and avoiding["replay_self_steps"] == 0
            assert avoiding["replay_floor_steps"] == 0 and avoiding["limit_violation"] == 0.0
    assert clean >= 1


def test_package_path_option_finds_meshes_elsewhere(tmp_path):
    """The URDF alone in one folder, its package in another: an error naming the search path
    without ``--package-path``, an answer with it (``armsim ik`` on the URDF)."""
    pkg = tmp_path / "ws" / "src" / "two_link_description"
    (pkg / "meshes").mkdir(parents=True)
    _binary_stl(pkg / "meshes" / "upper.stl", np.array([0.05, 0.04, 0.2]))
    alone = tmp_path / "elsewhere"
    alone.mkdir()
    path = alone / "two_link.urdf"
    path.write_text(URDF)
    x, z = 0.32 * math.sin(0.5), 0.5 + 0.32 * math.cos(0.5)  # the tool at q = (0, 0.5)
    cmd = [sys.executable, "-m", "sim", "ik", str(path), "--xyz", repr(x), "0.0", repr(z)]
    missing = subprocess.run(cmd, capture_output=True, text=True)
    assert (
        missing.returncode == 2
        and "upper.stl" in missing.stderr
        and "ARMSIM_PACKAGE_PATH" in missing.stderr
    )
    assert len(missing.stderr.strip().splitlines()) == 1
    found = subprocess.run(
        [sys.executable, "-m", "sim", "--package-path", str(tmp_path / "ws" / "src"), *cmd[3:]],
        capture_output=True,
        text=True,
    )
    assert found.returncode == 0 and "success    True" in found.stdout, found.stderr


def test_an_imported_scene_excludes_link1_from_the_floor_only():
    """As the planner does: link 1 (on the base bolted to the floor) never meets the floor, but
    it meets an obstacle, and link 2 meets the floor."""
    from planners.geometry import Obstacle
    from sim.scene import SceneGeoms

    robot = load_robot(ROBOT_DIR / "vx300.xml")
    data_home = fkine(robot, robot.home, all_frames=True)
    at_link1 = data_home[1, :3, 3] * [1, 1, 0.5]  # halfway up link 1's capsule
    model = compile_scene(scene_xml(robot, [Obstacle.make("sphere", at_link1, [0.03])]), robot)
    data = mujoco.MjData(model)
    data.qpos[:] = robot.home
    mujoco.mj_forward(model, data)
    geoms = SceneGeoms.of(model)
    pairs = {(int(geoms.link[c.geom[0]] or geoms.link[c.geom[1]]), bool(geoms.floor[c.geom].any()),
              bool((geoms.obstacle[c.geom] >= 0).any())) for c in data.contact[: data.ncon]}  # fmt: skip
    assert (1, False, True) in pairs  # link 1 against the obstacle
    assert not any(link == 1 and floor for link, floor, _ in pairs)
    # link 2 pushed into the floor does touch it
    q = robot.home.copy()
    q[1] = robot.qlim[1, 1]
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    touched = {int(geoms.link[c.geom[0]] or geoms.link[c.geom[1]]) for c in data.contact[: data.ncon]
               if geoms.floor[c.geom].any()}  # fmt: skip
    assert touched and 1 not in touched


@pytest.mark.parametrize("name", ["puma560", "vx300", "ur5e", "panda"])
def test_every_arm_by_name_has_room_to_move(name):
    """A fifth or more of random configurations is free of self-contact and the floor by the
    default margins (the UR5e's TOML once had none: its wrist capsules, 4.5 cm, overlapped
    across the 10 cm wrist links, and the generator could not place a waypoint)."""
    from planners.collision import CollisionModel, Margins

    robot = get_robot(name)
    model = CollisionModel.make(robot, ())
    q = _random_q(robot, 4000, seed=9)
    free = model.world(q).slack(Margins()) >= 0.0
    assert free.mean() > 0.2, free.mean()


def test_a_robot_file_is_read_once_while_unchanged(tmp_path):
    """A sweep loads the same arm for every run: the second load is the first's Robot, and an
    edited file is read again."""
    import os

    from planners.robot_files import load_robot

    src = Path(__file__).parent / "adversarial" / "robots" / "two_joint.toml"
    path = tmp_path / "arm.toml"
    path.write_text(src.read_text())
    first = load_robot(path)
    assert load_robot(str(path)) is first
    path.write_text(src.read_text().replace("max_velocity = [2.0, 2.0]", "max_velocity = [1.5, 2.0]"))
    os.utime(path, ns=(0, first_mtime := path.stat().st_mtime_ns + 1))
    again = load_robot(path)
    assert again is not first and again.max_velocity.tolist() == [1.5, 2.0]
    assert path.stat().st_mtime_ns == first_mtime
