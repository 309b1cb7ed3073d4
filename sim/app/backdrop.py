"""A video's static background drawn once: each frame draws only what moves and takes the rest,
pixel by pixel, from the background by the depth test the GL would have made.

On a machine without a GPU, Mesa's software renderer lights every pixel in a shader; the floor
and the sky cover most of a frame and cost most of it: 9.3-9.9 of a 640x480 frame's CPU-ms on
the demos, 3.7-3.9 ms without them (measured with ``LP_NUM_THREADS=0``; the composite adds
~0.9 ms). With a fixed camera, fixed lights, no shadows and no reflections, those pixels are the
same in every frame. A :class:`Backdrop` draws the static geoms (welded to the world, opaque,
not an obstacle: the renderer recolours obstacles the arm touches) and the skybox once, keeping
colour and depth; each frame then draws the rest over an empty buffer, and a pixel shows the
frame's colour where its depth is at least the background's (MuJoCo's classic renderer draws
with reversed depth, ``GL_GEQUAL``, the floor before the arm), else the background's.

Without multisampling (``antialias`` ``"fxaa"`` or ``"none"``) every pixel is one surface's, so
the composite is the frame the GL would have drawn whole: the test holds them equal bit for bit
on the demos' frames. Only where a background surface and a moving one coincide to the last bit
of depth could they differ, if the background geom came after the moving one in the model.
Translucent moving geoms would blend over the empty buffer instead of the background, so a scene
with any is drawn whole (:meth:`Backdrop.make` returns None), as are scenes whose camera or
lights move, or with shadows or reflections.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.app.antialias import REACH, fxaa

OPAQUE = 0.995  # MuJoCo draws a geom in its transparent pass below this alpha


def effective_rgba(model: mujoco.MjModel, kind: str = "geom") -> np.ndarray:
    """(n, 4) the colour MuJoCo draws each geom (or ``kind="site"``) with: its own ``rgba``
    unless that is the default (0.5, 0.5, 0.5, 1) and it has a material, then the material's."""
    rgba = getattr(model, f"{kind}_rgba").copy()
    matid = getattr(model, f"{kind}_matid")
    default = np.all(rgba == np.float32([0.5, 0.5, 0.5, 1.0]), axis=1) & (matid >= 0)
    rgba[default] = model.mat_rgba[matid[default]]
    return rgba


def _shown(groups: np.ndarray, visible) -> np.ndarray:
    """Which of the elements in ``groups`` an option's group flags ``visible`` show."""
    visible = np.asarray(visible)
    return visible[np.clip(groups, 0, len(visible) - 1)].astype(bool)


def static_view(model: mujoco.MjModel, camera: int) -> bool:
    """Whether what a frame shows of the world's static geoms is the same at every pose: the
    camera (id, or -1 the free camera) and every light fixed to the world, nothing cast
    shadows, nothing reflective."""
    fixed = mujoco.mjtCamLight.mjCAMLIGHT_FIXED
    if camera >= 0 and (
        model.cam_mode[camera] != fixed or model.body_weldid[model.cam_bodyid[camera]] != 0
    ):
        return False
    lights = model.light_active.astype(bool)
    if np.any(model.light_castshadow[lights]):
        return False
    if np.any(model.light_mode[lights] != fixed) or np.any(
        model.body_weldid[model.light_bodyid[lights]] != 0
    ):
        return False
    return not np.any(model.mat_reflectance > 0)


class Backdrop:
    """The background of one camera's frames (see the module's docstring), for one
    ``mujoco.Renderer`` of ``height`` x ``width`` over a model this object may regroup: the
    static geoms move to a geom group the frames' option hides."""

    def __init__(self, renderer: mujoco.Renderer, hidden: int, static: np.ndarray):
        self.renderer, self.hidden, self.static = renderer, hidden, static
        self.smooth: np.ndarray | None = None  # the background under FXAA, top row first
        h, w = renderer.height, renderer.width
        self.rect = mujoco.MjrRect(0, 0, w, h)
        self.rgb = np.empty((h, w, 3), np.uint8)  # GL row order (bottom row first)
        self.depth = np.empty((h, w), np.float32)
        self._front = np.empty((h, w, 3), np.uint8)
        self._front_depth = np.empty((h, w), np.float32)

    @staticmethod
    def make(
        renderer: mujoco.Renderer,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        camera: str,
        option: mujoco.MjvOption,
        moving_rgba: np.ndarray,
        recoloured: np.ndarray,
        antialias: bool = False,
    ) -> Backdrop | None:
        """Draw the background of ``camera``'s frames as ``option`` shows them, or None where
        frames must be drawn whole. ``moving_rgba``: (k, 4) every colour drawn besides the
        model's geoms (decorations, contact points); ``recoloured``: geom ids the caller
        recolours between frames (never background); ``antialias``: frames are given under
        FXAA (:meth:`render`)."""
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if not static_view(model, cam) or not hasattr(renderer, "_mjr_context"):
            return None
        if option.flags[mujoco.mjtVisFlag.mjVIS_TRANSPARENT]:
            return None
        hidden = np.flatnonzero(np.asarray(option.geomgroup) == 0)
        if not len(hidden):
            return None
        shown = _shown(model.geom_group, option.geomgroup)
        opaque = effective_rgba(model)[:, 3] >= OPAQUE
        static = shown & opaque & (model.body_weldid[model.geom_bodyid] == 0)
        static[recoloured] = False
        if not static.any() or np.any(shown & ~static & ~opaque):
            return None  # nothing to gain, or a translucent moving geom
        sites = _shown(model.site_group, option.sitegroup)  # drawn with each frame
        if np.any(effective_rgba(model, "site")[sites, 3] < OPAQUE):
            return None
        if np.any(np.asarray(moving_rgba)[:, 3] < OPAQUE):
            return None
        backdrop = Backdrop(renderer, int(hidden[0]), static)
        backdrop._draw_background(model, data, camera)
        if antialias:
            backdrop.smooth = fxaa(np.ascontiguousarray(backdrop.rgb[::-1]))
        return backdrop

    def _draw_background(self, model: mujoco.MjModel, data: mujoco.MjData, camera: str) -> None:
        only = mujoco.MjvOption()  # no decorations: nothing of a pose is drawn into it
        only.geomgroup[:] = 0
        only.geomgroup[0] = 1
        only.sitegroup[:] = 0
        group = model.geom_group.copy()
        model.geom_group[:] = np.where(self.static, 0, self.hidden)
        try:
            mujoco.mj_forward(model, data)
            self.renderer.update_scene(data, camera=camera, scene_option=only)
            self._render(self.rgb, self.depth, skybox=True)
        finally:
            model.geom_group[:] = np.where(self.static, self.hidden, group)

    def _render(self, rgb: np.ndarray, depth: np.ndarray, skybox: bool) -> None:
        r = self.renderer
        scene = r.scene
        flag = mujoco.mjtRndFlag.mjRND_SKYBOX
        was = scene.flags[flag]
        scene.flags[flag] = skybox
        try:
            if r._gl_context:
                r._gl_context.make_current()
            mujoco.mjr_render(self.rect, scene, r._mjr_context)
            mujoco.mjr_readPixels(rgb, depth, self.rect, r._mjr_context)
        finally:
            scene.flags[flag] = was

    def render(self) -> np.ndarray:
        """The frame of the renderer's current scene (updated with the static geoms hidden),
        (height, width, 3) uint8, top row first, a new array; under FXAA where :meth:`make`
        was asked for it.

        FXAA reads at most :data:`sim.app.antialias.REACH` pixels around each pixel, so
        beyond that distance from every moving pixel the filtered frame is the filtered
        background: the filter runs on the moving pixels' bounding box grown by REACH (and
        reads REACH further), the rest is copied from the background's."""
        self._render(self._front, self._front_depth, skybox=False)
        front = np.flatnonzero(self._front_depth >= self.depth)
        frame = self.rgb.copy()
        frame.reshape(-1, 3)[front] = self._front.reshape(-1, 3)[front]
        frame = frame[::-1]  # top row first: a view, copied once by whoever reads it
        if self.smooth is None:
            return np.ascontiguousarray(frame)
        out = self.smooth.copy()
        if front.size:
            h, w = self.depth.shape
            rows, cols = h - 1 - front // w, front % w  # top row first
            box = _grown(rows.min(), rows.max(), cols.min(), cols.max(), REACH, h, w)
            read = _grown(*box, REACH, h, w)
            (a0, a1, b0, b1), (r0, r1, c0, c1) = box, read
            part = fxaa(frame[r0 : r1 + 1, c0 : c1 + 1])
            out[a0 : a1 + 1, b0 : b1 + 1] = part[a0 - r0 : a1 - r0 + 1, b0 - c0 : b1 - c0 + 1]
        return out


def _grown(r0, r1, c0, c1, by: int, h: int, w: int) -> tuple[int, int, int, int]:
    """Rows r0..r1 and columns c0..c1 (inclusive) grown by ``by`` pixels, within h x w."""
    return max(int(r0) - by, 0), min(int(r1) + by, h - 1), max(int(c0) - by, 0), min(int(c1) + by, w - 1)
