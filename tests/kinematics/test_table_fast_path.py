"""The look-up table swept by the fast lab and vision against the one the
reference lab and vision (tests/lab_reference/, the code before the speed
work of issue 15) sweep: the same table to the bit."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from handeye.kinematics import table as table_module
from handeye.kinematics.table import calibrate
from handeye.lab.arm import ArmParams, ServoParams
from handeye.lab.camera import CameraParams
from handeye.lab.robot import LabRobot
from handeye.lab.scene import Scene, Target, load_scene
from lab_reference import vision as reference_vision
from lab_reference.robot import LabRobot as ReferenceRobot

# Two small corners (4 x 7 x 9 poses) of the default arm's lattice: one with
# the arm stretched across the image, every pose readable; one at the edge of
# the view, where vision cannot read some 60% of the poses.
RANGES = {
    "stretched": ((40.0, 55.0), (-15.0, 15.0), (-20.0, 20.0)),
    "edge": ((0.0, 15.0), (-45.0, -15.0), (-30.0, 10.0)),
}


class _ReferenceReader:
    """The reference vision on every whole frame (the lab's default thresholds)."""

    def __init__(self, robot, params=None):
        self.robot = robot

    def read(self):
        frame = self.robot.capture()
        return reference_vision.locate_joints(frame), frame.shape[:2]


def _tables(monkeypatch, ranges, repeats=2):
    scene = load_scene("problem1").cleared()
    scene = Scene(scene.name, scene.description, tuple(r[0] for r in ranges), scene.target, (), ArmParams(ranges=ranges))
    fast = calibrate(functools.partial(LabRobot, scene, CameraParams(), ServoParams()), ranges, repeats=repeats, seed=3)
    with monkeypatch.context() as patch:
        patch.setattr(table_module, "JointReader", _ReferenceReader)
        patch.setattr(table_module, "VisionError", reference_vision.VisionError)
        reference = calibrate(functools.partial(ReferenceRobot, scene, CameraParams(), ServoParams()), ranges, repeats=repeats, seed=3)
    return fast, reference


@pytest.mark.parametrize("corner", sorted(RANGES))
def test_sweep_matches_the_reference_lab_and_vision(monkeypatch, corner):
    """A sweep of a corner of the lattice, 2 repeats, gives the same table through the fast renderer and vision as
    through the reference ones: points, readable counts, spread, the shoulder's mean position and the moves, to
    the bit."""
    fast, reference = _tables(monkeypatch, RANGES[corner])
    for name in ("points", "readable", "spread", "shoulder"):
        a, b = getattr(fast, name), getattr(reference, name)
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a.view(np.uint8), b.view(np.uint8), err_msg=name)  # NaNs and all, bit for bit
    assert fast.moves == reference.moves
    known = int(fast.known.sum())
    assert known >= 240 if corner == "stretched" else 50 < known < 150, known
