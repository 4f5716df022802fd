"""Vision's thresholds as a typed value: the lab's by default, bit for bit; HSV ranges for a real bench."""

from __future__ import annotations

import cv2
import numpy as np

from handeye.lab.robot import LabRobot
from handeye.lab.scene import load_scene
from handeye.vision import LAB_VISION, VisionParams, _hsv_binary, locate_joints, observe, vision_of

#: The lab's colours as HSV ranges (markers BGR (170, 60, 30): H 114, S 210, V 170; target (60, 175, 50): H 62, S 182, V 175;
#: links (40, 130, 235): H 14), as a person would tune them at a bench.
LAB_AS_HSV = VisionParams(marker_hsv=((100, 120, 60), (130, 255, 255)), target_hsv=((45, 100, 80), (80, 255, 255)), link_hsv=((5, 120, 120), (25, 255, 255)))


def _frames():
    robot = LabRobot(load_scene("problem2"), seed=5)
    frames = [robot.capture()]
    for pose in ((80.0, -30.0, -60.0), (100.0, -90.0, 30.0)):
        robot.reset(pose)
        frames.append(robot.capture())
    return frames


def test_default_params_are_the_lab_rule_bit_for_bit():
    """Passing the defaults explicitly changes nothing: the same joints, target and masks to the last bit."""
    for frame in _frames():
        a, b = observe(frame), observe(frame, VisionParams())
        assert np.array_equal(a.joints, b.joints) and np.array_equal(a.target_center, b.target_center) and a.target_radius == b.target_radius
        for mask in ("target_mask", "obstacle_mask", "arm_mask"):
            assert np.array_equal(getattr(a, mask), getattr(b, mask))
        assert a.params is LAB_VISION


def test_hsv_ranges_read_the_lab_as_its_own_rule_does():
    """Tuned as HSV ranges, vision finds the same joints within 0.5 px and the target within 0.3 px (uniform weights, not blueness)."""
    for frame in _frames():
        lab, hsv = observe(frame), observe(frame, LAB_AS_HSV)
        assert np.abs(lab.joints - hsv.joints).max() < 0.5
        assert np.abs(lab.target_center - hsv.target_center).max() < 0.3 and abs(lab.target_radius - hsv.target_radius) < 0.5
        assert (lab.obstacle_mask == hsv.obstacle_mask).all()  # the obstacle threshold is the same


def test_hue_ranges_wrap_through_red_and_thresholds_are_used():
    """A low hue above the high one wraps through red; min_marker_area and dark_threshold are the ones given."""
    pixels = cv2.cvtColor(np.array([[[175, 200, 200], [5, 200, 200], [90, 200, 200]]], np.uint8), cv2.COLOR_HSV2BGR)
    assert _hsv_binary(pixels, ((170, 100, 100), (10, 255, 255))).tolist() == [[255, 255, 0]]
    frame = _frames()[0]
    assert locate_joints(frame, VisionParams(min_marker_area=6)).shape == (4, 2)
    try:
        locate_joints(frame, VisionParams(min_marker_area=10_000))
    except ValueError as exc:
        assert "no joint markers" in str(exc)
    else:
        raise AssertionError("a huge min_marker_area should leave no markers")
    dark = observe(frame, VisionParams(dark_threshold=1)).obstacle_mask
    assert not dark.any() and observe(frame).obstacle_mask.any()


def test_robots_carry_their_params():
    """vision_of: a robot's own ``vision`` member, or the lab's."""

    class Tuned:
        vision = LAB_AS_HSV

    assert vision_of(Tuned()) is LAB_AS_HSV and vision_of(object()) is LAB_VISION and vision_of(LabRobot(load_scene("problem1"))) is LAB_VISION
