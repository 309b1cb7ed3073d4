"""Off-screen renders of simulated runs as H.264 MP4s (EGL by default; see :mod:`sim`).

Each frame shows the arm at the simulated state, the end-effector trace so far (a polyline of
thin capsules), contact points, and every obstacle the arm is touching turned yellow. The
comparison video puts two runs side by side in sync; a run that ends first holds its last frame.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from sim.errors import RenderError
from sim.scene import SceneGeoms
from sim.simulate import ROBOT_OBSTACLE, SimResult

HIT_RGBA = np.array([1.0, 0.85, 0.1, 1.0])
TRACE_EVERY = 40  # simulation steps between end-effector trace points (40 ms)
TRACE_RGBA = {"shortest": (0.05, 0.05, 0.05, 1.0), "avoiding": (0.1, 0.35, 1.0, 1.0)}


@dataclass(frozen=True)
class RenderOptions:
    """``width`` x ``height`` [px] (even numbers, for H.264), ``fps``, ``camera`` name."""

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str = "overview"

    def validate(self, model: mujoco.MjModel) -> None:
        if self.width < 16 or self.height < 16 or self.width % 2 or self.height % 2:
            raise RenderError(
                f"resolution must be even and >= 16 px, got {self.width}x{self.height}"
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
        renderer.update_scene(mujoco.MjData(model))
        renderer.render()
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
    physics (that is :class:`sim.simulate.Simulator`'s alone)."""

    def __init__(self, model: mujoco.MjModel, options: RenderOptions):
        options.validate(model)
        # Its own copy of the model: the renderer recolours touched obstacles and sets the
        # visual scales and buffer size, which must not leak into the simulator's model.
        model = copy.copy(model)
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
        self.model = model
        self.data = mujoco.MjData(model)
        self.options = options
        self.opt = mujoco.MjvOption()
        self.opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] = True
        self.opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]  # world, obstacles, visual; not collision/sites
        self.obstacle_geoms = SceneGeoms.of(model).obstacle_geoms
        self.base_rgba = model.geom_rgba.copy()
        model.vis.scale.contactwidth = 0.04
        model.vis.scale.contactheight = 0.01

    def close(self) -> None:
        self.renderer.close()

    def frames(
        self,
        result: SimResult,
        name: str,
        n_frames: int | None = None,
        progress: Callable[[int], None] | None = None,
    ) -> list[np.ndarray]:
        """Render a run; with ``n_frames`` longer than the run, the last frame is held."""
        m, d = self.model, self.data
        steps = frame_steps(result, self.options.fps)
        hits = result.contacts.of_kind(ROBOT_OBSTACLE)
        hit_steps = result.contacts.step[hits]
        hit_obstacles = result.contacts.obstacle[hits]
        trace_rgba = np.array(TRACE_RGBA.get(name, (0.2, 0.2, 0.2, 1.0)), dtype=np.float32)
        out = []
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
            out.append(self.renderer.render().copy())
            if progress:
                progress(1)
        m.geom_rgba[:] = self.base_rgba
        while n_frames is not None and len(out) < n_frames:
            out.append(out[-1])
        return out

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


def label(frames: list[np.ndarray], text: str) -> list[np.ndarray]:
    """Write ``text`` in the top-left corner of every frame (Pillow, which matplotlib brings)."""
    from PIL import Image, ImageDraw

    out = []
    for fr in frames:
        im = Image.fromarray(fr)
        draw = ImageDraw.Draw(im)
        draw.rectangle([0, 0, 8 + 7 * len(text), 20], fill=(0, 0, 0))
        draw.text((4, 4), text, fill=(255, 255, 255))
        out.append(np.asarray(im))
    return out


def side_by_side(left: list[np.ndarray], right: list[np.ndarray]) -> list[np.ndarray]:
    """Frames of two runs next to each other, in sync; the shorter holds its last frame."""
    n = max(len(left), len(right))
    pad = lambda fr: fr + [fr[-1]] * (n - len(fr))  # noqa: E731
    return [np.concatenate([a, b], axis=1) for a, b in zip(pad(left), pad(right), strict=True)]


def write_video(path: Path, frames: list[np.ndarray], fps: int) -> None:
    """H.264 MP4 through mediapy, with the ffmpeg binary shipped by imageio-ffmpeg."""
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    try:
        mediapy.write_video(str(path), frames, fps=fps, codec="h264", crf=23)
    except Exception as exc:
        raise RenderError(f"could not write {path}: {exc}") from None
