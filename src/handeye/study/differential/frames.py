"""Frames that vision reads back exactly: the joints as markers on the half-pixel grid, drawn over a clean background."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


MARKER_BGR = (255, 0, 0)  # uniform blueness: every marker pixel weighs the same in vision's centroid
LINK_BGR = (40, 130, 235)  # the lab's orange (vision's link threshold; the world's half width is read from it)
LINK_THICKNESS = 9  # [px] drawn in the first frame (the world's half width is read from them); later frames need only the markers
DISC_RADIUS2 = 5.0  # [half pixels^2 / 4]: a disc of radius sqrt(5) px around a half-pixel centre
CROSS_ARM = 5  # [px] the fingertip's plus sign: arms this long (4.5 around a half-pixel centre)
DISC_EXTENT, CROSS_EXTENT = 2.0, 5.0  # [px] Chebyshev reach of the shapes' pixels from their centre
SEPARATION = 3.5  # [px] markers' reaches plus this apart: no two blobs touch or share vision's centroid box (2 px margin)


# -- markers that vision reads back exactly ----------------------------------------------
def snap(joints: np.ndarray) -> np.ndarray:
    """Joint positions [px] on the half-pixel grid (NaN stays NaN)."""
    return np.round(np.asarray(joints, dtype=np.float64) * 2.0) / 2.0


def _shape(parity: tuple[int, int], fingertip: bool) -> np.ndarray:
    """(N, 2) offsets [half pixels] of a marker's pixels from a centre of the given parity (in
    half pixels) per axis: a disc, or for the fingertip a plus sign. Both are symmetric through the
    centre, so the centroid of their (uniform) pixels is the centre exactly."""
    out = []
    for dy in range(-12, 13):
        for dx in range(-12, 13):
            if dx % 2 != parity[0] or dy % 2 != parity[1]:
                continue
            x, y = dx / 2.0, dy / 2.0
            if fingertip:
                if (abs(x) <= 0.5 * parity[0] and abs(y) <= CROSS_ARM) or (abs(y) <= 0.5 * parity[1] and abs(x) <= CROSS_ARM):
                    out.append((dx, dy))
            elif x * x + y * y <= DISC_RADIUS2:
                out.append((dx, dy))
    return np.array(out, dtype=np.int64)


_SHAPES = {(px, py, tip): _shape((px, py), tip) for px in (0, 1) for py in (0, 1) for tip in (False, True)}


def marker_pixels(point, fingertip: bool) -> tuple[np.ndarray, np.ndarray]:
    """(xs, ys) integer pixels of the marker centred on a half-pixel point."""
    c2 = np.round(np.asarray(point, dtype=np.float64) * 2.0).astype(np.int64)
    offsets = _SHAPES[(int(c2[0] % 2), int(c2[1] % 2), fingertip)]
    pixels = (c2 + offsets) // 2
    return pixels[:, 0], pixels[:, 1]


def separated(joints: np.ndarray) -> np.ndarray:
    """(...,) bool: the four markers at ``joints`` (..., 4, 2) lie far enough apart for vision to read them
    one by one (no two blobs merge, none enters another's centroid box). NaN poses are False."""
    joints = np.asarray(joints, dtype=np.float64)
    ok = np.all(np.isfinite(joints), axis=(-1, -2))
    reach = np.array([DISC_EXTENT, DISC_EXTENT, DISC_EXTENT, CROSS_EXTENT])
    with np.errstate(invalid="ignore"):
        for i in range(4):
            for j in range(i + 1, 4):
                gap = np.max(np.abs(joints[..., i, :] - joints[..., j, :]), axis=-1)
                ok &= gap > reach[i] + reach[j] + SEPARATION
    return ok


def draw_frame(background: np.ndarray, joints: np.ndarray | None, links: bool = False) -> np.ndarray:
    """A camera frame: the background with the arm's markers at half-pixel ``joints`` (4, 2)
    (pixels outside the image are cut, as a camera cuts them); with ``links`` the links too.
    ``joints`` None: no arm in view."""
    frame = background.copy()
    if joints is None:
        return frame
    h, w = frame.shape[:2]
    if links:
        ends = [tuple(int(v) for v in np.floor(p + 0.5)) for p in joints]
        for a, b in zip(ends[:-1], ends[1:]):
            cv2.line(frame, a, b, LINK_BGR, LINK_THICKNESS, cv2.LINE_8)
    for k in range(4):
        xs, ys = marker_pixels(joints[k], fingertip=k == 3)
        inside = (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)
        frame[ys[inside], xs[inside]] = MARKER_BGR
    return frame


def _clean_background(background: np.ndarray) -> np.ndarray:
    """The background with no pixel vision could take for a marker or weigh in a marker's centroid:
    blue is cut to B - R <= 0 where it was higher (the obstacles' and target's rims blend toward blue
    by a few grey levels at most). A synthetic bench; both interpreters see the same one."""
    image = np.array(background, dtype=np.uint8, copy=True)
    b, r = image[:, :, 0].astype(np.int16), image[:, :, 2].astype(np.int16)
    bluish = b > r
    image[:, :, 0] = np.where(bluish, r, b).astype(np.uint8)
    return image


def _markers(joints: np.ndarray, shape) -> tuple[np.ndarray, np.ndarray]:
    """(xs, ys) of the four markers' pixels inside an image of ``shape``."""
    parts = [marker_pixels(joints[k], fingertip=k == 3) for k in range(4)]
    xs = np.concatenate([p[0] for p in parts])
    ys = np.concatenate([p[1] for p in parts])
    inside = (xs >= 0) & (xs < shape[1]) & (ys >= 0) & (ys < shape[0])
    return xs[inside], ys[inside]
