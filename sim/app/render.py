"""Off-screen renders of simulated runs as H.264 MP4s (EGL by default; see :mod:`sim`).

Each frame shows the arm at the simulated state, the end-effector trace so far (a polyline of
line segments), contact points, every obstacle the arm is touching turned yellow, and an
overlay (:class:`Overlay`): the path's title and the time, and a legend of those cues. The
comparison video puts two runs side by side in sync; a run that ends first holds its last frame.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import mujoco
import numpy as np

from planners.choices import ANTIALIAS
from planners.errors import RenderError
from sim.app.antialias import fxaa
from sim.app.backdrop import Backdrop
from sim.scene import OBSTACLE_RGBA, SceneGeoms
from sim.simulate import ROBOT_OBSTACLE, SimResult

HIT_RGBA = np.array([1.0, 0.85, 0.1, 1.0])
SLICES, STACKS = 20, 10  # tessellation of round geoms in renders (see FrameRenderer)
TRACE_EVERY = 40  # simulation steps between end-effector trace points (40 ms)
TRACE_RGBA = {"shortest": (0.05, 0.05, 0.05, 1.0), "avoiding": (0.1, 0.35, 1.0, 1.0)}
DEFAULT_TRACE = (0.2, 0.2, 0.2, 1.0)  # a run of another name's


@dataclass(frozen=True)
class RenderOptions:
    """``width`` x ``height`` [px] (even numbers, for H.264), ``fps``, ``camera`` name and
    ``antialias``: ``"fxaa"`` (:mod:`sim.app.antialias`, on the CPU after the GL has drawn the
    frame without multisampling), ``"msaa"`` (the GL's 4x multisampling, MuJoCo's default: free
    on a GPU, 2.4-2.8x a frame's cost on Mesa's software renderer) or ``"none"``."""

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str = "overview"
    antialias: str = "fxaa"

    def validate(self, model: mujoco.MjModel) -> None:
        if self.width < 16 or self.height < 16 or self.width % 2 or self.height % 2:
            raise RenderError(
                f"resolution must be even and >= 16 px, got {self.width}x{self.height}"
            )
        if self.antialias not in ANTIALIAS:
            raise RenderError(
                f"antialias must be one of {', '.join(ANTIALIAS)}, got {self.antialias!r}"
            )
        if not 1 <= self.fps <= 240:
            raise RenderError(f"fps must be in [1, 240], got {self.fps}")
        names = [model.camera(i).name for i in range(model.ncam)]
        if self.camera not in names:
            raise RenderError(f"camera {self.camera!r} does not exist. Available: {names}")


def check_backend() -> None:
    """Start (and close) a tiny off-screen context, so a missing GL backend is reported before
    any planning or simulation work rather than after it."""
    import os

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>"
    )
    try:
        renderer = mujoco.Renderer(model, 16, 16)
        try:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
        finally:  # a signal here too: its context is freed now, not by __del__ at exit
            renderer.close()
    except Exception as exc:
        raise RenderError(
            f"cannot start off-screen rendering with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: "
            f"{exc}. Install an EGL driver (e.g. Mesa's libegl1) or rerun with --no-render"
        ) from None


def frame_steps(result: SimResult, fps: int, duration: float | None = None) -> np.ndarray:
    """Indices of the simulation steps shown at each video frame (t = f / fps)."""
    duration = result.t[-1] if duration is None else duration
    frames = int(math.floor(duration * fps + 1e-9)) + 1
    times = np.arange(frames) / fps
    return np.clip(np.rint(times / result.timestep).astype(int), 0, len(result.t) - 1)


class FrameRenderer:
    """A ``mujoco.Renderer`` over its own copy of a scene's model and its own MjData, drawing
    recorded sim states (``SimResult.qpos``) with trace and contact cues; it never steps
    physics (that is :class:`sim.simulate.Simulator`'s alone).

    ``layered``: draw the static background once (:mod:`sim.app.backdrop`) where the view
    allows it and the antialiasing is not multisampled: the same frames at half the cost on a
    software renderer. False draws every frame whole."""

    def __init__(self, model: mujoco.MjModel, options: RenderOptions, layered: bool = True):
        options.validate(model)
        # Its own copy of the model: the renderer recolours touched obstacles and sets the
        # visual scales and buffer size, which must not leak into the simulator's model.
        model = copy.copy(model)
        # Round geoms with 20 slices x 10 stacks instead of MuJoCo's 28 x 16: at 640x480 the
        # frames look the same, and on a software renderer (llvmpipe) a frame costs 15 % less
        # (measured: 35 -> 31.5 CPU-ms, 21 -> 18.4 ms; the triangles, not only the pixels, cost).
        model.vis.quality.numslices = min(model.vis.quality.numslices, SLICES)
        model.vis.quality.numstacks = min(model.vis.quality.numstacks, STACKS)
        if options.antialias != "msaa":
            # No multisampling: on llvmpipe 4x MSAA was 16.6 of the Puma demo's CPU-s against
            # 5.9 without it (322 frames); FXAA then costs ~3 ms a frame (sim.app.antialias).
            model.vis.quality.offsamples = 0
        elif model.vis.quality.offsamples == 0:
            model.vis.quality.offsamples = 4
        if (
            model.vis.global_.offwidth < options.width
            or model.vis.global_.offheight < options.height
        ):
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, options.width)
            model.vis.global_.offheight = max(model.vis.global_.offheight, options.height)
        try:
            self.renderer = mujoco.Renderer(model, options.height, options.width, max_geom=20000)
        except Exception as exc:  # no GL context: EGL/OSMesa/GLFW missing
            import os

            raise RenderError(
                f"cannot start off-screen rendering with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: "
                f"{exc}. Install an EGL driver (e.g. Mesa's libegl1) or rerun with --no-render"
            ) from None
        try:
            self._setup(model, options, layered)
        except BaseException:  # a signal, say: the context is freed now, not by __del__ at exit
            self.renderer.close()
            raise

    def _setup(self, model, options: RenderOptions, layered: bool) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.options = options
        self.opt = mujoco.MjvOption()
        self.opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] = True
        self.opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]  # world, obstacles, visual; not collision/sites
        self.obstacle_geoms = SceneGeoms.of(model).obstacle_geoms
        # Obstacles opaque: MuJoCo draws a translucent geom twice over what is behind it, so
        # OBSTACLE_RGBA's alpha of 0.85 showed 2 % of it (1 - 0.15 ** 2 opaque; measured on the
        # demos: at most 5 of 255 levels apart from opaque), and an opaque obstacle leaves the
        # background to be drawn once (Backdrop).
        model.geom_rgba[self.obstacle_geoms, 3] = 1.0
        self.base_rgba = model.geom_rgba.copy()
        self.overlay = Overlay(options.height)
        model.vis.scale.contactwidth = 0.04
        model.vis.scale.contactheight = 0.01
        self.backdrop = None
        if layered and options.antialias != "msaa":
            drawn = [HIT_RGBA, model.vis.rgba.contactpoint, DEFAULT_TRACE, *TRACE_RGBA.values()]
            self.backdrop = Backdrop.make(self.renderer, model, self.data, options.camera,
                                          self.opt, np.array(drawn), self.obstacle_geoms,
                                          antialias=options.antialias == "fxaa")  # fmt: skip

    def close(self) -> None:
        self.renderer.close()

    def iter_frames(
        self, result: SimResult, name: str, title: str | None = None, overlay: bool = True
    ) -> Iterator[np.ndarray]:
        """The run's frames, (height, width, 3) uint8 each, one at a time (``t = f / fps``),
        with the :class:`Overlay` (``title``, default the path's name, and the time; the
        legend) unless ``overlay`` is False.

        Each frame sets the whole drawing state (pose, obstacle colours, trace), so the
        iterators of several runs may be interleaved on one renderer."""
        m, d = self.model, self.data
        steps = frame_steps(result, self.options.fps)
        legend = self.overlay.legend(TRACE_RGBA.get(name, DEFAULT_TRACE)) if overlay else None
        hits = result.contacts.of_kind(ROBOT_OBSTACLE)
        hit_steps = result.contacts.step[hits]
        hit_obstacles = result.contacts.obstacle[hits]
        trace_rgba = np.array(TRACE_RGBA.get(name, DEFAULT_TRACE), dtype=np.float32)
        try:
            for f, k in enumerate(steps):
                d.qpos[:] = result.qpos[k]
                d.qvel[:] = 0.0
                mujoco.mj_forward(m, d)
                m.geom_rgba[:] = self.base_rgba
                lo = steps[f - 1] if f else 0
                touched = np.unique(hit_obstacles[(hit_steps >= lo) & (hit_steps <= k)])
                for o in touched:
                    m.geom_rgba[self.obstacle_geoms[int(o)]] = HIT_RGBA
                self.renderer.update_scene(d, camera=self.options.camera, scene_option=self.opt)
                self._trace(result.ee[: k + 1 : TRACE_EVERY], trace_rgba)
                frame = self.draw()
                if overlay:
                    paste(frame, self.overlay.title(title or name, float(result.t[k])))
                    paste(frame, legend, bottom=True)
                yield frame
        finally:
            m.geom_rgba[:] = self.base_rgba

    def draw(self) -> np.ndarray:
        """The renderer's current scene as a new (height, width, 3) uint8 frame, under the
        options' antialiasing, before the overlay."""
        if self.backdrop is not None:
            return self.backdrop.render()
        frame = self.renderer.render()  # the renderer's own buffer: filtered or copied
        return fxaa(frame) if self.options.antialias == "fxaa" else frame.copy()

    def _trace(self, points: np.ndarray, rgba: np.ndarray) -> None:
        scene = self.renderer.scene
        for a, b in zip(points[:-1], points[1:], strict=True):
            if scene.ngeom >= scene.maxgeom:
                break
            g = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(
                g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.zeros(9), rgba
            )
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, 3.0, a, b)  # lines: no shadow pass
            g.category = mujoco.mjtCatBit.mjCAT_DECOR
            scene.ngeom += 1


class Overlay:
    """What every frame says about itself: the path's title and the time (top left), and a
    legend of the cues drawn (bottom left): obstacles, an obstacle the arm touches, the tool's
    path so far. Text in Pillow's scalable default font, its size 1/28 of the frame height
    (17 px at 480), white on a dark box."""

    def __init__(self, height: int):
        from PIL import ImageFont

        self.size = max(9, height // 28)
        try:
            self.font = ImageFont.load_default(size=self.size)
        except (TypeError, OSError):  # an old Pillow, or one without FreeType: the bitmap font
            self.font = ImageFont.load_default()

    def text_patch(self, lines: list[tuple[str, tuple | None]]) -> np.ndarray:
        """Lines of (text, swatch RGBA or None), one under the other -> (h, w, 3) uint8."""
        from PIL import Image, ImageDraw

        pad, gap = max(2, self.size // 4), max(1, self.size // 6)
        sw = self.size if any(c is not None for _, c in lines) else 0
        draw = ImageDraw.Draw(Image.new("RGB", (1, 1)))
        widths = [draw.textlength(t, font=self.font) for t, _ in lines]
        h = pad * 2 + len(lines) * (self.size + gap)
        w = int(pad * 3 + sw + max(widths))
        im = Image.new("RGB", (w, h), (20, 20, 24))
        d = ImageDraw.Draw(im)
        for k, (text, colour) in enumerate(lines):
            y = pad + k * (self.size + gap)
            if colour is not None:
                rgb = tuple(int(255 * c) for c in colour[:3])
                d.rectangle(
                    [pad, y + 2, pad + sw - 2, y + self.size - 2], fill=rgb, outline=(230, 230, 230)
                )
            d.text((pad * 2 + sw if sw else pad, y), text, fill=(255, 255, 255), font=self.font)
        return np.asarray(im)

    def title(self, title: str, t: float) -> np.ndarray:
        return self.text_patch([(f"{title}   t = {t:5.2f} s", None)])

    def legend(self, trace_rgba) -> np.ndarray:
        return self.text_patch([
            ("obstacle", OBSTACLE_RGBA),
            ("obstacle touched", tuple(HIT_RGBA)),
            ("tool path so far", tuple(trace_rgba)),
        ])  # fmt: skip


def paste(frame: np.ndarray, patch: np.ndarray, bottom: bool = False) -> np.ndarray:
    """``patch`` into ``frame``'s top-left (or bottom-left) corner, cropped to fit."""
    h, w = min(patch.shape[0], frame.shape[0]), min(patch.shape[1], frame.shape[1])
    rows = slice(frame.shape[0] - h, None) if bottom else slice(0, h)
    frame[rows, :w] = patch[:h, :w]
    return frame


# x264's "veryfast" preset: on these frames (flat shading, a static background) it encodes
# 1.8x faster than the default "medium" and, at the same constant quality (crf 23), gives
# smaller files (measured: 173 frames 640x480, 0.58 s / 101 kB -> 0.31 s / 81 kB).
ENCODER_ARGS = ("-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p")


QUEUED_FRAMES = 4  # frames an encoder's writer thread may hold before add() waits


class VideoEncoder:
    """An H.264 MP4 written by an ffmpeg process (the binary imageio-ffmpeg ships) that reads
    (height, width, 3) uint8 RGB frames from a pipe: ``with VideoEncoder(path, shape, fps) as
    video: video.add(frame)``. On leaving with an error, ffmpeg is killed.

    A thread feeds the pipe from a short queue, so the caller renders the next frame while
    ffmpeg reads the last (a frame is ~1 MB, the pipe holds 64 kB: written straight, the
    renderer waited for ffmpeg; measured, the Puma demo's renders 7.6-7.8 -> 7.4-7.5 s in one
    process, no difference measurable beside a second worker). ffmpeg runs in a session of its own, so a
    terminal's Ctrl-C reaches armsim (which then stops it and removes the unfinished folder)
    instead of killing the encoder mid-frame and turning the interruption into a write
    error."""

    def __init__(self, path: Path, shape: tuple[int, int], fps: int):
        import queue
        import subprocess
        import tempfile
        import threading

        import imageio_ffmpeg

        self.path, self.shape = Path(path), tuple(shape)
        h, w = self.shape
        self._log = tempfile.TemporaryFile()  # ffmpeg's messages: a file cannot fill up
        command = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-v", "error", "-y"]
        command += ["-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", str(fps)]
        command += ["-i", "-", "-an", *ENCODER_ARGS, str(self.path)]
        try:
            self._proc = subprocess.Popen(
                command, stdin=subprocess.PIPE, stderr=self._log, start_new_session=True
            )
        except OSError as exc:
            self._log.close()
            raise RenderError(f"could not start ffmpeg for {self.path}: {exc}") from None
        self._queue: queue.Queue = queue.Queue(QUEUED_FRAMES)
        self._broken = False
        self._feeder = threading.Thread(target=self._feed, daemon=True)
        self._feeder.start()

    def _feed(self) -> None:
        while (frame := self._queue.get()) is not None:
            if self._broken:
                continue  # drain: add() reports the failure
            try:
                self._proc.stdin.write(frame.data)
            except OSError:  # BrokenPipeError among them: ffmpeg has gone
                self._broken = True

    def add(self, frame: np.ndarray) -> None:
        """Queue a copy of ``frame`` (the caller may reuse its array)."""
        if frame.shape != (*self.shape, 3) or frame.dtype != np.uint8:
            raise RenderError(
                f"{self.path}: a frame must be {self.shape[0]}x{self.shape[1]}x3 uint8, "
                f"got {frame.shape} {frame.dtype}"
            )
        if self._broken:
            raise RenderError(f"could not write {self.path}: {self._message()}")
        self._queue.put(np.array(frame, order="C", copy=True))

    def close(self) -> None:
        """Finish the file; a RenderError with ffmpeg's message if it failed."""
        self._queue.put(None)
        self._feeder.join()
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        code = self._proc.wait()
        message = self._message()
        self._log.close()
        if code or self._broken:
            raise RenderError(f"could not write {self.path}: ffmpeg exited {code}: {message}")

    def kill(self) -> None:
        self._broken = True  # the feeder drops what is queued
        self._proc.kill()  # a write blocked in the pipe fails at once
        self._queue.put(None)
        self._feeder.join()
        self._proc.wait()
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        self._log.close()

    def _message(self) -> str:
        self._log.seek(0)
        text = self._log.read().decode(errors="replace").strip().splitlines()
        return text[-1] if text else "no message"

    def __enter__(self) -> VideoEncoder:
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            self.close()
        else:
            self.kill()


def write_run_videos(
    renderer: FrameRenderer,
    runs: dict[str, SimResult],
    titles: dict[str, str],
    folder: Path,
    progress: Callable[[int], None] | None = None,
) -> list[Path]:
    """``folder/<name>.mp4`` for each of the two ``runs`` and ``folder/comparison.mp4`` with
    both side by side (each frame titled ``titles[name]`` with its time and the legend, in
    sync; the shorter run holds its last frame).

    Frames stream to ffmpeg encoders as they are drawn, so encoding runs beside rendering (in
    ffmpeg's processes) and memory holds one frame per run, not the videos. Where both names
    hold the same run (nothing was blocked, so the avoiding path is the shortest path), its
    frames are drawn once, in the second name's colours and titled with both names, and the
    second video is a copy of the first."""
    import shutil

    (a, run_a), (b, run_b) = runs.items()
    fps = renderer.options.fps
    shape = (renderer.options.height, renderer.options.width)
    paths = [folder / f"{a}.mp4", folder / f"{b}.mp4", folder / "comparison.mp4"]
    if run_a is run_b:
        title = f"{titles[a]} = {titles[b]} (nothing blocked)"
        with (
            VideoEncoder(paths[0], shape, fps) as alone,
            VideoEncoder(paths[2], (shape[0], 2 * shape[1]), fps) as both,
        ):
            for frame in renderer.iter_frames(run_b, b, title):
                alone.add(frame)
                both.add(np.concatenate([frame, frame], axis=1))
                if progress:
                    progress(2)
        shutil.copyfile(paths[0], paths[1])
        return paths
    n = max(len(frame_steps(run_a, fps)), len(frame_steps(run_b, fps)))
    with (
        VideoEncoder(paths[0], shape, fps) as wa,
        VideoEncoder(paths[1], shape, fps) as wb,
        VideoEncoder(paths[2], (shape[0], 2 * shape[1]), fps) as both,
    ):
        frames_a = renderer.iter_frames(run_a, a, titles[a])
        frames_b = renderer.iter_frames(run_b, b, titles[b])
        last_a = last_b = None
        for _ in range(n):
            fa = next(frames_a, None)
            fb = next(frames_b, None)
            for frame, writer in ((fa, wa), (fb, wb)):
                if frame is not None:
                    writer.add(frame)
                    if progress:
                        progress(1)
            last_a = last_a if fa is None else fa
            last_b = last_b if fb is None else fb
            both.add(np.concatenate([last_a, last_b], axis=1))  # each titled by its overlay
    return paths
