"""The static background drawn once: frames composited over it are the frames drawn whole, and
views where they could not be are drawn whole."""

import copy

import mujoco
import numpy as np
import pytest

from planners import get_robot
from planners.errors import RenderError
from planners.geometry import Obstacle
from planners.limits import Limits
from planners.trajectory import joint_trajectory
from sim.app.backdrop import effective_rgba
from sim.app.render import FrameRenderer, RenderOptions
from sim.scene import SceneGeoms, scene_model
from sim.simulate import ROBOT_OBSTACLE, Simulator


def _renderer(model, options, layered=True):
    try:
        return FrameRenderer(model, options, layered=layered)
    except RenderError as exc:
        pytest.skip(f"no GL backend could start here: {exc}")


@pytest.fixture(scope="module")
def through():
    """A Puma swinging through a box and past a sphere, a box standing on the floor behind:
    contacts (drawn as points), a touched obstacle turned yellow, the arm in front of and
    behind obstacles, the floor and the sky."""
    robot = get_robot("puma560")
    W = np.array([robot.home, robot.home + [1.2, 0.3, -0.4, 0.8, 0.6, 0.5]])
    move = joint_trajectory(W, Limits([2.0] * 6, [8.0] * 6))
    free, _ = scene_model(robot, [])
    tool = Simulator(free, robot).run(move, settle=0.0).ee  # (T, 3) [m] the tool's path
    obstacles = [Obstacle.make("box", tool[len(tool) // 2], [0.05, 0.05, 0.05]),
                 Obstacle.make("sphere", tool[-1] + [0.0, 0.0, 0.25], [0.08]),
                 Obstacle.make("box", [-0.6, 0.6, 0.15], [0.1, 0.2, 0.15])]  # fmt: skip
    model, _ = scene_model(robot, obstacles)
    return model, Simulator(model, robot).run(move, settle=0.0)


@pytest.mark.parametrize("antialias", ["fxaa", "none"])
def test_frames_over_the_backdrop_are_the_frames_drawn_whole(through, antialias):
    model, sim = through
    assert np.any(sim.contacts.of_kind(ROBOT_OBSTACLE))  # touched obstacles recoloured
    options = RenderOptions(width=320, height=240, fps=15, antialias=antialias)
    frames = {}
    for layered in (False, True):
        renderer = _renderer(model, options, layered)
        assert (renderer.backdrop is not None) == layered
        try:
            frames[layered] = np.stack(list(renderer.iter_frames(sim, "avoiding")))
        finally:
            renderer.close()
    assert len(frames[True]) > 10
    np.testing.assert_array_equal(frames[True], frames[False])
    # not trivially: the frames show the arm moving over the floor and the sky
    assert np.abs(np.diff(frames[True].astype(int), axis=0)).max() > 50
    assert len(np.unique(frames[True][:, -1].reshape(-1, 3), axis=0)) > 5


def _variant(model, change):
    m = copy.copy(model)
    change(m)
    return m


def test_views_that_change_with_the_pose_are_drawn_whole(through):
    """A camera on a link, a light that casts shadows, a reflective floor, a translucent link
    or site, multisampling: no backdrop, and the frames are what the GL draws."""
    model, sim = through
    robot_geoms = np.flatnonzero(SceneGeoms.of(model).link > 0)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    link = model.geom_bodyid[robot_geoms[-1]]

    def on_link(m):
        m.cam_bodyid[m.camera("overview").id] = link

    def shadow(m):
        m.light_castshadow[0] = 1

    def shiny(m):
        m.mat_reflectance[m.geom_matid[floor]] = 0.3

    def glass(m):
        m.geom_rgba[robot_geoms[0], 3] = 0.5

    def glass_site(m):
        m.site_group[0], m.site_rgba[0] = 0, [0.2, 0.8, 0.2, 0.4]

    small = RenderOptions(width=64, height=48, fps=10)
    assert model.nsite > 0
    for change in (on_link, shadow, shiny, glass, glass_site):
        renderer = _renderer(_variant(model, change), small)
        try:
            assert renderer.backdrop is None, change.__name__
            assert len(list(renderer.iter_frames(sim, "avoiding"))) > 2
        finally:
            renderer.close()
    renderer = _renderer(model, RenderOptions(width=64, height=48, antialias="msaa"))
    assert renderer.backdrop is None
    renderer.close()
    renderer = _renderer(model, small)
    assert renderer.backdrop is not None  # the unchanged scene is layered
    renderer.close()


def test_effective_rgba_is_the_materials_where_the_geom_keeps_the_default():
    m = mujoco.MjModel.from_xml_string("""<mujoco><asset>
        <material name="glass" rgba="0 0 1 0.3"/></asset><worldbody>
        <geom size="0.1" material="glass"/>
        <geom size="0.1" material="glass" rgba="1 0 0 1"/>
        <geom size="0.1" rgba="0 1 0 0.5"/><geom size="0.1"/></worldbody></mujoco>""")
    np.testing.assert_allclose(effective_rgba(m), [[0, 0, 1, 0.3], [1, 0, 0, 1], [0, 1, 0, 0.5],
                                                    [0.5, 0.5, 0.5, 1]], rtol=1e-6)  # fmt: skip
