"""Anti-aliasing of rendered frames after the fact: FXAA (Lottes' fast approximate
anti-aliasing, the "console" variant of FXAA 3.11), compiled, on the CPU.

Why not the GL's own multisampling: on a machine without a GPU, Mesa's software renderer
(llvmpipe) pays for 4x MSAA on every pixel, 2.4-2.8x the cost of a frame without it (measured
on the Puma demo's 322 frames: 16.6 against 5.9 CPU-s; 2x costs the same as 4x). This filter
costs ~3 ms a 640x480 frame and smooths most of the same edges. Against a reference drawn
with 16 samples a pixel (4x4 supersampled), the colour error on the pixels where aliasing
shows, RMS: on six frames of the Puma demo 27.7 for FXAA, 27.9 for 4x MSAA and 36.5 for
neither; on three poses of tests/test_antialias.py's scene 17.6, 15.1 and 26.9 (its test
holds that FXAA takes away at least 60 % of what MSAA does).

How it works, per pixel: the luma (green, as FXAA's ``FXAA_GREEN_AS_LUMA``) at the pixel's four
corners (each the mean of the 2x2 pixels around it) and at its centre gives a local contrast;
below ``max(THRESHOLD_MIN, THRESHOLD * brightest)`` the pixel is kept. Otherwise the corner
lumas give the edge's direction (the gradient turned by 90 degrees), and the pixel becomes the
mean of two bilinear taps half a pixel along the edge either way, or of those and two taps up
to two pixels further where the edge is long (near horizontal or vertical) and the wider mean
stays within the local luma range.
"""

from __future__ import annotations

import math

import numpy as np

from planners.kernels import kernel

THRESHOLD = 0.125  # least local contrast filtered, relative to the brightest luma around
THRESHOLD_MIN = 1.0 / 24.0  # ... and absolute (luma in [0, 1]): dark noise is left alone
SHARPNESS = 8.0  # how far the wide taps reach on edges near the axes (FXAA's edgeSharpness)
# [px] the farthest a pixel's output reads: the wide taps at up to 2 x 2 px along the edge,
# bilinear (one pixel further); the corners and the narrow taps read one pixel around
REACH = 5


@kernel(refcounts=False, entry=False)
def _tap(img, y, x, oy, ox, acc, weight):
    """``acc += weight`` x the bilinear sample of ``img`` at pixel (y, x) moved by (oy, ox)
    [px], clamped to the frame. The weights come from the offsets alone, never from y + oy:
    the filter is the same wherever a pixel lies, so a part of a frame filters as the whole
    does (:mod:`sim.app.backdrop` filters only the part that moved)."""
    h, w = img.shape[0], img.shape[1]
    iy, ix = math.floor(oy), math.floor(ox)
    ty, tx = oy - iy, ox - ix
    y0, x0 = y + int(iy), x + int(ix)
    if y0 < 0:
        y0, ty = 0, 0.0
    elif y0 >= h - 1:
        y0, ty = h - 1, 0.0
    if x0 < 0:
        x0, tx = 0, 0.0
    elif x0 >= w - 1:
        x0, tx = w - 1, 0.0
    y1, x1 = min(y0 + 1, h - 1), min(x0 + 1, w - 1)
    for c in range(3):
        top = img[y0, x0, c] * (1.0 - tx) + img[y0, x1, c] * tx
        bottom = img[y1, x0, c] * (1.0 - tx) + img[y1, x1, c] * tx
        acc[c] += weight * (top * (1.0 - ty) + bottom * ty)


@kernel(nogil=True)
def _fxaa(img, out, threshold, threshold_min, sharpness):
    h, w = img.shape[0], img.shape[1]
    # corner[i, j]: 4x the mean green of pixels (i-1 .. i, j-1 .. j), the corner above and left
    # of pixel (i, j), clamped to the frame
    corner = np.empty((h + 1, w + 1), dtype=np.int32)
    for i in range(h + 1):
        y0, y1 = max(i - 1, 0), min(i, h - 1)
        for j in range(w + 1):
            x0, x1 = max(j - 1, 0), min(j, w - 1)
            corner[i, j] = (np.int32(img[y0, x0, 1]) + img[y0, x1, 1] + img[y1, x0, 1]
                            + img[y1, x1, 1])  # fmt: skip
    least = threshold_min * 1020.0
    narrow = np.empty(3)
    wide = np.empty(3)
    for y in range(h):
        for x in range(w):
            for c in range(3):
                out[y, x, c] = img[y, x, c]
            nw, ne, sw, se = corner[y, x], corner[y, x + 1], corner[y + 1, x], corner[y + 1, x + 1]
            m = np.int32(img[y, x, 1]) * 4
            lo = min(min(min(nw, ne), min(sw, se)), m)
            hi = max(max(max(nw, ne), max(sw, se)), m)
            if hi - lo < max(least, hi * threshold):
                continue
            a, b = float(sw - ne), float(se - nw)
            dx, dy = a + b, a - b
            norm = math.sqrt(dx * dx + dy * dy)
            if norm == 0.0:  # a lone pixel: its corners agree, no edge to follow
                continue
            dx, dy = dx / norm, dy / norm
            reach = max(min(abs(dx), abs(dy)) * sharpness, 1e-6)
            dx2 = min(max(dx / reach, -2.0), 2.0)
            dy2 = min(max(dy / reach, -2.0), 2.0)
            for c in range(3):
                narrow[c] = 0.0
            _tap(img, y, x, -0.5 * dy, -0.5 * dx, narrow, 0.5)
            _tap(img, y, x, 0.5 * dy, 0.5 * dx, narrow, 0.5)
            for c in range(3):
                wide[c] = 0.5 * narrow[c]
            _tap(img, y, x, -2.0 * dy2, -2.0 * dx2, wide, 0.25)
            _tap(img, y, x, 2.0 * dy2, 2.0 * dx2, wide, 0.25)
            luma = wide[1] * 4.0
            pick = narrow if luma < lo or luma > hi else wide
            for c in range(3):
                out[y, x, c] = min(int(pick[c] + 0.5), 255)


def fxaa(frame: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``frame`` (height, width, 3) uint8 RGB, anti-aliased into ``out`` (a new array by
    default; never ``frame`` itself: every pixel reads its neighbours' original values)."""
    frame = np.ascontiguousarray(frame, dtype=np.uint8)
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"a frame must be (height, width, 3) uint8, got {frame.shape}")
    out = np.empty_like(frame) if out is None else out
    if out is frame or out.shape != frame.shape or out.dtype != np.uint8:
        raise ValueError("out must be a separate (height, width, 3) uint8 array")
    _fxaa(frame, out, THRESHOLD, THRESHOLD_MIN, SHARPNESS)
    return out


def warm() -> None:
    """Compile (or load) the filter's kernel: ``armsim run``'s workers do it with their other
    kernels (:func:`planners.warmup.warm`), not in the middle of their first video."""
    fxaa(np.zeros((4, 4, 3), np.uint8))
