"""FXAA (sim.app.antialias): it leaves flat and low-contrast pixels alone, smooths a hard edge
towards its true coverage, respects the frame's symmetries, and on a rendered scene comes as
close to a 16-samples-a-pixel reference as the GL's 4x multisampling does."""

import copy

import mujoco
import numpy as np
import pytest

from planners import get_robot
from planners.errors import RenderError
from planners.geometry import Obstacle
from sim.app.antialias import fxaa
from sim.app.render import FrameRenderer, RenderOptions
from sim.scene import scene_model


def _half_plane(h, w, angle, offset, samples=1):
    """A white half-plane on black, edge at ``angle`` [rad] through the frame's centre moved
    by ``offset`` [px]: each pixel the fraction of its ``samples`` x ``samples`` sub-samples
    inside (1: aliased; 16: nearly the exact coverage), as (h, w, 3) floats in [0, 255]."""
    s = (np.arange(samples) + 0.5) / samples
    y = (np.arange(h)[:, None, None, None] + s[None, None, :, None]) - h / 2
    x = (np.arange(w)[None, :, None, None] + s[None, None, None, :]) - w / 2
    inside = (np.cos(angle) * y - np.sin(angle) * x) > offset
    cover = inside.mean(axis=(2, 3))
    return np.repeat(255.0 * cover[..., None], 3, axis=-1)


def test_flat_and_gently_shaded_frames_come_back_unchanged():
    rng = np.random.default_rng(0)
    flat = np.full((24, 32, 3), 117, np.uint8)
    assert np.array_equal(fxaa(flat), flat)
    ramp = np.repeat(np.linspace(60, 90, 32)[None, :, None], 24, 0).repeat(3, 2).astype(np.uint8)
    assert np.array_equal(fxaa(ramp), ramp)  # contrast below the threshold
    noise = (100 + rng.integers(0, 3, (24, 32, 3))).astype(np.uint8)
    assert np.array_equal(fxaa(noise), noise)


@pytest.mark.parametrize("angle", [0.15, 0.4, 0.7, 1.1, 2.0, 2.6])
def test_a_hard_edge_moves_towards_its_true_coverage(angle):
    """On stair-stepped edges at six angles, FXAA's error against the exact coverage (16 x 16
    sub-samples) is well below the aliased frame's, and it changes only pixels near the edge."""
    aliased = _half_plane(48, 64, angle, 0.3).astype(np.uint8)
    truth = _half_plane(48, 64, angle, 0.3, samples=16)
    smooth = fxaa(aliased).astype(float)
    edge = np.abs(truth - aliased).max(-1) > 1
    before = np.abs(aliased - truth).max(-1)[edge].mean()
    after = np.abs(smooth - truth).max(-1)[edge].mean()
    assert after < 0.75 * before, (before, after)
    far = np.abs(truth - np.roll(truth, 3, 0)).max(-1) + np.abs(truth - np.roll(truth, -3, 0)).max(-1)
    far += np.abs(truth - np.roll(truth, 3, 1)).max(-1) + np.abs(truth - np.roll(truth, -3, 1)).max(-1)
    assert np.array_equal(smooth[far == 0], aliased[far == 0].astype(float))


def test_it_commutes_with_the_frames_symmetries():
    """Transposed or mirrored in, transposed or mirrored out (to one level of rounding): an x
    and y swapped in the code would break this."""
    rng = np.random.default_rng(1)
    img = (rng.random((30, 40, 3)) > 0.6).astype(np.uint8) * 200 + 20
    img[5:20, 8:30] = [250, 40, 40]
    base = fxaa(img).astype(int)
    for flip in (lambda a: a.transpose(1, 0, 2), lambda a: a[::-1], lambda a: a[:, ::-1]):
        other = flip(fxaa(np.ascontiguousarray(flip(img))).astype(int))
        assert np.abs(other - base).max() <= 1


def test_it_checks_its_arrays():
    with pytest.raises(ValueError, match="height, width, 3"):
        fxaa(np.zeros((8, 8), np.uint8))
    img = np.zeros((8, 8, 3), np.uint8)
    with pytest.raises(ValueError, match="separate"):
        fxaa(img, out=img)


def _frames(model, qs, **options):
    try:
        renderer = FrameRenderer(model, RenderOptions(**options))
    except RenderError as exc:
        pytest.skip(f"no GL backend could start here: {exc}")
    out = []
    try:
        for q in qs:
            renderer.data.qpos[:] = q
            mujoco.mj_forward(renderer.model, renderer.data)
            renderer.renderer.update_scene(renderer.data, camera="overview", scene_option=renderer.opt)
            out.append(renderer.draw())
        samples = renderer.model.vis.quality.offsamples
    finally:
        renderer.close()
    return np.array(out), samples


def test_on_a_rendered_scene_it_is_as_close_to_supersampling_as_msaa():
    """A Puma among three obstacles, three poses, 320x240: against the same frames drawn at
    4x the resolution without multisampling and averaged 4x4 (16 samples a pixel), on the
    pixels where aliasing shows, FXAA takes away at least 60 % of the aliased frames' RMS error
    that 4x MSAA takes away (measured: 75 %, 31.9 -> 18.0 against 13.3). The renderer asks the
    GL for no multisampling under FXAA, and for 4x under MSAA."""
    robot = get_robot("puma560")
    obstacles = [Obstacle.make("box", [0.45, 0.2, 0.3], [0.06, 0.06, 0.1]),
                 Obstacle.make("sphere", [0.3, -0.3, 0.5], [0.07]),
                 Obstacle.make("cylinder", [-0.2, 0.4, 0.2], [0.05, 0.2])]  # fmt: skip
    model, _ = scene_model(robot, obstacles)
    qs = [robot.home, robot.home + 0.4, robot.home - 0.3]
    big = copy.copy(model)
    big.vis.global_.offwidth, big.vis.global_.offheight = 1280, 960
    ref, _ = _frames(big, qs, width=1280, height=960, antialias="none")
    ref = ref.reshape(3, 240, 4, 320, 4, 3).astype(float).mean(axis=(2, 4))
    aliased, none_samples = _frames(model, qs, width=320, height=240, antialias="none")
    msaa, msaa_samples = _frames(model, qs, width=320, height=240, antialias="msaa")
    _, fxaa_samples = _frames(model, qs[:1], width=320, height=240, antialias="fxaa")
    assert (none_samples, fxaa_samples, msaa_samples) == (0, 0, 4)
    smooth = np.array([fxaa(f) for f in aliased])
    edge = np.abs(ref - aliased).max(-1) > 8
    assert edge.mean() > 0.005  # the frames have edges to judge

    def rms(frames):
        return float(np.sqrt((np.abs(frames.astype(float) - ref).max(-1)[edge] ** 2).mean()))

    none, multi, ours = rms(aliased), rms(msaa), rms(smooth)
    assert none - ours >= 0.6 * (none - multi), (none, multi, ours)


def test_the_renderers_frames_are_filtered():
    """``iter_frames`` under ``antialias="fxaa"`` gives FXAA of the frames drawn without
    multisampling."""
    from planners.limits import Limits
    from planners.trajectory import joint_trajectory
    from sim.simulate import Simulator

    robot = get_robot("vx300")
    model, _ = scene_model(robot, [Obstacle.make("sphere", [0.3, 0.2, 0.3], [0.05])])
    traj = joint_trajectory(np.array([robot.home, robot.home + 0.3]), Limits([3.0] * 5, [10.0] * 5))
    sim = Simulator(model, robot).run(traj, settle=0.0)
    frames = {}
    for antialias in ("none", "fxaa"):
        try:
            renderer = FrameRenderer(model, RenderOptions(96, 64, 10, antialias=antialias))
        except RenderError as exc:
            pytest.skip(f"no GL backend could start here: {exc}")
        try:
            frames[antialias] = np.array(list(renderer.iter_frames(sim, "avoiding", overlay=False)))
        finally:
            renderer.close()
    assert len(frames["fxaa"]) >= 3
    assert np.array_equal(frames["fxaa"], np.array([fxaa(f) for f in frames["none"]]))
    assert not np.array_equal(frames["fxaa"], frames["none"])


def test_bad_antialias_is_refused():
    model, _ = scene_model(get_robot("vx300"), [])
    with pytest.raises(RenderError, match="antialias must be one of fxaa, msaa, none, got 'ssaa'"):
        FrameRenderer(model, RenderOptions(antialias="ssaa"))


def test_a_part_of_a_frame_filters_as_the_whole_does_beyond_its_reach():
    """Each output pixel reads only the pixels within REACH of it, with weights that depend on
    offsets, not on where the pixel lies: a crop's filtered interior is the whole frame's, bit
    for bit (the backdrop filters only the part of a frame that moved). Noise and hard-edged
    shapes make every pixel an edge; crops at odd offsets and against the frame's borders."""
    from sim.app.antialias import REACH

    rng = np.random.default_rng(5)
    frame = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    yy, xx = np.mgrid[:120, :160]
    frame[(yy - 60) ** 2 + (xx - 70) ** 2 < 900] = [250, 240, 30]  # a disc, its edge at every angle
    frame[(yy > 3 * xx - 100) & (yy < 3 * xx - 60)] = 10  # a steep bar
    whole = fxaa(frame)
    for r0, r1, c0, c1 in ((17, 101, 33, 150), (0, 77, 0, 91), (45, 120, 59, 160), (9, 30, 101, 127)):
        part = fxaa(np.ascontiguousarray(frame[r0:r1, c0:c1]))
        a0, a1 = (r0 + REACH if r0 else 0), (r1 - REACH if r1 < 120 else 120)
        b0, b1 = (c0 + REACH if c0 else 0), (c1 - REACH if c1 < 160 else 160)
        np.testing.assert_array_equal(part[a0 - r0 : a1 - r0, b0 - c0 : b1 - c0], whole[a0:a1, b0:b1])
    assert (whole != frame).mean() > 0.3  # the filter changed much of it
