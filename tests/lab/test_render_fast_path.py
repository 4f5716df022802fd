"""The lab's fast renderer against the renderer it replaced (issue 15).

The lab's frames are the project's ground truth, so the compiled arm
outlines and the cheaper per-frame work must give the same frames to the
bit. The reference is the camera, robot and contact geometry as they were
before the speed work, kept verbatim in tests/lab_reference/.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from handeye.lab.arm import ArmParams, ServoParams
from handeye.lab.camera import Camera, CameraParams
from handeye.lab.robot import LabRobot
from handeye.lab.scene import BUILTIN, lattice_poses
from handeye.robot import Joint
from lab_reference import camera as reference_camera
from lab_reference.robot import LabRobot as ReferenceRobot

ARMS = {
    "default": ArmParams(),
    "other": ArmParams(links=(120.0, 140.0, 60.0), link_width=10.0, marker_radius=6.5, tip_radius=11.0),
}


def _random_angles(rng: np.random.Generator, arm: ArmParams, count: int) -> np.ndarray:
    """Angles anywhere in the joint ranges (not only on the lattice), and some a little beyond them."""
    low = np.array([r[0] for r in arm.ranges]) - 10.0
    high = np.array([r[1] for r in arm.ranges]) + 10.0
    return rng.uniform(low, high, size=(count, 3))


@pytest.mark.parametrize("arm_name", sorted(ARMS))
def test_arm_outlines_and_box_match_the_numpy_reference(arm_name):
    """At 1500 random poses the compiled outlines of the links, markers and tip are the numpy ones: their image
    points before rounding are the same floats to the last bit, the fixed-point outlines are equal, and the
    frame's box around them is the one the reference renderer cut, the outlines shifted to its corner."""
    arm = ARMS[arm_name]
    fast, reference = Camera(), reference_camera.Camera()
    projected = []  # what the reference's projection returned: its outlines before rounding
    reference.project = lambda points, project=reference.project: projected.append(project(points)) or projected[-1]
    h, w = fast.shape
    rng = np.random.default_rng(15)
    boxes_cut = 0
    for angles in _random_angles(rng, arm, 1500):
        joints = arm.joints(angles)
        expected = reference.arm_polygons(joints, arm)
        got = fast.arm_polygons(joints, arm)
        assert len(got) == len(expected) == 7
        for a, b in zip(got, expected):
            assert a.dtype == b.dtype == np.int32
            np.testing.assert_array_equal(a, b)
        shifted, box, pixels = fast._arm_outline(joints, arm, to_box=True)
        assert pixels.shape == projected[-1].shape and pixels.dtype == np.float64
        np.testing.assert_array_equal(pixels.view(np.int64), projected[-1].view(np.int64))  # bit for bit
        points = np.concatenate(expected) >> 4
        x0, y0 = np.maximum(points.min(axis=0) - 2, 0)
        x1, y1 = np.minimum(points.max(axis=0) + 3, (w, h))
        assert box == (x0, y0, x1, y1)
        if x1 > x0 and y1 > y0:
            np.testing.assert_array_equal(shifted, np.concatenate(expected) - (np.array([x0, y0], dtype=np.int32) << 4))
            boxes_cut += (x0 == 0) or (y0 == 0) or (x1 == w) or (y1 == h)
    assert boxes_cut > 25, "the sample should include arms cut by the frame's edge"


def _reset_anywhere(robots, rng, scene, tries=50):
    """Reset both robots to one random lattice pose they can take (the same one); False if none was found."""
    poses = lattice_poses(scene.arm).reshape(-1, 3)
    for _ in range(tries):
        pose = tuple(float(a) for a in poses[rng.integers(len(poses))])
        outcomes = []
        for robot in robots:
            try:
                robot.reset(pose)
                outcomes.append(True)
            except Exception as exc:  # RobotError from either: they must agree
                outcomes.append(str(exc))
        assert outcomes[0] == outcomes[1]
        if outcomes[0] is True:
            return True
    return False


CAMERAS = {
    "lab": CameraParams(),
    "noiseless": CameraParams().noiseless(),
    "steady light": replace(CameraParams(), gain_jitter=0.0, offset_jitter=0.0),
}


@pytest.mark.parametrize("camera_name", sorted(CAMERAS))
@pytest.mark.parametrize("name", BUILTIN)
def test_frames_match_the_reference_renderer(scenes, name, camera_name):
    """For each problem, with its obstacles and cleared, two robots of the same seed, the fast one and the reference,
    driven the same way (random lattice resets, then random steps, some refused by contact or limits) give the same
    step results, the same true angles and the same frames, bit for bit, capture after capture."""
    params = CAMERAS[camera_name]
    rng = np.random.default_rng(BUILTIN.index(name) * 10 + sorted(CAMERAS).index(camera_name))
    frames = 0
    for scene in (scenes[name], scenes[name].cleared()):
        for seed in range(2 if camera_name == "lab" else 1):
            fast = LabRobot(scene, params, ServoParams(), seed=seed)
            reference = ReferenceRobot(scene, params, ServoParams(), seed=seed)
            np.testing.assert_array_equal(fast.capture(), reference.capture())
            for _ in range(3):
                assert _reset_anywhere((fast, reference), rng, scene)
                for _ in range(6):
                    joint, direction = Joint(int(rng.integers(3))), int(rng.choice([-1, 1]))
                    assert fast.step(joint, direction) == reference.step(joint, direction)
                    np.testing.assert_array_equal(fast.true_angles, reference.true_angles)
                    np.testing.assert_array_equal(fast.capture(), reference.capture())
                    frames += 1
    assert frames >= 36


def test_frames_at_any_angles_match_the_reference(scenes):
    """Off the lattice too: true angles drawn anywhere (the arm partly or wholly out of view included) render the
    same frames in both, the camera's random stream shared frame after frame."""
    rng = np.random.default_rng(3)
    for name in BUILTIN:
        scene = scenes[name]
        fast, reference = LabRobot(scene, seed=9), ReferenceRobot(scene, seed=9)
        for angles in _random_angles(rng, scene.arm, 40):
            fast._actual, reference._actual = angles.copy(), angles.copy()
            np.testing.assert_array_equal(fast.capture(), reference.capture())


@pytest.mark.parametrize("name", BUILTIN)
def test_backdrop_matches_the_reference(scenes, name):
    """A robot's backdrop (the plain bench, the bench lit at each gain level, the sensor's noise pool) equals the
    reference's for the same random stream."""
    fast = Camera().backdrop(scenes[name], np.random.default_rng(4))
    reference = reference_camera.Camera().backdrop(scenes[name], np.random.default_rng(4))
    np.testing.assert_array_equal(fast.plain, reference.plain)
    assert sorted(fast.lit) == sorted(reference.lit)
    for level in reference.lit:
        np.testing.assert_array_equal(fast.lit[level], reference.lit[level])
    assert len(fast.noise) == len(reference.noise) == 9
    for (p, n), (rp, rn) in zip(fast.noise, reference.noise):
        assert p.dtype == n.dtype == np.uint8
        np.testing.assert_array_equal(p, rp)
        np.testing.assert_array_equal(n, rn)
