"""A short, low-resolution render: the MP4 decodes with the expected frames, size and content."""

import copy

import mujoco
import numpy as np
import pytest

from planners import get_robot
from planners.errors import RenderError
from planners.geometry import Obstacle
from planners.limits import Limits
from planners.trajectory import joint_trajectory
from sim.app.render import FrameRenderer, RenderOptions, VideoEncoder, frame_steps
from sim.scene import scene_model
from sim.simulate import Simulator


def read_video(path):
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return meta, np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen])


@pytest.fixture(scope="module")
def run():
    robot = get_robot("vx300")
    model, _ = scene_model(robot, [Obstacle.make("sphere", [0.3, 0.2, 0.3], [0.05])])
    W = np.array([robot.home, robot.home + [0.6, 0.2, -0.2, 0.3, 0.5]])
    traj = joint_trajectory(W, Limits([3.0] * 5, [10.0] * 5))
    return model, Simulator(model, robot).run(traj, settle=0.0)


def _renderer(model, options):
    try:
        return FrameRenderer(model, options)
    except RenderError as exc:
        pytest.skip(f"no GL backend could start here: {exc}")


def test_mp4_decodes_with_expected_frames(run, tmp_path):
    model, sim = run
    options = RenderOptions(width=96, height=64, fps=10)
    renderer = _renderer(model, options)
    try:
        frames = list(renderer.iter_frames(sim, "avoiding"))
    finally:
        renderer.close()
    expected = len(frame_steps(sim, 10))
    assert len(frames) == expected >= 5
    path = tmp_path / "run.mp4"
    with VideoEncoder(path, frames[0].shape[:2], 10) as video:
        for frame in frames:
            video.add(frame)
    meta, video = read_video(path)
    assert meta["codec"] == "h264"
    assert video.shape == (expected, 64, 96, 3)
    assert video.mean() > 20  # not all black
    diffs = [
        np.abs(video[i + 1].astype(int) - video[i].astype(int)).mean()
        for i in range(len(video) - 1)
    ]
    assert np.mean(diffs) > 0.5  # the arm moves: frames differ


def test_bad_render_options(run):
    model, _ = run
    with pytest.raises(RenderError, match="even"):
        FrameRenderer(model, RenderOptions(width=95, height=64))
    with pytest.raises(
        RenderError, match=r"camera 'top' does not exist. Available: \['overview', 'side'\]"
    ):
        FrameRenderer(model, RenderOptions(camera="top"))


def test_the_renderer_leaves_the_simulators_model_alone():
    """The renderer recolours touched obstacles and sets visual scales on its own copy: the
    model the simulator steps keeps its colours and settings."""
    from planners.geometry import Obstacle
    from planners.robot_files import get_robot
    from sim.app.render import FrameRenderer, RenderOptions
    from sim.scene import SceneGeoms, scene_model

    model, _ = scene_model(get_robot("vx300"), [Obstacle.make("sphere", [0.3, 0.2, 0.3], [0.05])])
    rgba, width = model.geom_rgba.copy(), float(model.vis.scale.contactwidth)
    try:
        renderer = FrameRenderer(model, RenderOptions(width=64, height=48))
    except Exception as exc:  # no GL here: nothing to check
        pytest.skip(f"no off-screen GL: {exc}")
    renderer.model.geom_rgba[SceneGeoms.of(model).obstacle_geoms[0]] = [1, 0, 0, 1]
    renderer.close()
    assert np.array_equal(model.geom_rgba, rgba)
    assert float(model.vis.scale.contactwidth) == width


def test_run_videos_stream_both_runs_and_their_comparison(run, tmp_path):
    """Interleaved on one renderer, each run's video has the frames it has alone; the
    comparison puts them side by side, holds the shorter's last frame and carries the titles."""
    from sim.app.render import write_run_videos

    model, long = run
    robot = get_robot("vx300")
    move = joint_trajectory(np.array([robot.home, robot.home + 0.2]), Limits([3.0] * 5, [10.0] * 5))
    short = Simulator(model, robot).run(move, settle=0.0)
    options = RenderOptions(width=96, height=64, fps=10)
    renderer = _renderer(model, options)
    try:
        alone = {"shortest": list(renderer.iter_frames(short, "shortest", "A")),
                 "avoiding": list(renderer.iter_frames(long, "avoiding", "B"))}  # fmt: skip
        paths = write_run_videos(
            renderer, {"shortest": short, "avoiding": long}, {"shortest": "A", "avoiding": "B"},
            tmp_path,
        )  # fmt: skip
        again = list(renderer.iter_frames(long, "avoiding", "B"))
    finally:
        renderer.close()
    assert [p.name for p in paths] == ["shortest.mp4", "avoiding.mp4", "comparison.mp4"]
    ns, nl = len(alone["shortest"]), len(alone["avoiding"])
    assert 2 <= ns < nl
    videos = {name: read_video(p)[1] for name, p in zip(alone, paths, strict=False)}
    _, both = read_video(paths[2])
    assert both.shape == (nl, 64, 192, 3)
    for name, frames in alone.items():
        assert videos[name].shape == (len(frames), 64, 96, 3)
        err = np.abs(videos[name].astype(int) - np.stack(frames).astype(int)).mean()
        assert err < 6.0, err  # H.264 at crf 23: a few grey levels (the overlay's text, most)
    np.testing.assert_array_equal(np.stack(again), np.stack(alone["avoiding"]))  # no state kept
    held = np.stack(alone["shortest"] + [alone["shortest"][-1]] * (nl - ns))
    assert np.abs(both[:, :, :96].astype(int) - held.astype(int)).mean() < 6  # overlays included
    assert np.abs(both[:, :, 96:].astype(int) - videos["avoiding"].astype(int)).mean() < 6


def test_every_frame_says_its_path_its_time_and_its_legend(run):
    """The overlay: the title and the time in the top-left corner (a new time every frame),
    the legend in the bottom-left; the rest of the frame is the scene as drawn without it."""
    from sim.app.render import TRACE_RGBA

    model, sim = run
    options = RenderOptions(width=320, height=240, fps=10)
    renderer = _renderer(model, options)
    try:
        plain = list(renderer.iter_frames(sim, "avoiding", overlay=False))
        shown = list(renderer.iter_frames(sim, "avoiding", "obstacle-avoiding path"))
        overlay = renderer.overlay
    finally:
        renderer.close()
    legend = overlay.legend(TRACE_RGBA["avoiding"])
    assert legend.shape[0] > 3 * overlay.size  # three lines, readable: 1/28 of the height
    steps = frame_steps(sim, options.fps)
    titles = []
    for f, (a, b) in enumerate(zip(plain, shown, strict=True)):
        title = overlay.title("obstacle-avoiding path", float(sim.t[steps[f]]))
        th, tw = title.shape[:2]
        lh, lw = legend.shape[:2]
        np.testing.assert_array_equal(b[:th, :tw], title)
        np.testing.assert_array_equal(b[-lh:, :lw], legend)
        mask = np.ones(a.shape[:2], dtype=bool)
        mask[:th, :tw] = mask[-lh:, :lw] = False
        np.testing.assert_array_equal(a[mask], b[mask])
        titles.append(title.tobytes())
    assert len(set(titles)) == len(titles) > 2  # the time moves on every frame
    assert not np.array_equal(overlay.title("x", 0.0), overlay.title("x", 0.1))


def test_encoder_errors_name_the_file(tmp_path):
    from sim.app.render import VideoEncoder

    bad = tmp_path / "missing" / "v.mp4"
    with pytest.raises(RenderError, match=r"could not write .*missing/v\.mp4: ffmpeg exited"):
        with VideoEncoder(bad, (16, 16), 10) as video:
            video.add(np.zeros((16, 16, 3), np.uint8))
    with pytest.raises(RenderError, match=r"a frame must be 16x16x3 uint8, got \(8, 8, 3\)"):
        with VideoEncoder(tmp_path / "v.mp4", (16, 16), 10) as video:
            video.add(np.zeros((8, 8, 3), np.uint8))


def test_the_floor_drawn_with_few_quads_looks_as_with_a_fine_grid():
    """The floor plane's third size is only the spacing of the quads it is drawn with (lighting
    is per pixel, the checker is a texture): ours (reach / 2) gives the image of a 5 cm grid
    but for scattered pixels where a checker edge rounds the other way (measured 76 of
    307,200 at 640x480)."""
    import mujoco

    robot = get_robot("puma560")
    model, _ = scene_model(robot, [Obstacle.make("box", [0.5, 0.2, 0.3], [0.1, 0.1, 0.2])])
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    fine = copy.copy(model)
    fine.geom_size[floor, 2] = 0.05
    assert model.geom_size[floor, 2] > 10 * 0.05
    images = []
    for m in (model, fine):
        renderer = _renderer(m, RenderOptions(width=320, height=240))
        renderer.data.qpos[:] = robot.home
        mujoco.mj_forward(m, renderer.data)
        renderer.renderer.update_scene(renderer.data, camera="overview", scene_option=renderer.opt)
        images.append(renderer.draw().astype(int))
        renderer.close()
    differ = np.abs(images[0] - images[1]).max(axis=-1) > 0
    assert differ.mean() < 1e-3, differ.mean()


def _in_view(model, data, camera: str, points: np.ndarray, aspect: float) -> np.ndarray:
    """Whether each point (m, 3) projects inside the camera's image (MuJoCo's pinhole)."""
    cam = model.camera(camera).id
    R = data.cam_xmat[cam].reshape(3, 3)
    d = (np.asarray(points) - data.cam_xpos[cam]) @ R  # camera axes: it looks along -z
    depth = -d[:, 2]
    half = np.tan(np.radians(model.cam_fovy[cam]) / 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = d[:, 0] / depth, d[:, 1] / depth
    return (depth > 0) & (np.abs(y) <= half) & (np.abs(x) <= half * aspect)


def test_the_overview_camera_frames_every_obstacle_and_waypoint():
    """The demos and 24 generated scenes (both arms, every family): each obstacle (its
    bounding sphere's extreme points) and each waypoint lies inside the 640x480 overview."""
    from planners.generate import FAMILIES, SuiteOptions, generate_suite
    from planners.scenario import demo_scenarios, load_scenario, scenario_from_dict

    scenarios = [load_scenario(p) for p in demo_scenarios()]
    for robot in ("puma560", "vx300"):
        for k, family in enumerate(FAMILIES):
            for table in generate_suite(SuiteOptions(robot=robot, family=family), 2, seed=31 + k):
                scenarios.append(scenario_from_dict(table, source=table["name"]))
    for sc in scenarios:
        focus = [wp.position for wp in sc.waypoints]
        model, _ = scene_model(sc.robot, sc.obstacles, focus)
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        pts = [*focus]
        for ob in sc.obstacles:
            r = float(np.linalg.norm(ob.size))
            pts += [ob.position + r * e for e in np.vstack([np.eye(3), -np.eye(3)])]
        inside = _in_view(model, data, "overview", np.array(pts), 640 / 480)
        assert inside.all(), (sc.name, np.array(pts)[~inside])


def test_one_run_under_both_names_is_drawn_once_and_titled_with_both(run, tmp_path, monkeypatch):
    """Nothing blocked: the avoiding path is the shortest path and sim.evaluate hands the same
    run for both. Its frames are drawn once (not twice), the two videos are the same file,
    titled with both names, and the comparison shows it on both sides."""
    from sim.app.render import write_run_videos

    model, sim = run
    options = RenderOptions(width=96, height=64, fps=10)
    renderer = _renderer(model, options)
    drawn = []
    draw = renderer.draw
    monkeypatch.setattr(renderer, "draw", lambda: drawn.append(1) or draw())
    try:
        titles = {"shortest": "A", "avoiding": "B"}
        paths = write_run_videos(renderer, {"shortest": sim, "avoiding": sim}, titles, tmp_path)
        draws = len(drawn)
        expected = list(renderer.iter_frames(sim, "avoiding", "A = B (nothing blocked)"))
    finally:
        renderer.close()
    n = len(frame_steps(sim, options.fps))
    assert draws == n  # once per frame, not once per video
    assert paths[0].read_bytes() == paths[1].read_bytes()
    _, video = read_video(paths[0])
    _, both = read_video(paths[2])
    assert video.shape == (n, 64, 96, 3) and both.shape == (n, 64, 192, 3)
    assert np.abs(video.astype(int) - np.stack(expected).astype(int)).mean() < 6.0  # its title
    assert np.abs(both[:, :, :96].astype(int) - both[:, :, 96:].astype(int)).mean() < 3.0
