"""The vision system: crafted images with known answers, doctored frames it
must refuse, and accuracy against the lab's ground truth."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from handeye.lab.camera import BENCH, LINK, MARKER, OBSTACLE, TARGET
from handeye.lab.robot import LabRobot
from handeye.lab.scene import load_scene
from handeye.grading.groundtruth import eye_test
from handeye.vision import VisionError, locate_joints, observe, read_image

SHOULDER, ELBOW, WRIST, TIP = (40.0, 200.0), (140.0, 120.0), (220.0, 150.0), (255.0, 170.0)


def crafted(tip_shape="triangle", with_target=True) -> np.ndarray:
    """A 320x240 frame drawn by hand: three blue discs and a blue triangle on
    an orange chain, a green target and a dark block."""
    image = np.empty((240, 320, 3), np.uint8)
    image[:] = BENCH
    cv2.rectangle(image, (150, 20), (180, 80), OBSTACLE, -1)
    if with_target:
        cv2.circle(image, (280, 60), 9, TARGET, -1, cv2.LINE_AA)
    chain = [SHOULDER, ELBOW, WRIST, TIP]
    for a, b in zip(chain[:-1], chain[1:]):
        cv2.line(image, tuple(map(int, a)), tuple(map(int, b)), LINK, 9, cv2.LINE_AA)
    for c in chain[:3]:
        cv2.circle(image, tuple(map(int, c)), 6, MARKER, -1, cv2.LINE_AA)
    if tip_shape == "triangle":
        r = 10.0
        angles = np.radians([0, 120, 240]) + np.arctan2(TIP[1] - WRIST[1], TIP[0] - WRIST[0])
        pts = np.stack([TIP[0] + r * np.cos(angles), TIP[1] + r * np.sin(angles)], 1)
        cv2.fillPoly(image, [np.round(pts * 16).astype(np.int32)], MARKER, cv2.LINE_AA, shift=4)
    else:
        cv2.circle(image, tuple(map(int, TIP)), 6, MARKER, -1, cv2.LINE_AA)
    return image


def test_crafted_frame_gives_every_joint_where_it_was_drawn():
    """On a hand-drawn frame each joint is found within 0.5 px of where it was drawn, and named right."""
    joints = locate_joints(crafted())
    np.testing.assert_allclose(joints, np.array([SHOULDER, ELBOW, WRIST, TIP]), atol=0.5)


def test_crafted_frame_target_and_obstacles():
    """The target's centre and radius and the obstacle's pixel count match the drawing."""
    seen = observe(crafted())
    np.testing.assert_allclose(seen.target_center, (280, 60), atol=0.3)
    assert seen.target_radius == pytest.approx(9.0, abs=0.7)
    assert seen.obstacle_mask.sum() == pytest.approx(31 * 61, rel=0.02)
    assert not seen.obstacle_mask[100:, :].any()


def test_no_target_is_refused():
    """A frame without a green target is refused, naming the target."""
    with pytest.raises(VisionError) as info:
        observe(crafted(with_target=False))
    assert info.value.missing == "target"


def test_no_arm_is_refused():
    """A frame with no arm in it is refused, naming the arm."""
    image = np.empty((240, 320, 3), np.uint8)
    image[:] = BENCH
    cv2.circle(image, (280, 60), 9, TARGET, -1)
    with pytest.raises(VisionError) as info:
        observe(image)
    assert info.value.missing == "arm"


def test_round_fingertip_cannot_be_named():
    """Four round markers: no triangle, so no fingertip, and the frame is refused."""
    with pytest.raises(VisionError) as info:
        locate_joints(crafted(tip_shape="disc"))
    assert info.value.missing == "fingertip"


def rendered(pose=(60.0, -30.0, -30.0)) -> tuple[np.ndarray, LabRobot]:
    robot = LabRobot(load_scene("problem1").cleared(), seed=3)
    robot.reset(pose)
    return robot.capture(), robot


def test_a_speck_of_marker_blue_beside_four_markers_is_not_a_fifth_marker():
    """A few pixels of marker blue away from the arm (a JPEG's ringing on a dark edge): the four markers are read
    as without it; a fifth blob of a marker's size is still refused."""
    image, robot = rendered()
    clean = locate_joints(image)
    specked = image.copy()
    specked[200:203, 20:23] = MARKER  # 9 px: above the blob floor, far below a marker's ~100
    assert np.array_equal(locate_joints(specked), clean)
    fifth = image.copy()
    cv2.circle(fifth, (30, 200), 5, MARKER, -1)  # a disc as large as a marker
    with pytest.raises(VisionError, match="5 joint markers found"):
        locate_joints(fifth)


def test_a_webcam_jpeg_frame_reads_as_its_png():
    """The same frame saved as JPEG at quality 60: the joints within half a pixel of the PNG's."""
    image, _ = rendered()
    jpeg = cv2.imdecode(cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 60])[1], cv2.IMREAD_COLOR)
    assert np.abs(locate_joints(jpeg) - locate_joints(image)).max() < 0.5


def test_hidden_fingertip_is_refused():
    """Painting over the fingertip triangle leaves three markers: refused, not guessed."""
    image, robot = rendered()
    tip = np.round(robot.true_pixels()[3]).astype(int)
    cv2.circle(image, tuple(tip), 9, BENCH, -1)
    with pytest.raises(VisionError) as info:
        locate_joints(image)
    assert info.value.missing == "joints"


def test_overlapping_markers_are_refused():
    """Two markers painted into one blob cannot be named."""
    image, robot = rendered()
    px = np.round(robot.true_pixels()).astype(int)
    cv2.line(image, tuple(px[1]), tuple(px[2]), MARKER, 8)
    with pytest.raises(VisionError):
        locate_joints(image)


def test_marker_cut_by_the_border_is_refused():
    """A marker touching the image border is refused (part of the arm is out of view)."""
    image, robot = rendered()
    px = np.round(robot.true_pixels()[1]).astype(int)
    cv2.line(image, tuple(px), (px[0], 0), MARKER, 6)
    with pytest.raises(VisionError):
        locate_joints(image)


def test_grey_image_is_refused():
    """A single-channel image is refused as a frame, not misread."""
    with pytest.raises(VisionError) as info:
        observe(np.zeros((240, 320), np.uint8))
    assert info.value.missing == "frame"


def test_read_image_names_a_file_that_is_not_an_image(tmp_path):
    """A file that is not PNG or JPEG gives an error naming the file."""
    path = tmp_path / "notes.png"
    path.write_text("hello")
    with pytest.raises(ValueError, match="notes.png"):
        read_image(path)


def test_jpeg_frames_are_read(tmp_path):
    """A JPEG of a rendered frame is read as well as the PNG is."""
    image, robot = rendered()
    path = tmp_path / "frame.jpg"
    cv2.imwrite(str(path), image, [cv2.IMWRITE_JPEG_QUALITY, 95])
    found = locate_joints(read_image(path))
    assert np.abs(found - robot.true_pixels()).max() < 1.0


@pytest.mark.parametrize("name", ["problem1", "problem2", "problem3"])
def test_accuracy_against_ground_truth(name):
    """Over 2,000 random collision-free poses, camera noise on: median joint error <= 1 px, p99 <= 3 px, none misnamed."""
    scene = load_scene(name)
    result = eye_test(scene, LabRobot(scene, seed=11), poses=2000, seed=5)
    assert result.poses == 2000
    assert result.median_error_px <= 1.0
    assert result.p99_error_px <= 3.0
    assert result.misnamed == 0
    assert result.unreadable < 0.2 * result.poses


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "handeye.cli", *args], capture_output=True, text=True)


def test_see_cli_prints_the_issue_keys(tmp_path):
    """`handeye see IMAGE --json` prints shoulder..fingertip, target and obstacle_pixels, and writes the overlay."""
    image, robot = rendered()
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), image)
    overlay = tmp_path / "overlay.png"
    done = run_cli("see", str(path), "--json", "--overlay", str(overlay))
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert {"shoulder", "elbow", "wrist", "fingertip", "target", "obstacle_pixels"} <= set(data)
    assert set(data["target"]) == {"center", "radius"}
    np.testing.assert_allclose(np.array([data[k] for k in ("shoulder", "elbow", "wrist", "fingertip")]), robot.true_pixels(), atol=1.0)
    assert cv2.imread(str(overlay)) is not None


def test_see_cli_refuses_a_doctored_frame_without_traceback(tmp_path):
    """A frame with the target painted out: non-zero exit, a message naming what is missing, no traceback."""
    image, _ = rendered()
    image[cv2.inRange(image, (0, 100, 0), (120, 255, 110)) > 0] = BENCH
    path = tmp_path / "no-target.png"
    cv2.imwrite(str(path), image)
    done = run_cli("see", str(path))
    assert done.returncode == 1
    assert "target" in done.stderr and "no-target.png" in done.stderr
    assert "Traceback" not in done.stderr + done.stdout
    overlay = tmp_path / "why.png"
    done = run_cli("see", str(path), "--overlay", str(overlay))  # the overlay shows the regions found: the arm's, no target's
    assert done.returncode == 1 and "the colour regions vision found" in done.stderr, done.stderr
    drawn = cv2.imread(str(overlay))
    assert drawn.shape == (2 * image.shape[0], 2 * image.shape[1], 3)
    orange = lambda frame: (cv2.inRange(frame, (0, 90, 180), (90, 190, 255)) > 0).sum()  # noqa: E731
    yellow = lambda frame: (cv2.inRange(frame, (0, 200, 120), (80, 255, 255)) > 0).sum()  # noqa: E731
    assert orange(drawn) > 500 and yellow(drawn) < 50  # (a few blended pixels at the links' edges)
    from handeye.vision import draw_regions

    whole, _ = rendered()
    assert yellow(draw_regions(whole)) > 300  # the same frame with its target: the target's region drawn


def test_see_cli_bad_file_exits_2(tmp_path):
    """A missing file and a non-image both exit 2 with the file named."""
    for path in (tmp_path / "missing.png", tmp_path / "text.png"):
        if path.name == "text.png":
            path.write_text("not an image")
        done = run_cli("see", str(path))
        assert done.returncode == 2
        assert path.name in done.stderr
        assert "Traceback" not in done.stderr


def test_a_marker_too_faint_to_weigh_falls_back_to_its_box_centre():
    """A blob with no blueness above half the threshold (seen once in a live frame, where it divided by zero) gets its box's centre."""
    from handeye.vision import _weighted_centroid

    grey = np.full((40, 40, 3), 128, np.uint8)
    assert np.allclose(_weighted_centroid(grey, 10, 20, 5, 7), [12.0, 23.0])


@pytest.mark.parametrize("name", ["problem1", "problem2", "problem3"])
def test_the_target_is_seen_at_its_true_size(name):
    """Vision's target radius and centre match the projection of the real 12 mm disc: within 0.15 px and 0.15 px.
    (The lab once drew every shape half a pixel too large, so programs stopped on the image's rim of the target
    12 to 13 mm from its centre: 'reached' by the robot's vision, a miss by ground truth.)"""
    from handeye.lab.scene import load_scene
    from handeye.study.rig import Rig

    scene = load_scene(name)
    robot = Rig().robot(scene, seed=0)
    seen = observe(robot.capture())
    angles = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    rim = robot.camera.project(np.asarray(scene.target.center) + scene.target.radius * np.stack([np.cos(angles), np.sin(angles)], 1))
    x, y = rim[:, 0], rim[:, 1]
    true_radius = np.sqrt(0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))) / np.pi)
    assert abs(seen.target_radius - true_radius) < 0.15
    assert np.linalg.norm(seen.target_center - robot.camera.project(np.asarray(scene.target.center)[None])[0]) < 0.15


def invoke(*args):
    """`handeye ARGS` in-process (typer's CliRunner): (exit code, stdout, stderr, exception)."""
    from typer.testing import CliRunner

    from handeye.cli import app

    done = CliRunner().invoke(app, [str(a) for a in args])
    return done.exit_code, done.stdout, done.stderr, done.exception


def test_see_a_folder_is_bad_input(tmp_path):
    """`see DIR`: exit 2, "is a folder", not IsADirectoryError."""
    code, _, stderr, exception = invoke("see", tmp_path)
    assert code == 2 and f"{tmp_path}: is a folder, not an image file" in stderr
    assert isinstance(exception, SystemExit)


def test_a_truncated_png_gives_one_line_and_no_libpng_warning(tmp_path):
    """libpng's own "libpng error: ..." is caught during the read and folded into our one line (checked at the file descriptor, in a subprocess)."""
    image, _ = rendered()
    ok, data = cv2.imencode(".png", image)
    path = tmp_path / "cut.png"
    path.write_bytes(data.tobytes()[: len(data) // 2])
    done = run_cli("see", str(path))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "cut.png: not an image OpenCV can read" in lines[0], done.stderr
    with pytest.raises(ValueError, match="cut.png"):
        read_image(path)


def test_a_greyscale_frame_is_named_greyscale(tmp_path):
    """One-channel PNGs and three equal channels: "greyscale", and that a colour (BGR) frame is needed; exit 2 from `see` and `evolve`."""
    image, _ = rendered()
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    one = tmp_path / "grey.png"
    three = tmp_path / "grey3.png"
    cv2.imwrite(str(one), grey)
    cv2.imwrite(str(three), cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))
    for path in (one, three):
        for command in (("see", path), ("evolve", path, "--generations", "1")):
            code, _, stderr, _ = invoke(*command)
            assert code == 2 and "is a greyscale image" in stderr and "colour (BGR)" in stderr, (command, stderr)
            assert "no green target" not in stderr
    with pytest.raises(VisionError, match="greyscale"):
        observe(grey)


@pytest.mark.parametrize("size", [(640, 480), (4000, 3000)])
def test_a_picture_of_another_size_names_both_sizes(tmp_path, size):
    """A picture scene that is not the camera's 320 x 240 is refused by its size (before any table is swept), not "matches no pose"."""
    image, _ = rendered()
    path = tmp_path / "big.png"
    cv2.imwrite(str(path), cv2.resize(image, size, interpolation=cv2.INTER_NEAREST))
    code, _, stderr, _ = invoke("run", "s+", path)
    assert code == 2 and f"the picture is {size[0]} x {size[1]} px, not the camera's 320 x 240" in stderr, stderr


def test_an_unreadable_frame_exits_alike_from_see_and_evolve(tmp_path):
    """The README's codes: a usable image vision cannot read (no target, no arm) is "the work failed", 1, from `see` and from
    `evolve IMAGE` alike (before any table is swept); a file that is no image is bad input, 2, from both."""
    blank = tmp_path / "bench.png"
    cv2.imwrite(str(blank), np.full((240, 320, 3), BENCH, np.uint8))
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"\x89PNG not really")
    for path, expected in ((blank, 1), (junk, 2)):
        for command in (("see", path), ("evolve", path, "--generations", "1")):
            code, _, stderr, _ = invoke(*command)
            assert code == expected, (command, code, stderr)
            assert path.name in stderr and len(stderr.strip().splitlines()) == 1


def test_a_world_is_not_made_of_a_frame_with_a_second_target_or_the_arm_on_the_target():
    """``whole_target`` (`see`, worlds made from a frame, `rig check`): a second green disc a quarter of the target's
    size or more, or the arm touching the target, is refused by name (the larger disc was taken, or the visible part
    of the covered one). A green speck is not a second target, and without ``whole_target`` (the robot controller's
    reading) the frame is read as before."""
    frame, _ = rendered()
    whole = observe(frame, whole_target=True)
    h, w = frame.shape[:2]
    for radius, refused in ((9, True), (3, False)):
        doctored = frame.copy()
        cv2.circle(doctored, (30, h - 30), radius, TARGET, -1)
        if refused:
            with pytest.raises(VisionError, match=r"two green regions large enough to be the target \(\d+ px and \d+ px\)"):
                observe(doctored, whole_target=True)
        else:
            np.testing.assert_allclose(observe(doctored, whole_target=True).target_center, whole.target_center)
    scene = load_scene("problem1").cleared()
    robot = LabRobot(scene, seed=3)
    centre, r = np.asarray(scene.target.center), scene.target.radius
    on = next(pose for pose in ((s, e, 0.0) for s in range(0, 95, 5) for e in range(-150, 5, 5))
              if np.hypot(*(scene.arm.joints(pose)[3] - centre)) <= r - 3)
    robot.reset(on)
    covered = robot.capture()
    with pytest.raises(VisionError, match="the arm touches the target, hiding part of it"):
        observe(covered, whole_target=True)
    observe(covered)  # the controller reads such frames (the fingertip on the target) as it did
