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
