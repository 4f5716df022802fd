# Reference copy of src/handeye/vision.py as of commit 12b42e5, before the speed work
# (issue 15). Do not edit: tests/vision/test_vision_fast_path.py holds the fast path
# bit-equal to it. Only the imports of the other reference modules differ.
"""The vision system: target, obstacles and the arm's joints from one camera frame.

Section 4 of the paper: "the robot arm has a distinctive color and two
different thresholds are used to distinguish the robot arm from the obstacles
and the target. A simple heuristic is used to locate three joints of the robot
arm. The shoulder joint is the one near the bottom left of the image. The
fingertip has a triangular shape. The wrist is the joint that is near to the
fingertip and, lastly, the elbow is the remainder joint."

It works from pixels alone. Colour thresholds are on channel differences
(BGR frames): joint markers are blue (B - R high), the links orange (R - B
high), the target green (G above both), obstacles dark (every channel low).
Positions are sub-pixel: intensity-weighted centroids over each blob.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

JOINT_NAMES = ("shoulder", "elbow", "wrist", "fingertip")

MARKER_THRESHOLD = 70  # B - R  [grey levels]
LINK_THRESHOLD = 100  # R - B
TARGET_THRESHOLD = 50  # G - max(B, R)
DARK_THRESHOLD = 115  # max(B, G, R) below this is an obstacle
MIN_BLOB_AREA = 6  # [px] smaller blue specks are noise
TRIANGLE_FILL = 0.62  # area / enclosing-circle area: discs ~0.8+, triangles ~0.41


class VisionError(ValueError):
    """A frame the vision system cannot read; ``missing`` names what is missing."""

    def __init__(self, missing: str, detail: str):
        self.missing = missing
        super().__init__(f"{missing}: {detail}")


@dataclass(frozen=True)
class Observation:
    """What one frame shows. Points are (x, y) image coordinates [px], y down."""

    joints: np.ndarray  # (4, 2) shoulder, elbow, wrist, fingertip
    target_center: np.ndarray  # (2,)
    target_radius: float  # [px] radius of a disc of the target's imaged (sub-pixel) area
    target_mask: np.ndarray  # (H, W) bool
    obstacle_mask: np.ndarray  # (H, W) bool
    arm_mask: np.ndarray  # (H, W) bool

    @property
    def shoulder(self) -> np.ndarray:
        return self.joints[0]

    @property
    def elbow(self) -> np.ndarray:
        return self.joints[1]

    @property
    def wrist(self) -> np.ndarray:
        return self.joints[2]

    @property
    def fingertip(self) -> np.ndarray:
        return self.joints[3]

    def to_json(self) -> dict:
        data = {name: [round(float(v), 3) for v in self.joints[i]] for i, name in enumerate(JOINT_NAMES)}
        data["target"] = {"center": [round(float(v), 3) for v in self.target_center], "radius": round(float(self.target_radius), 3)}
        data["obstacle_pixels"] = int(self.obstacle_mask.sum())
        data["arm_pixels"] = int(self.arm_mask.sum())
        return data


def read_image(path: str | Path) -> np.ndarray:
    """A BGR uint8 frame from a PNG or JPEG file; ValueError naming the file otherwise."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such image file")
    data = np.fromfile(str(path), dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None:
        raise ValueError(f"{path}: not an image OpenCV can read (PNG or JPEG expected)")
    return image


def _check_frame(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise VisionError("frame", f"expected an (H, W, 3) uint8 BGR image, got {image.shape} {image.dtype}")
    return image


def _difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return cv2.subtract(a, b)  # saturating: negative differences are 0


def marker_strength(image: np.ndarray) -> np.ndarray:
    """How blue each pixel is (B - R, saturating)."""
    return _difference(image[:, :, 0], image[:, :, 2])


#: Marker pixels: blue high, green and red low. A box threshold on the three
#: channels at once (``cv2.inRange``) is the fast first pass.
MARKER_LOW = np.array([110, 0, 0], dtype=np.uint8)
MARKER_HIGH = np.array([255, 130, 110], dtype=np.uint8)


def marker_binary(image: np.ndarray) -> np.ndarray:
    """(H, W) uint8, 255 where a pixel has the joint markers' blue."""
    return cv2.inRange(image, MARKER_LOW, MARKER_HIGH)


def link_mask(image: np.ndarray) -> np.ndarray:
    return _difference(image[:, :, 2], image[:, :, 0]) > LINK_THRESHOLD


def target_mask(image: np.ndarray) -> np.ndarray:
    green = image[:, :, 1]
    return _difference(green, cv2.max(image[:, :, 0], image[:, :, 2])) > TARGET_THRESHOLD


def obstacle_mask(image: np.ndarray) -> np.ndarray:
    brightest = cv2.max(cv2.max(image[:, :, 0], image[:, :, 1]), image[:, :, 2])
    dark = (brightest < DARK_THRESHOLD).astype(np.uint8)
    # a 2x2 opening removes isolated dark noise pixels but keeps every obstacle
    return cv2.morphologyEx(dark, cv2.MORPH_OPEN, np.ones((2, 2), np.uint8)).astype(bool)


def _weighted_centroid(image: np.ndarray, x: int, y: int, w: int, h: int) -> np.ndarray:
    """Sub-pixel centre of a marker: the centroid of its blueness (B - R) over
    its box, with a 2 px margin for the anti-aliased rim."""
    y0, x0 = max(y - 2, 0), max(x - 2, 0)
    roi = image[y0 : y + h + 2, x0 : x + w + 2]
    weight = cv2.subtract(marker_strength(roi), MARKER_THRESHOLD // 2).astype(np.float32)
    m = cv2.moments(weight)
    if m["m00"] <= 1e-9:  # a blob the binary mask kept but too faint to weigh (seen in a live frame): its box's centre
        return np.array([x + (w - 1) / 2.0, y + (h - 1) / 2.0])
    return np.array([x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]])


def locate_joints(image: np.ndarray) -> np.ndarray:
    """(4, 2) shoulder, elbow, wrist, fingertip [px] by the paper's heuristic.

    The fingertip is the triangular marker; the shoulder is the disc nearest
    the bottom-left corner; the wrist is the remaining disc nearest the
    fingertip; the elbow is the one left. Raises :class:`VisionError` when the
    four joints cannot be named: not four markers (some overlap, are hidden
    or out of view), a marker cut by the image border, or no single
    triangular one.
    """
    image = _check_frame(image)
    height, width = image.shape[:2]
    binary = marker_binary(image)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    blobs = []
    for contour in contours:
        x, y, w, h = cv2.boundingRect(contour)
        area = cv2.contourArea(contour) + 0.5 * len(contour)  # pixel area of the blob, not of its boundary polygon
        if area >= MIN_BLOB_AREA:
            blobs.append((contour, x, y, w, h, area))
    if not blobs:
        raise VisionError("arm", "no joint markers in the frame")
    if len(blobs) != 4:
        raise VisionError("joints", f"{len(blobs)} joint markers found, 4 expected (markers overlap, are hidden or out of view)")
    fills, centres = [], []
    for contour, x, y, w, h, area in blobs:
        if x == 0 or y == 0 or x + w >= width or y + h >= height:
            raise VisionError("joints", "a joint marker touches the image border (part of the arm is out of view)")
        (_, _), radius = cv2.minEnclosingCircle(contour)
        fills.append(area / (np.pi * (radius + 0.5) ** 2))
        centres.append(_weighted_centroid(image, x, y, w, h))
    fills = np.asarray(fills)
    order = np.argsort(fills)
    if not (fills[order[0]] < TRIANGLE_FILL <= fills[order[1]]):
        raise VisionError("fingertip", f"no single triangular marker (fill ratios {np.round(np.sort(fills), 2).tolist()})")
    fingertip = centres[order[0]]
    discs = [centres[i] for i in order[1:]]
    corner = np.array([0.0, height - 1.0])
    shoulder = min(discs, key=lambda c: float(np.hypot(*(c - corner))))
    rest = [c for c in discs if c is not shoulder]
    wrist = min(rest, key=lambda c: float(np.hypot(*(c - fingertip))))
    elbow = rest[0] if rest[1] is wrist else rest[1]
    return np.stack([shoulder, elbow, wrist, fingertip])


def _target_disc(image: np.ndarray, region: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius [px] of the target from its sub-pixel area.

    A rim pixel the disc only partly covers is a blend of green and bench, so
    counting every pixel of the thresholded region overstates the area by
    about half a pixel all round (the radius by 0.5 px, 6% of the built-in
    problems' targets). Each pixel of the region and the ring around it
    counts instead by its coverage: its greenness over the interior's
    (median of the region's inner pixels), clipped to [0, 1]."""
    green = _difference(image[:, :, 1], cv2.max(image[:, :, 0], image[:, :, 2])).astype(np.float32)
    ring = cv2.dilate(region.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    inner = cv2.erode(region.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    level = float(np.median(green[inner])) if inner.any() else float(green[region].max())
    coverage = np.where(ring, np.clip(green / max(level, 1.0), 0.0, 1.0), 0.0)
    area = float(coverage.sum())
    ys, xs = np.nonzero(ring)
    weights = coverage[ys, xs]
    center = np.array([np.dot(xs, weights) / area, np.dot(ys, weights) / area])
    return center, float(np.sqrt(area / np.pi))


def observe(image: np.ndarray) -> Observation:
    """Everything the frame shows; :class:`VisionError` if it cannot be read."""
    image = _check_frame(image)
    targets = target_mask(image).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(targets, connectivity=8)
    if count < 2 or stats[1:, cv2.CC_STAT_AREA].max() < MIN_BLOB_AREA:
        raise VisionError("target", "no green target region in the frame")
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    region = labels == biggest
    center, radius = _target_disc(image, region)
    joints = locate_joints(image)
    arm = link_mask(image) | (marker_binary(image) > 0)
    return Observation(joints=joints, target_center=center, target_radius=radius, target_mask=region, obstacle_mask=obstacle_mask(image), arm_mask=arm)


def draw_overlay(image: np.ndarray, observation: Observation) -> np.ndarray:
    """A copy of the frame with what vision found drawn on it, scaled up 2x."""
    scale = 2
    canvas = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    tint = canvas.copy()
    big = lambda m: cv2.resize(m.astype(np.uint8), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST).astype(bool)
    tint[big(observation.obstacle_mask)] = (0, 0, 255)
    canvas = cv2.addWeighted(canvas, 0.6, tint, 0.4, 0)
    c = observation.target_center * scale
    cv2.circle(canvas, (int(round(c[0])), int(round(c[1]))), int(round(observation.target_radius * scale)), (0, 255, 255), 1, cv2.LINE_AA)
    points = observation.joints * scale
    for a, b in zip(points[:-1], points[1:]):
        cv2.line(canvas, tuple(int(round(v)) for v in a), tuple(int(round(v)) for v in b), (255, 255, 255), 1, cv2.LINE_AA)
    for name, p in zip(JOINT_NAMES, points):
        q = tuple(int(round(v)) for v in p)
        cv2.drawMarker(canvas, q, (0, 0, 0), cv2.MARKER_CROSS, 10, 1)
        cv2.putText(canvas, name, (q[0] + 6, q[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return canvas
