"""The lab camera: a tilted pinhole with barrel distortion that must see the whole bench."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.lab.arm import ArmParams
from handeye.lab.camera import BENCH, LINK, MARKER, OBSTACLE, Camera, CameraParams, view_outline
from handeye.lab.scene import VIEW_X, VIEW_Y, lattice_poses


@pytest.fixture(scope="module")
def camera() -> Camera:
    return Camera()


def _imaged_length(camera: Camera, point, delta) -> float:
    p = np.asarray(point, dtype=float)
    a, b = camera.project(np.stack([p, p + np.asarray(delta, dtype=float)]))
    return float(np.linalg.norm(b - a))


def test_optical_axis_images_to_centre(camera):
    """Without lens distortion the look-at point is on the optical axis and images exactly at the principal point (160, 120) px."""
    from dataclasses import replace

    pinhole = Camera(replace(camera.params, distortion=(0.0, 0.0, 0.0, 0.0, 0.0)))
    np.testing.assert_allclose(pinhole.project(np.array(camera.params.look_at)), [160.0, 120.0], atol=1e-6)


def test_image_orientation(camera):
    """World +x runs right in the image and world +y runs up (image y decreases)."""
    c = np.array(camera.params.look_at)
    here, right, up = camera.project(np.stack([c, c + [10, 0], c + [0, 10]]))
    assert right[0] > here[0] + 5 and abs(right[1] - here[1]) < 1.5
    assert up[1] < here[1] - 5 and abs(up[0] - here[0]) < 1.5


def test_project_keeps_leading_shape(camera):
    """project maps (..., 2) mm to (..., 2) px and agrees point by point."""
    pts = np.random.default_rng(0).uniform([-60, -40], [380, 290], size=(3, 4, 2))
    out = camera.project(pts)
    assert out.shape == (3, 4, 2)
    np.testing.assert_allclose(out[1, 2], camera.project(pts[1, 2]))


def test_view_region_corners_inside_image(camera):
    """The four corners of the required view region x -60..380, y -40..290 mm project inside the 320 x 240 image."""
    corners = np.array([[VIEW_X[0], VIEW_Y[0]], [VIEW_X[1], VIEW_Y[0]], [VIEW_X[1], VIEW_Y[1]], [VIEW_X[0], VIEW_Y[1]]])
    assert (VIEW_X, VIEW_Y) == ((-60.0, 380.0), (-40.0, 290.0))
    pixels = camera.project(corners)
    assert camera.in_view(pixels).all(), pixels
    assert np.all((pixels >= 0) & (pixels <= [319, 239]))


def test_view_region_border_inside_image(camera):
    """Not only the corners: the whole border of the view region (which bends under the lens) is inside the image."""
    assert camera.in_view(view_outline(camera, samples=200)).all()


def test_region_beyond_view_falls_outside_somewhere(camera):
    """The camera is not needlessly wide: a point 200 mm beyond each side of the view region images outside the frame."""
    cx, cy = np.mean(VIEW_X), np.mean(VIEW_Y)
    far = np.array([[VIEW_X[0] - 200, cy], [VIEW_X[1] + 200, cy], [cx, VIEW_Y[0] - 200], [cx, VIEW_Y[1] + 200]])
    assert not camera.in_view(camera.project(far)).any()


def test_finger_length_varies_over_lattice(camera):
    """Over every lattice pose with all four joints in view, the imaged finger length spreads by at least 15% (README: 25 to 36 px)."""
    arm = ArmParams()
    joints = arm.joints(lattice_poses(arm))
    pixels = camera.project(joints)
    visible = camera.in_view(pixels).all(axis=-1)
    assert visible.sum() > 10_000
    finger = np.linalg.norm(pixels[..., 3, :] - pixels[..., 2, :], axis=-1)[visible]
    assert finger.max() >= 1.15 * finger.min()
    assert 20 < finger.min() < 30 and 30 < finger.max() < 40


@pytest.mark.parametrize("delta", [(10.0, 0.0), (0.0, 10.0)], ids=["along-x", "along-y"])
def test_top_left_is_compressed(camera, delta):
    """The paper's Fig. 8: a 10 mm segment at the bench's top left (-40, 270) images shortest of the four corners and over 10% shorter
    than in the middle, which images longest ("the top-left corner appears compressed and the middle region appears enlarged")."""
    top_left = _imaged_length(camera, (-40.0, 270.0), delta)
    middle = _imaged_length(camera, (160.0, 125.0), delta)
    others = [_imaged_length(camera, corner, delta) for corner in ((360.0, -20.0), (360.0, 270.0), (-40.0, -20.0))]
    assert top_left < 0.9 * middle
    assert top_left < min(others)
    assert middle > max(others)


def test_projection_is_not_affine(camera):
    """An affine map fitted by least squares to the projected view grid misses some points by more than 5 px."""
    xs = np.linspace(*VIEW_X, 23)
    ys = np.linspace(*VIEW_Y, 18)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    pixels = camera.project(grid)
    design = np.column_stack([grid, np.ones(len(grid))])
    coef, *_ = np.linalg.lstsq(design, pixels, rcond=None)
    residual = np.linalg.norm(design @ coef - pixels, axis=1)
    assert residual.max() > 5.0
    assert np.sqrt(np.mean(residual**2)) > 2.0


def test_lens_distortion_is_barrel(camera):
    """With k1 < 0 a point far from the axis images closer to the centre than the undistorted pinhole puts it."""
    from dataclasses import replace as _replace

    pinhole = Camera(_replace(camera.params, distortion=(0.0, 0.0, 0.0, 0.0, 0.0)))
    corner = np.array([VIEW_X[0], VIEW_Y[1]])
    centre = np.array([160.0, 120.0])
    assert np.linalg.norm(camera.project(corner) - centre) < np.linalg.norm(pinhole.project(corner) - centre)
    # On the axis the lens does nothing.
    from dataclasses import replace

    straight = Camera(replace(camera.params, distortion=(0.0, 0.0, 0.0, 0.0, 0.0)))
    axis = np.array(camera.params.look_at)
    np.testing.assert_allclose(camera.project(axis), straight.project(axis), atol=1e-9)


def test_noiseless_render_colours(problem1):
    """A noiseless frame of problem1 shows the green target, the dark block, the pale bench and the orange arm with blue markers where they project."""
    camera = Camera(CameraParams().noiseless())
    joints = problem1.arm.joints(problem1.initial)
    frame = camera.render(problem1, joints)
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8

    def at(point):
        u, v = np.round(camera.project(np.asarray(point, dtype=float))).astype(int)
        return frame[v, u].astype(int)

    target = at(problem1.target.center)
    assert target[1] > target[0] + 60 and target[1] > target[2] + 60  # green dominates (BGR)
    assert np.all(np.abs(at((185.0, 200.0)) - np.array(OBSTACLE)) < 12)
    assert np.all(np.abs(at((100.0, 20.0)) - np.array(BENCH)) < 25)  # open bench, away from everything
    assert np.all(np.abs(at((0.0, 75.0)) - np.array(LINK)) < 25)  # middle of the upper arm
    assert np.all(np.abs(at(joints[1]) - np.array(MARKER)) < 25)  # the elbow's marker


def test_vignette_darkens_corners(problem1):
    """The vignette darkens the image corners by 12% relative to the centre on an empty bench."""
    camera = Camera(CameraParams().noiseless())
    scene = problem1.cleared()
    frame = camera.render(scene, scene.arm.joints((180.0, 0.0, 0.0))).astype(float)
    # Far from the arm (which lies along -x, at the image's left) and the target.
    centre = frame[120, 160]
    corner = frame[2, 317]
    np.testing.assert_allclose(corner / centre, 1 - 0.12, atol=0.02)


def _shoelace(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_clipping_a_polygon_to_a_box_by_hand():
    """A square half over the box's right side keeps its left half; a concave U across the bottom keeps its two
    arms' stubs and the part of its base inside; a polygon inside is returned as it is; one outside is empty."""
    from handeye.lab.camera import _clip_to_box

    square = np.array([[5.0, 0.0], [15.0, 0.0], [15.0, 10.0], [5.0, 10.0]])
    cut = _clip_to_box(square, 0.0, 0.0, 10.0, 10.0)
    assert _shoelace(cut) == pytest.approx(50.0) and cut[:, 0].max() == 10.0
    u = np.array([[1.0, -5.0], [9.0, -5.0], [9.0, 8.0], [7.0, 8.0], [7.0, 2.0], [3.0, 2.0], [3.0, 8.0], [1.0, 8.0]])
    assert _shoelace(_clip_to_box(u, 0.0, 0.0, 10.0, 10.0)) == pytest.approx(_shoelace(u) - 8.0 * 5.0)
    inside = np.array([[1.0, 1.0], [4.0, 1.5], [2.0, 3.0]])
    assert _clip_to_box(inside, 0.0, 0.0, 10.0, 10.0) is inside
    assert len(_clip_to_box(inside + 100.0, 0.0, 0.0, 10.0, 10.0)) == 0


def test_an_obstacle_reaching_metres_off_the_bench_is_drawn_as_its_part_in_view():
    """A triangle with corners 9 m away (the scene allows 10 m) is drawn as the same triangle cut at 1 m: the
    projected corners used to overflow OpenCV's fixed-point coordinates (a warning, and obstacle pixels where there
    were none: 22,873 of them against 8,857). The two differ only along the long edge's pixels (4 mm chords of one
    curve, from other starting points)."""
    import warnings

    from handeye.lab.camera import _DISC, TARGET, _clip_to_box, _densify
    from handeye.lab.scene import Scene, Target

    triangle = ((200.0, 100.0), (9000.0, 100.0), (9000.0, 9000.0))
    scene = Scene(name="far", description="", initial=(90.0, -45.0, -45.0), target=Target(center=(280.0, 55.0), radius=12.0), obstacles=(triangle,))
    camera = Camera(CameraParams().noiseless())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        far = camera.render_background(scene)
    near = np.empty_like(far)
    near[:] = BENCH
    camera._fill(near, _densify(_clip_to_box(np.array(triangle), -1000.0, -1000.0, 1000.0, 1000.0), 4.0), OBSTACLE)
    camera._fill(near, np.asarray(scene.target.center) + scene.target.radius * _DISC, TARGET)
    obstacle = lambda image: int((image == OBSTACLE).all(axis=2).sum())  # noqa: E731
    assert abs(obstacle(far) - obstacle(near)) <= 0.002 * obstacle(near)
    assert int((far != near).any(axis=2).sum()) <= 0.02 * obstacle(near)
