"""The generated MJCF agrees with our DH kinematics, compiles cleanly and holds its pose."""

import mujoco
import numpy as np
import pytest

from planners import fkine, get_robot, robot_names
from planners.geometry import Obstacle, arm_capsules
from sim.mjcf import asset_path, robot_xml
from sim.scene import scene_model

OBSTACLES = [
    Obstacle.make("sphere", [-0.4, 0.3, 0.5], [0.05], name="obstacle_0"),
    Obstacle.make("box", [0.4, 0.3, 0.3], [0.05, 0.05, 0.1], euler=[0.1, 0.2, 0.3]),
    Obstacle.make("capsule", [0.3, -0.3, 0.3], [0.03, 0.1], euler=[0.5, 0.0, 0.0]),
    Obstacle.make("cylinder", [-0.3, -0.3, 0.3], [0.03, 0.1]),
]


@pytest.fixture(scope="module", params=robot_names())
def scene(request):
    robot = get_robot(request.param)
    model, xml = scene_model(robot, OBSTACLES)
    return robot, model, xml


def test_committed_assets_are_up_to_date():
    from planners.arms import BUILTIN  # the shipped arms' files: tests/test_robot_files.py

    for name in BUILTIN:
        assert asset_path(name).read_text() == robot_xml(get_robot(name)), (
            f"assets/robots/{name}.xml is stale: regenerate with "
            f"`armsim model {name} --out assets/robots/{name}.xml`"
        )


def test_site_pose_equals_fkine(scene):
    robot, model, _ = scene
    data = mujoco.MjData(model)
    rng = np.random.default_rng(12)
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(1000, robot.n))
    T = fkine(robot, q)
    site = model.site("attachment_site").id
    pos = np.empty((1000, 3))
    rot = np.empty((1000, 3, 3))
    for k in range(1000):
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(model, data)
        pos[k] = data.site_xpos[site]
        rot[k] = data.site_xmat[site].reshape(3, 3)
    np.testing.assert_allclose(pos, T[:, :3, 3], atol=1e-9, rtol=0)
    # 1e-9 on every matrix entry bounds the rotation angle by about 1.5e-9 rad.
    R_err = np.swapaxes(rot, 1, 2) @ T[:, :3, :3]
    angle = np.arccos(np.clip((np.trace(R_err, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert np.abs(rot - T[:, :3, :3]).max() < 1e-9
    assert angle.max() < 1e-7  # arccos near 1 loses half the digits; the entries bound it


def test_scene_loads_from_file_and_dm_control_agrees(scene, tmp_path):
    from dm_control import mujoco as dm_mujoco

    robot, _, xml = scene
    path = tmp_path / "scene.xml"
    path.write_text(xml)
    model = mujoco.MjModel.from_xml_path(str(path))
    physics = dm_mujoco.Physics.from_xml_path(str(path))
    physics.data.qpos[:] = robot.home
    physics.forward()
    np.testing.assert_allclose(
        physics.named.data.site_xpos["attachment_site"], fkine(robot, robot.home)[:3, 3], atol=1e-12
    )
    assert model.ngeom == physics.model.ngeom
    names = [model.geom(i).name for i in range(model.ngeom)]
    assert [n for n in names if n.startswith("obstacle_")] == [f"obstacle_{k}" for k in range(4)]
    assert {"overview", "side"} <= {model.camera(i).name for i in range(model.ncam)}


def test_menagerie_conventions(scene):
    robot, model, _ = scene
    for i in range(model.ngeom):
        g = model.geom(i)
        if g.name.endswith("_visual") or g.name.endswith("_motor"):
            assert g.group[0] == 2 and g.contype[0] == 0 and g.conaffinity[0] == 0
        if g.name.endswith("_collision"):
            assert g.group[0] == 3 and g.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert model.nu == robot.n
    np.testing.assert_allclose(model.actuator_ctrlrange, robot.qlim)
    np.testing.assert_allclose(model.jnt_range, robot.qlim)
    assert model.key("home").id == 0
    np.testing.assert_allclose(model.key_qpos[0], robot.home)
    n_caps = sum(1 for _ in arm_capsules(robot))
    assert sum(model.geom(i).name.endswith("_collision") for i in range(model.ngeom)) == n_caps


def test_masses(scene):
    robot, model, _ = scene
    total = model.body_mass.sum()
    if robot.name == "puma560":
        np.testing.assert_allclose(model.body_mass[2:], [17.4, 4.8, 0.82, 0.34, 0.09])
    elif robot.link_mass is not None:  # the published masses, as written
        links = [model.body(f"link{i + 1}").id for i in range(robot.n)]
        np.testing.assert_allclose(model.body_mass[links], robot.link_mass)
    else:
        assert 2.0 < total < 4.0  # a desktop arm of its size


def _warnings(data):
    return {
        mujoco.mjtWarning(i).name: data.warning[i].number
        for i in range(len(data.warning))
        if data.warning[i].number
    }


def test_random_controls_one_second_no_warning(scene):
    robot, model, _ = scene
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    for _ in range(10):  # a new random target every 0.1 s
        data.ctrl[:] = rng.uniform(lo, hi)
        for _ in range(100):
            mujoco.mj_step(model, data)
    assert not _warnings(data)
    assert np.all(np.isfinite(data.qpos))


def test_holds_home(scene):
    robot, model, _ = scene
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.qpos[:] += 0.01  # start off the pose: the servo must bring it back
    for _ in range(2000):
        mujoco.mj_step(model, data)
    assert np.abs(data.qpos - robot.home).max() < 1e-3
    assert not _warnings(data)


def test_no_contact_at_home(scene):
    robot, model, _ = scene
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    pairs = [(model.geom(c.geom[0]).name, model.geom(c.geom[1]).name) for c in data.contact]
    assert not [p for p in pairs if not any(n.startswith("obstacle_") for n in p)], pairs


ARM_TOML = """
name = "tilted3"
dh = [[0.0, 1.5707963267948966, 0.3, 0.0], [0.25, 0.0, 0.0, 0.4], [0.2, -0.5, 0.05, 0.0]]
qlim = [[-3.0, 3.0], [-2.0, 2.0], [-2.5, 2.5]]
max_velocity = [1.0, 1.0, 1.0]
max_acceleration = [2.0, 2.0, 2.0]
link_radii = [0.04, 0.03, 0.02]
base = {position = [0.1, -0.2, 0.05], rpy = [0.1, -0.2, 0.3]}
tool = {position = [0.0, 0.02, 0.1], rpy = [0.3, 0.0, -0.4]}
"""


def test_user_robot_with_base_and_tool_agrees_with_fkine(tmp_path):
    from planners import load_robot
    from sim.app.cli import main

    path = tmp_path / "arm.toml"
    path.write_text(ARM_TOML)
    robot = load_robot(path)
    out = tmp_path / "arm.xml"
    assert main(["model", str(path), "--out", str(out), "--quiet"]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    data = mujoco.MjData(model)
    q = np.random.default_rng(1).uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(200, 3))
    T = fkine(robot, q)
    site = model.site("attachment_site").id
    for k in range(len(q)):
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site_xpos[site], T[k, :3, 3], atol=1e-12)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), T[k, :3, :3], atol=1e-12)
    # Density-derived masses for a robot file without link masses; it must still hold its pose.
    assert np.all(model.body_mass[1:] > 0)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert np.abs(data.qpos - robot.home).max() < 1e-3


def test_scene_geoms_say_what_each_geom_is():
    """SceneGeoms (looked up by the names the scene writes): obstacle k is the k-th obstacle's
    geom, every collision capsule belongs to its planner capsule's link, the floor is one geom."""
    import mujoco

    from planners.geometry import arm_capsules
    from sim.scene import SceneGeoms

    for name in ("puma560", "vx300"):
        robot = get_robot(name)
        model, _ = scene_model(robot, OBSTACLES)
        G = SceneGeoms.of(model)
        assert len(G.obstacle_geoms) == len(OBSTACLES)
        for k, g in enumerate(G.obstacle_geoms):
            assert G.obstacle[g] == k
            np.testing.assert_allclose(model.geom_pos[g], OBSTACLES[k].position)
        for cap in arm_capsules(robot):
            g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{cap.name}_collision")
            assert G.link[g] == cap.link and G.obstacle[g] == -1 and not G.floor[g]
        assert G.floor.sum() == 1 and G.link[G.floor].item() == 0


def test_robot_model_text_is_kept_by_content_not_by_object():
    """robot_xml is kept per arm content (Robot.digest): an equal arm built apart gets the
    same text without a rebuild, a changed field (a scenario's limits) a text of its own,
    and the kept text is what dm_control writes for that arm."""
    from sim.mjcf import robot_root, to_xml

    a, b = get_robot("puma560"), get_robot("puma560")
    assert a is not b and a.digest == b.digest
    slower = a.with_limits(max_velocity=0.5 * a.max_velocity)
    assert slower.digest != a.digest
    assert robot_xml(b) is robot_xml(a)  # kept: the same string object
    assert robot_xml(a) == to_xml(robot_root(a))
    assert robot_xml(slower) == to_xml(robot_root(slower)) != robot_xml(a)


def test_scene_is_the_arm_model_plus_the_scene():
    """The scene's text (ElementTree around the kept arm model) compiles to the arm's own
    bodies, joints, actuators and key, with the floor, lights, cameras and obstacles added
    in the world body after the arm's."""
    robot = get_robot("vx300")
    arm = mujoco.MjModel.from_xml_string(robot_xml(robot))
    model, xml = scene_model(robot, OBSTACLES)
    assert model.nbody == arm.nbody and model.njnt == arm.njnt and model.nu == arm.nu
    np.testing.assert_array_equal(model.actuator_gainprm, arm.actuator_gainprm)
    np.testing.assert_array_equal(model.key_qpos, arm.key_qpos)
    assert model.ngeom == arm.ngeom + 1 + len(OBSTACLES) and model.nlight == 2
    for k, ob in enumerate(OBSTACLES):
        g = model.geom(f"obstacle_{k}")
        np.testing.assert_array_equal(g.pos, ob.position)
        assert mujoco.mjtGeom(g.type[0]).name.lower().endswith(ob.shape)
    assert xml.index("<visual>") < xml.index("<default>") < xml.index("<asset>") < xml.index(
        "<worldbody>"
    )
