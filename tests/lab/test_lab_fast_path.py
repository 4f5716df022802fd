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
from hypothesis import given, settings
from hypothesis import strategies as st

from handeye.lab.arm import ArmParams, ServoParams
from handeye.lab.camera import Camera, CameraParams
from handeye.lab import world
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
    reference's for the same random stream; the bench, shared by the scene's robots, is read-only."""
    fast = Camera().backdrop(scenes[name], np.random.default_rng(4))
    reference = reference_camera.Camera().backdrop(scenes[name], np.random.default_rng(4))
    np.testing.assert_array_equal(fast.plain, reference.plain)
    assert not fast.plain.flags.writeable and not any(image.flags.writeable for image in fast.lit.values())  # shared by robots
    assert sorted(fast.lit) == sorted(reference.lit)
    for level in reference.lit:
        np.testing.assert_array_equal(fast.lit[level], reference.lit[level])
    assert len(fast.noise) == len(reference.noise) == 9
    for level, (rp, rn) in zip(fast.noise, reference.noise):  # one signed level for the reference's positive and negative parts
        assert level.dtype == np.int8 and level.shape == rp.shape
        assert not (rp.astype(bool) & rn.astype(bool)).any()
        np.testing.assert_array_equal(level, rp.astype(np.int16) - rn.astype(np.int16))


def _random_polygon(rng: np.random.Generator) -> np.ndarray:
    """A simple polygon, convex or not: points at sorted angles around a centre, at random radii."""
    centre = rng.uniform([-50, -50], [300, 250])
    angles = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 9))))
    radii = rng.uniform(5, 60, len(angles))
    return centre + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def test_segment_to_polygon_distance_matches_shapely():
    """The compiled distance from a segment to a polygon (convex or not; the segment crossing it, inside it, or
    clear of it) equals shapely's within 1e-9 mm, a thousandth of the margin by which the fast contact test
    must clear an obstacle."""
    import shapely

    rng = np.random.default_rng(8)
    kinds = {"zero": 0, "positive": 0}
    for _ in range(3000):
        polygon = _random_polygon(rng)
        edges, offsets = world.obstacle_edges([polygon])
        a, b = rng.uniform([-80, -80], [330, 280], size=(2, 2))
        if rng.random() < 0.3:  # a short segment near the polygon's middle: often wholly inside, or just outside
            a = polygon.mean(axis=0) + rng.normal(0, 10, 2)
            b = a + rng.normal(0, 5, 2)
        got = world._segment_polygon(a[0], a[1], b[0], b[1], edges, offsets[0], offsets[1])
        expected = shapely.LineString([a, b]).distance(shapely.Polygon(polygon))
        assert got == pytest.approx(expected, abs=1e-9)
        kinds["zero" if expected == 0 else "positive"] += 1
    assert min(kinds.values()) > 300


@pytest.mark.parametrize("name", BUILTIN)
def test_fast_contact_test_vouches_only_for_motions_shapely_finds_clear(scenes, name):
    """Over random motions of each problem's arm (many grazing or entering the obstacles), whenever the compiled
    test calls a motion clear, shapely finds no contact at any of its sub-steps; and it does call most clear
    motions clear, so shapely is rarely needed."""
    scene = scenes[name]
    obstacles = world.obstacle_geometries(scene.obstacle_arrays())
    edges, offsets = world.obstacle_edges(scene.obstacle_arrays())
    links = np.asarray(scene.arm.links)
    half = scene.arm.link_width / 2
    rng = np.random.default_rng(BUILTIN.index(name))
    vouched = clear = 0
    for _ in range(600):
        actual = np.array([rng.uniform(lo, hi) for lo, hi in scene.arm.ranges])
        joint = int(rng.integers(3))
        delta = float(rng.choice([-1, 1]) * rng.uniform(3.0, 6.0))
        count = max(1, int(np.ceil(abs(delta) / 1.0)))
        path = np.repeat(actual[None, :], count, axis=0)
        path[:, joint] = actual[joint] + delta * np.arange(1, count + 1) / count
        free = not world.colliding(scene.arm.joints(path), obstacles, half).any()
        says = world.clear_along(actual, joint, actual[joint], delta, count, links, edges, offsets, half + world.CLEAR_MARGIN)
        assert free or not says
        clear += free
        vouched += says
    assert 100 < vouched and vouched >= 0.9 * clear


@pytest.mark.parametrize("ideal", [False, True], ids=["servo-error", "ideal-servos"])
def test_steps_match_the_reference_robot(scenes, ideal):
    """Long random walks in each problem (steps that move, steps refused by contact with the links that touch,
    steps refused at a limit) give the same step results and true angles on the fast robot as on the
    reference one."""
    servo = ServoParams.ideal() if ideal else ServoParams()
    contacts = 0
    for name in BUILTIN:
        scene = scenes[name]
        fast = LabRobot(scene, CameraParams().noiseless(), servo, seed=2)
        reference = ReferenceRobot(scene, CameraParams().noiseless(), servo, seed=2)
        rng = np.random.default_rng(BUILTIN.index(name))
        for _ in range(400):
            joint, direction = Joint(int(rng.integers(3))), int(rng.choice([-1, 1]))
            result = fast.step(joint, direction)
            assert result == reference.step(joint, direction)
            np.testing.assert_array_equal(fast.true_angles, reference.true_angles)
            contacts += bool(result.contacts)
    assert contacts > 30


@pytest.mark.parametrize("camera_name", sorted(CAMERAS))
def test_exposures_are_the_frames_capture_gives(scenes, camera_name):
    """A robot's exposure stands for its capture: of two robots of the same seed at the same true angles
    (anywhere, the arm partly or wholly out of view included), one exposing and one capturing frame after
    frame, the exposure's whole frame is the capture's, its window around the arm (at several margins) is
    the frame's own pixels there, with the arm's box inside it, single pixels anywhere are the frame's,
    and the frame's pixels outside the arm's box lie within the robot's background bounds."""
    params = CAMERAS[camera_name]
    rng = np.random.default_rng(21 + sorted(CAMERAS).index(camera_name))
    cut = 0
    for name in BUILTIN:
        scene = scenes[name]
        exposing, capturing = LabRobot(scene, params, seed=6), LabRobot(scene, params, seed=6)
        assert exposing.exposes
        low, high = exposing.background_bounds()
        assert not low.flags.writeable and not high.flags.writeable and (low <= high).all()
        for angles in _random_angles(rng, scene.arm, 60):
            exposing._actual, capturing._actual = angles.copy(), angles.copy()
            exposure = exposing.exposure()
            frame = capturing.capture()
            assert exposure.shape == frame.shape[:2]
            np.testing.assert_array_equal(exposure.frame(), frame)
            x0, y0, x1, y1 = exposure.arm_box
            for margin in (0, 2, 7):
                window, (wx, wy) = exposure.window(margin)
                if x1 <= x0:
                    assert window.shape == (0, 0, 3)
                    continue
                assert wx <= x0 and wy <= y0 and x1 <= wx + window.shape[1] and y1 <= wy + window.shape[0]
                np.testing.assert_array_equal(window, frame[wy : wy + window.shape[0], wx : wx + window.shape[1]])
            cut += x1 > x0 and (x0 == 0 or y0 == 0 or x1 == frame.shape[1] or y1 == frame.shape[0])
            xs, ys = rng.integers(0, frame.shape[1], 300), rng.integers(0, frame.shape[0], 300)
            np.testing.assert_array_equal(exposure.pixels(xs, ys), frame[ys, xs])
            outside = np.ones(frame.shape[:2], bool)
            outside[y0:y1, x0:x1] = False
            assert (frame[outside] >= low[outside]).all() and (frame[outside] <= high[outside]).all()
    assert cut >= 10, "the sample should include arms cut by the frame's edge"
    if camera_name == "lab":
        np.testing.assert_array_equal(exposing.capture(), capturing.capture())  # the streams went on alike


def test_an_exposure_with_the_arm_out_of_view(scenes):
    """A camera looking away from the arm: the exposure's arm box and window are empty, its frame and pixels
    are the capture's."""
    params = replace(CameraParams(), position=(900.0, 900.0, 700.0), look_at=(900.0, 920.0))
    exposing, capturing = LabRobot(scenes["problem1"], params, seed=2), LabRobot(scenes["problem1"], params, seed=2)
    for _ in range(3):
        exposure, frame = exposing.exposure(), capturing.capture()
        x0, y0, x1, y1 = exposure.arm_box
        assert x1 <= x0 and exposure.window(2)[0].shape == (0, 0, 3)
        np.testing.assert_array_equal(exposure.frame(), frame)
        np.testing.assert_array_equal(exposure.pixels([0, 319, 5], [0, 239, 200]), frame[[0, 239, 200], [0, 319, 5]])


def test_a_changed_capture_is_not_exposed(scenes):
    """A robot whose capture is not the lab's own (a subclass's, a patched one) says its exposures do not
    stand for it."""

    class Blank(LabRobot):
        def capture(self):
            return np.zeros((240, 320, 3), np.uint8)

    scene = scenes["problem1"]
    assert LabRobot(scene).exposes and not Blank(scene).exposes
    patched = LabRobot(scene)
    patched.capture = lambda: np.zeros((240, 320, 3), np.uint8)
    assert not patched.exposes


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**63 - 1), normals=st.lists(st.integers(0, 3), min_size=1, max_size=20))
def test_noise_offsets_are_numpys_bounded_integers(seed, normals):
    """The noise pool's cut (camera._offsets, from one raw 64-bit output) is rng.integers(0, 64, size=2) to the bit,
    frame after frame, with the frame's normal draws (its gain and offset levels) between."""
    from handeye.lab.camera import _NOISE_MARGIN, _offsets

    assert _NOISE_MARGIN == 64  # _offsets keeps 6 bits of each half
    ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
    for count in normals:
        ours.normal(size=count)
        numpys.normal(size=count)
        assert _offsets(ours) == tuple(int(v) for v in numpys.integers(0, _NOISE_MARGIN, size=2))
    assert ours.normal() == numpys.normal()  # and the stream after them the same
