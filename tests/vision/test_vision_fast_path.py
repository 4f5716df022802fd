"""Vision's compiled hot path against the OpenCV calls it replaced (issue 15).

The marker mask (``cv2.inRange``) and the markers' blueness moments
(``cv2.moments``) are computed by compiled loops; the joints vision reads
must be the same to the bit. The reference is vision as it was before the
speed work, kept verbatim in tests/lab_reference/vision.py.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from handeye import vision
from handeye.lab.camera import BENCH, MARKER, OBSTACLE, TARGET
from handeye.lab.robot import LabRobot
from handeye.lab.scene import BUILTIN, load_scene
from lab_reference import vision as reference


def _read(module, frame):
    """The joints a vision module reads in a frame, or its refusal (what is missing, and the message)."""
    try:
        return module.locate_joints(frame)
    except module.VisionError as exc:
        return (exc.missing, str(exc))


def _assert_same_reading(frame):
    got, expected = _read(vision, frame), _read(reference, frame)
    if isinstance(expected, tuple):
        assert got == expected
    else:
        assert isinstance(got, np.ndarray) and got.dtype == expected.dtype == np.float64
        np.testing.assert_array_equal(got.view(np.int64), expected.view(np.int64))  # bit for bit
    return not isinstance(expected, tuple)


def test_marker_mask_matches_inrange():
    """The compiled mask equals cv2.inRange with the marker box on random frames, on frames made of values at the
    box's edges (one grey level in, one out), and on a non-contiguous view."""
    rng = np.random.default_rng(0)
    low, high = vision.MARKER_LOW.astype(int), vision.MARKER_HIGH.astype(int)
    edges = np.unique(np.concatenate([low - 1, low, low + 1, high - 1, high, high + 1]).clip(0, 255))
    frames = [rng.integers(0, 256, (240, 320, 3), dtype=np.uint8) for _ in range(5)]
    frames += [rng.choice(edges, size=(240, 320, 3)).astype(np.uint8) for _ in range(5)]
    frames.append(rng.integers(0, 256, (37, 53, 3), dtype=np.uint8))
    frames.append(rng.choice(edges, size=(300, 400, 3)).astype(np.uint8)[10:250:2, 5:325])  # strided
    for frame in frames:
        expected = cv2.inRange(frame, vision.MARKER_LOW, vision.MARKER_HIGH)
        got = vision.marker_binary(frame)
        assert got.dtype == np.uint8 and got.shape == expected.shape
        np.testing.assert_array_equal(got, expected)
    assert cv2.inRange(frames[5], vision.MARKER_LOW, vision.MARKER_HIGH).any()
    grey = rng.integers(0, 256, (24, 32), dtype=np.uint8)  # not a colour frame: OpenCV's own answer, or its error
    with pytest.raises(cv2.error):
        cv2.inRange(grey, vision.MARKER_LOW, vision.MARKER_HIGH)
    with pytest.raises(cv2.error):
        vision.marker_binary(grey)


def test_blueness_moments_match_cv2_moments():
    """The compiled moments of the marker weight equal cv2.moments of the reference's weight image exactly, on
    random boxes of random frames, boxes cut by the frame's edge included."""
    rng = np.random.default_rng(1)
    floor = vision.MARKER_THRESHOLD // 2
    for _ in range(2000):
        frame = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
        x0, y0 = int(rng.integers(0, 70)), int(rng.integers(0, 50))
        x1, y1 = x0 + int(rng.integers(4, 30)), y0 + int(rng.integers(4, 30))
        roi = frame[y0:y1, x0:x1]
        if roi.shape[1] < 4:  # cv2.moments takes a 2-column array for a list of points; vision's boxes are wider
            continue
        weight = cv2.subtract(reference.marker_strength(roi), floor).astype(np.float32)
        m = cv2.moments(weight)
        assert vision._blueness_moments(frame, x0, y0, x1, y1, floor) == (m["m00"], m["m10"], m["m01"])


@pytest.mark.parametrize("name", BUILTIN)
def test_joints_read_match_the_reference(name):
    """On 150 frames per problem (with its obstacles and cleared; the arm at random angles, many frames
    unreadable: markers overlapping, cut by the border or out of view) the fast vision reads the same joints to
    the last bit, or refuses the frame with the same error."""
    rng = np.random.default_rng(BUILTIN.index(name))
    read = 0
    for scene in (load_scene(name), load_scene(name).cleared()):
        robot = LabRobot(scene, seed=5)
        low = np.array([r[0] for r in scene.arm.ranges]) - 20.0
        high = np.array([r[1] for r in scene.arm.ranges]) + 20.0
        for angles in rng.uniform(low, high, size=(75, 3)):
            robot._actual = angles
            read += _assert_same_reading(robot.capture())
    assert 20 <= read <= 130


def _crafted(markers, size=(240, 320)) -> np.ndarray:
    image = np.empty(size + (3,), np.uint8)
    image[:] = BENCH
    cv2.rectangle(image, (150, 20), (180, 80), OBSTACLE, -1)
    cv2.circle(image, (280, 60), 9, TARGET, -1, cv2.LINE_AA)
    for kind, (x, y), colour in markers:
        if kind == "disc":
            cv2.circle(image, (x, y), 6, colour, -1, cv2.LINE_AA)
        else:
            pts = np.array([[x + 10, y], [x - 5, y + 9], [x - 5, y - 9]], np.int32)
            cv2.fillPoly(image, [pts], colour, cv2.LINE_AA)
    return image


FAINT = (118, 100, 104)  # inside the marker box, but blueness B - R under the weighing floor: weight 0 everywhere


DISCS = [("disc", (40, 200), MARKER), ("disc", (140, 120), MARKER), ("disc", (220, 150), MARKER)]
TIP = ("tip", (255, 170), MARKER)


@pytest.mark.parametrize(
    "markers, outcome",
    [
        (DISCS + [TIP], None),
        ([DISCS[0], ("disc", (140, 120), FAINT), DISCS[2], TIP], None),
        ([("disc", (3, 200), MARKER)] + DISCS[1:] + [TIP], "joints"),
        ([("disc", (40, 236), MARKER)] + DISCS[1:] + [("tip", (312, 170), MARKER)], "joints"),
        (DISCS, "joints"),
        (DISCS + [("disc", (255, 170), MARKER)], "fingertip"),
        ([("tip", (40, 200), MARKER)] + DISCS[1:] + [TIP], "fingertip"),
        ([DISCS[0], ("disc", (48, 204), MARKER), DISCS[2], TIP], "joints"),
        ([], "arm"),
    ],
    ids=["plain", "faint-marker", "at-left-border", "at-bottom-and-right", "three", "no-tip", "two-tips", "overlapping", "none"],
)
def test_crafted_frames_read_the_same(markers, outcome):
    """Hand-drawn frames read the same or are refused the same: a plain one, one with a marker too faint to weigh
    (its box's centre stands in), markers at the image border, too few, no triangle, two triangles,
    overlapping, none at all; each also with 40 one-pixel blue specks strewn over it."""
    frame = _crafted(markers)
    specks = frame.copy()
    rng = np.random.default_rng(len(markers))
    for x, y in zip(rng.integers(0, 320, 40), rng.integers(0, 240, 40)):
        specks[y, x] = MARKER
    for image in (frame, specks):
        assert _assert_same_reading(image) == (outcome is None)
        if outcome is not None:
            assert _read(reference, image)[0] == outcome


class _FramedExposure:
    """An exposure (what a lab robot's ``exposure()`` gives) cut from a whole frame, the arm's box given."""

    def __init__(self, frame: np.ndarray, box: tuple[int, int, int, int]):
        self._frame, self.arm_box, self.shape, self.whole = frame, box, frame.shape[:2], 0

    def window(self, margin):
        x0, y0, x1, y1 = self.arm_box
        if x1 <= x0 or y1 <= y0:
            return self._frame[:0, :0].copy(), (0, 0)
        h, w = self.shape
        wx0, wy0, wx1, wy1 = max(x0 - margin, 0), max(y0 - margin, 0), min(x1 + margin, w), min(y1 + margin, h)
        return self._frame[wy0:wy1, wx0:wx1].copy(), (wx0, wy0)

    def pixels(self, xs, ys):
        return self._frame[np.asarray(ys), np.asarray(xs)]

    def frame(self):
        self.whole += 1
        return self._frame.copy()


def _same_windowed_reading(exposure, candidates, frame):
    try:
        got = vision.locate_joints_window(exposure, candidates)
    except vision.VisionError as exc:
        got = (exc.missing, str(exc))
    expected = _read(reference, frame)
    if isinstance(expected, tuple):
        assert got == expected
    else:
        assert isinstance(got, np.ndarray) and got.dtype == np.float64
        np.testing.assert_array_equal(got.view(np.int64), expected.view(np.int64))
    return not isinstance(expected, tuple)


@pytest.mark.parametrize("name", BUILTIN)
def test_windowed_reading_of_lab_exposures_matches_the_reference(name):
    """On 400 exposures per problem (the arm at random angles; obstacles' grey rims, noised, often give
    marker-coloured pixels outside the window, lone or touching), vision reading the window and the
    candidate pixels outside it gives the reference's joints of the whole frame to the bit, or its refusal."""
    rng = np.random.default_rng(30 + BUILTIN.index(name))
    scene = load_scene(name)
    read = kinds = 0
    seen = {"lone": 0, "touching": 0}
    for seed in range(4):
        robot = LabRobot(scene, seed=seed)
        low, high = robot.background_bounds()
        candidates = vision.marker_candidates(low, high)
        assert candidates is not None and candidates.shape[1]  # the obstacles' rims
        lo = np.array([r[0] for r in scene.arm.ranges]) - 20.0
        hi = np.array([r[1] for r in scene.arm.ranges]) + 20.0
        for angles in rng.uniform(lo, hi, size=(100, 3)):
            robot._actual = angles
            exposure = robot.exposure()
            frame = exposure.frame()
            read += _same_windowed_reading(exposure, candidates, frame)
            x0, y0, x1, y1 = exposure.arm_box
            mask = vision.marker_binary(frame) > 0
            mask[max(y0 - 2, 0) : y1 + 2, max(x0 - 2, 0) : x1 + 2] = False
            if mask.any():
                padded = np.pad(mask, 1)
                around = sum(np.roll(np.roll(padded, dy, 0), dx, 1) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx)[1:-1, 1:-1]
                seen["touching" if (around[mask] > 0).any() else "lone"] += 1
    assert 60 <= read <= 360
    assert seen["lone"] >= 20 and seen["touching"] >= 5, seen


def test_windowed_reading_of_crafted_frames():
    """Crafted frames, every pixel outside the arm's box a candidate: blue specks outside the window, lone,
    in pairs, touching a marker across the window's edge, or a blob of their own; the arm partly out of
    view; no arm in view. Each reads as the whole frame does; only a blob outside the window (its weighing
    reads outside it) has the whole frame read."""
    arm = DISCS + [TIP]
    box = (28, 108, 270, 213)  # around the markers, 3 px to spare

    def candidates_outside(b):
        x0, y0, x1, y1 = b
        ys, xs = np.nonzero(np.ones((240, 320), bool))
        keep = ~((xs >= x0) & (xs < x1) & (ys >= y0) & (ys < y1))
        return np.ascontiguousarray(np.stack([xs[keep], ys[keep]]).astype(np.int64))

    cases = []
    plain = _crafted(arm)
    cases.append(("plain", plain, box, 0))
    lone = plain.copy()
    for x, y in [(5, 5), (300, 20), (100, 50), (310, 230), (0, 0), (319, 239)]:
        lone[y, x] = MARKER
    cases.append(("lone specks", lone, box, 0))
    pairs = lone.copy()
    pairs[60, 200:202] = MARKER
    pairs[30, 30] = pairs[31, 31] = MARKER
    cases.append(("specks in pairs", pairs, box, 0))
    edge = plain.copy()
    cv2.circle(edge, (40, 200), 6, MARKER, -1, cv2.LINE_AA)
    tight = (34, 194, 270, 213)  # the shoulder's disc reaches the window's left edge (margin 2)
    edge[200, 31] = MARKER  # outside the window, touching the disc's blob through x = 32, 33
    edge[200, 32:34] = MARKER
    cases.append(("touching across the edge", edge, tight, 1))
    blob = plain.copy()
    cv2.circle(blob, (300, 40), 4, MARKER, -1)
    cases.append(("a blob outside", blob, box, 1))
    cut = _crafted([("disc", (40, 236), MARKER)] + DISCS[1:] + [TIP])
    cases.append(("arm cut by the edge", cut, (28, 108, 270, 240), 0))
    none = _crafted([])
    cases.append(("no arm", none, (0, 0, 0, 0), 0))
    none_specks = none.copy()
    none_specks[10, 10] = none_specks[100, 200] = MARKER
    cases.append(("no arm, specks", none_specks, (0, 0, 0, 0), 0))
    for label, frame, b, whole in cases:
        exposure = _FramedExposure(frame, b)
        _same_windowed_reading(exposure, candidates_outside(b), frame)
        assert exposure.whole <= whole, label
    assert _same_windowed_reading(_FramedExposure(plain, box), candidates_outside(box), plain)
