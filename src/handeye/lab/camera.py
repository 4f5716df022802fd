"""The lab's camera: a tilted pinhole with lens distortion, and a renderer of
what it sees.

The paper's camera was non-linear (section 6, Fig. 8: "the top-left corner
appears compressed and the middle region appears enlarged. The distortion is
highly non-linear"). This one is too: it hangs 700 mm above the bench, a
little right of and below its middle, tilted slightly so the far top left of
the bench is farthest from it, and its cheap wide lens has strong barrel
distortion (k1 = -0.55, k2 = 0.15): the middle of the view is magnified
against the edges, most of all against the top left. Projection is OpenCV's
pinhole model with radial and tangential distortion (``cv2.projectPoints``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

from handeye.lab.arm import ArmParams
from handeye.lab.scene import VIEW_X, VIEW_Y, Scene

# Colours, BGR. The arm is orange with blue joint markers and a blue triangular
# fingertip; obstacles are dark; the target is green; the bench is pale grey.
BENCH = (180, 190, 196)
OBSTACLE = (70, 62, 58)
TARGET = (60, 175, 50)
LINK = (40, 130, 235)
MARKER = (170, 60, 30)


@dataclass(frozen=True)
class CameraParams:
    """Where the camera is and how its lens and sensor behave."""

    width: int = 320  # [px]
    height: int = 240  # [px]
    position: tuple[float, float, float] = (170.0, 100.0, 700.0)  # [mm] above the bench, a little right of and below its middle
    look_at: tuple[float, float] = (161.6, 123.0)  # [mm] point on the bench at the optical axis
    focal: float = 501.4  # [px]
    distortion: tuple[float, float, float, float, float] = (-0.55, 0.15, 0.0, 0.0, 0.0)  # k1 k2 p1 p2 k3 (OpenCV)
    noise: float = 3.0  # [grey levels] sensor noise, standard deviation
    gain_jitter: float = 0.03  # relative frame-to-frame lighting gain, standard deviation
    offset_jitter: float = 3.0  # [grey levels] frame-to-frame lighting offset, standard deviation
    vignette: float = 0.12  # relative darkening at the image corners

    def noiseless(self) -> "CameraParams":
        from dataclasses import replace

        return replace(self, noise=0.0, gain_jitter=0.0, offset_jitter=0.0)


def _rotation(position: np.ndarray, look_at: np.ndarray) -> np.ndarray:
    """World-to-camera rotation: optical axis toward ``look_at``, world +y up in the image."""
    forward = look_at - position
    forward /= np.linalg.norm(forward)
    right = np.cross(np.array([0.0, -1.0, 0.0]), forward)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.stack([right, down, forward])


def _densify(polygon: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a closed polygon's edges every ``spacing`` mm, so straight
    edges bend under the lens as they would."""
    out = []
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        t = np.arange(n)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


_SHIFT = 4  # fixed-point bits for sub-pixel drawing
_NOISE_BITS = 6  # a frame cuts the noise pool at offsets below 2**_NOISE_BITS (see _offsets)
_NOISE_MARGIN = 1 << _NOISE_BITS  # [px] the noise pool is this much larger than the frame


_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * np.pi, 20, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, 20, endpoint=False))], axis=1)
_DISC = np.stack([np.cos(np.linspace(0, 2 * np.pi, 96, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, 96, endpoint=False))], axis=1)  # the target: fine enough that its area is the circle's


class Camera:
    """Projects the bench into the image and renders frames of a scene."""

    def __init__(self, params: CameraParams = CameraParams()):
        self.params = params
        position = np.asarray(params.position, dtype=np.float64)
        look_at = np.array([params.look_at[0], params.look_at[1], 0.0])
        rotation = _rotation(position, look_at)
        self._rotation = rotation
        self._rvec, _ = cv2.Rodrigues(rotation)
        self._tvec = -rotation @ position
        self._matrix = np.array([[params.focal, 0, params.width / 2], [0, params.focal, params.height / 2], [0, 0, 1.0]])
        self._dist = np.asarray(params.distortion, dtype=np.float64)
        self._vignette = self._vignette_field()
        self._benches: dict = {}  # scene -> its bench, plain and lit (see _lit_bench)
        self._bench_ranges: dict = {}  # id of a bench's lit images -> (them, their least and greatest values; see _bench_range)
        self._bounds: dict = {}  # (id of a bench's least values, a noise range) -> (them, background_bounds)

    @property
    def shape(self) -> tuple[int, int]:
        return self.params.height, self.params.width

    def project(self, points: np.ndarray) -> np.ndarray:
        """(..., 2) bench points [mm] to (..., 2) image points [px] (x right, y down).

        OpenCV's pinhole and distortion model (``cv2.projectPoints``), written
        out in numpy for the bench plane z = 0 because the renderer calls it for
        every frame; a test holds the two equal.
        """
        points = np.asarray(points, dtype=np.float64)
        r, t = self._rotation, self._tvec
        x = points[..., 0, None] * r[:, 0] + points[..., 1, None] * r[:, 1] + t  # camera frame
        a = x[..., 0] / x[..., 2]
        b = x[..., 1] / x[..., 2]
        k1, k2, p1, p2, k3 = self._dist
        r2 = a * a + b * b
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        ad = a * radial + 2 * p1 * a * b + p2 * (r2 + 2 * a * a)
        bd = b * radial + p1 * (r2 + 2 * b * b) + 2 * p2 * a * b
        m = self._matrix
        return np.stack([m[0, 0] * ad + m[0, 2], m[1, 1] * bd + m[1, 2]], axis=-1)

    def project_opencv(self, points: np.ndarray) -> np.ndarray:
        """The same projection by ``cv2.projectPoints`` (the reference)."""
        points = np.asarray(points, dtype=np.float64)
        flat = points.reshape(-1, 2)
        world = np.concatenate([flat, np.zeros((flat.shape[0], 1))], axis=1)
        pixels, _ = cv2.projectPoints(world, self._rvec, self._tvec, self._matrix, self._dist)
        return pixels.reshape(points.shape)

    def in_view(self, pixels: np.ndarray, margin: float = 0.0) -> np.ndarray:
        px = np.asarray(pixels)
        return (
            (px[..., 0] >= margin)
            & (px[..., 0] <= self.params.width - 1 - margin)
            & (px[..., 1] >= margin)
            & (px[..., 1] <= self.params.height - 1 - margin)
        )

    # -- rendering ---------------------------------------------------------
    def _vignette_field(self) -> np.ndarray:
        h, w = self.shape
        yy, xx = np.mgrid[0:h, 0:w]
        r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
        field = 1.0 - self.params.vignette * r2 / 2.0
        return np.repeat(np.round(field * 255).astype(np.uint8)[:, :, None], 3, axis=2)

    def _fill(self, image: np.ndarray, world_polygon: np.ndarray, colour) -> None:
        _fill_coverage(image, self.project(world_polygon), colour)

    def render_background(self, scene: Scene) -> np.ndarray:
        """The bench with its obstacles and target, before lighting and noise."""
        h, w = self.shape
        image = np.empty((h, w, 3), dtype=np.uint8)
        image[:] = BENCH
        for polygon in scene.obstacle_arrays():
            self._fill(image, _densify(polygon, 4.0), OBSTACLE)
        center = np.asarray(scene.target.center)
        self._fill(image, center + scene.target.radius * _DISC, TARGET)
        return image

    def _arm_template(self, arm: ArmParams):
        """Outline templates, computed once per arm, densified so the lens bends
        the straight edges: for the links, (along, across) coordinates; for the
        markers and the tip, offsets in the finger's (u, v) frame."""
        key = (arm.links, arm.link_width, arm.marker_radius, arm.tip_radius)
        cached = getattr(self, "_template", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        along, across, owner = [], [], []
        for k, length in enumerate(arm.links):
            n = max(2, int(np.ceil(length / 6.0)) + 1)
            t = np.linspace(0.0, 1.0, n)
            along.append(np.concatenate([t, t[::-1]]))
            across.append(np.concatenate([np.full(n, 1.0), np.full(n, -1.0)]) * arm.link_width / 2)
            owner.append(np.full(2 * n, k))
        r = arm.tip_radius
        triangle = _densify(np.array([[r, 0.0], [-0.5 * r, 0.866 * r], [-0.5 * r, -0.866 * r]]), 4.0)
        sizes = [len(a) for a in along] + [len(_CIRCLE)] * 3 + [len(triangle)]
        ends = np.cumsum(sizes)
        template = (
            np.concatenate(along),
            np.concatenate(across),
            np.concatenate(owner),
            arm.marker_radius * _CIRCLE,
            triangle,
            [slice(int(a), int(b)) for a, b in zip(np.concatenate([[0], ends[:-1]]), ends)],  # each outline's rows
        )
        self._template = (key, template)
        return template

    def arm_polygons(self, joints: np.ndarray, arm: ArmParams) -> list[np.ndarray]:
        """Image outlines (fixed point, ``_SHIFT`` bits) of the three links, the three markers and the tip."""
        pixels, _, _ = self._arm_outline(np.asarray(joints, dtype=np.float64), arm, to_box=False)
        return [pixels[part] for part in self._arm_template(arm)[5]]

    def _arm_outline(self, joints: np.ndarray, arm: ArmParams, to_box: bool) -> tuple[np.ndarray, tuple[int, int, int, int], np.ndarray]:
        """The outlines of :meth:`arm_polygons` as one (N, 2) fixed-point array,
        the frame's box around them with the renderer's margin (x0, y0, x1,
        y1), and their (N, 2) image points before rounding; with ``to_box``
        (and a box that is not empty) the outlines are relative to the box's
        corner. One compiled pass in place of some twenty
        numpy calls, each float computed as numpy computed it (the numpy is
        kept in tests/lab_reference/camera.py; tests/lab/test_lab_fast_path.py
        holds the two equal to the bit)."""
        along, across, owner, circle, triangle, parts = self._arm_template(arm)
        count = parts[-1].stop
        pixels = np.empty((count, 2))
        out = np.empty((count, 2), dtype=np.int32)
        h, w = self.shape
        box = _outline_kernel(joints, along, across, owner, circle, triangle, self._rotation, self._tvec, self._dist, self._matrix, w, h, to_box, pixels, out)
        return out, box, pixels

    def draw_arm(self, image: np.ndarray, joints: np.ndarray, arm: ArmParams) -> None:
        """Draw the arm in place: orange links, blue joint markers on top, a blue triangular tip."""
        _fill_arm(image, self.arm_polygons(joints, arm))

    def backdrop(self, scene: Scene, rng: np.random.Generator | None = None) -> "Backdrop":
        """What stays the same from frame to frame of a scene, computed once:
        the bench lit at each gain level, and the sensor's noise pool (drawn
        from ``rng``)."""
        p = self.params
        plain, lit = self._lit_bench(scene)
        noise = []
        if p.noise or p.offset_jitter:
            h, w = self.shape
            rng = rng if rng is not None else np.random.default_rng(0)
            field = rng.normal(0, p.noise, size=(h + _NOISE_MARGIN, w + _NOISE_MARGIN, 3)) if p.noise else np.zeros((h + _NOISE_MARGIN, w + _NOISE_MARGIN, 3))
            offsets = p.offset_jitter * np.linspace(-2.0, 2.0, 9)
            levels = np.empty((len(offsets),) + field.shape, dtype=np.int8)
            _noise_levels(field.reshape(-1), offsets, levels.reshape(len(offsets), -1))
            noise = list(levels)
            ends = (levels[0], levels[-1])  # a pixel's level is monotone in the offset: its extremes are at the ends
            return Backdrop(plain, lit, noise, (int(min(e.min() for e in ends)), int(max(e.max() for e in ends))))
        return Backdrop(plain, lit, noise)

    def _lit_bench(self, scene: Scene) -> tuple[np.ndarray, dict]:
        """The scene's bench, plain and lit at each gain level: computed once
        per scene by this camera (the last few scenes are kept) and shared,
        read-only, by the backdrops of all its robots; a trial starts a fresh
        robot, and the bench is the same for every one."""
        key = scene
        try:
            found = self._benches.get(key)
        except TypeError:  # a scene that cannot be hashed: nothing to share
            found, key = None, None
        if found is None:
            plain = self.render_background(scene)
            lit = {}
            for level in range(-4, 5) if self.params.gain_jitter else (0,):
                gain = 1.0 + self.params.gain_jitter * level / 2.0
                lit[level] = cv2.multiply(plain, self._vignette, scale=gain / 255)
            for image in (plain, *lit.values()):
                image.flags.writeable = False
            found = (plain, lit)
            if key is not None:
                if len(self._benches) >= 8:
                    self._benches.pop(next(iter(self._benches)))
                self._benches[key] = found
        return found

    def render(self, scene: Scene, joints: np.ndarray, rng: np.random.Generator | None = None, backdrop: "Backdrop | None" = None) -> np.ndarray:
        """A camera frame of ``scene`` with the arm at true joint positions ``joints`` (4, 2).

        The arm is drawn over the bench, then lit: a fixed vignette (darker
        toward the corners), a frame-to-frame gain and offset, and Gaussian
        sensor noise. The bench's lit image is computed once per gain level;
        each frame lights only the box around the arm, then adds noise.
        """
        rng = rng if rng is not None else np.random.default_rng(0)
        backdrop = backdrop or self.backdrop(scene, rng)
        return self.expose(scene, joints, rng, backdrop).frame()

    def expose(self, scene: Scene, joints: np.ndarray, rng: np.random.Generator, backdrop: "Backdrop") -> "Exposure":
        """The frame :meth:`render` gives, as an :class:`Exposure` that renders only the parts of it asked
        for: all of it is decided here (the same draws from ``rng`` as :meth:`render`, so the frames after
        it are the same too), and the arm's box is drawn and lit."""
        level = _level(rng) if self.params.gain_jitter else 0
        gain = 1.0 + self.params.gain_jitter * level / 2.0
        lit = backdrop.lit[level]
        pixels, (x0, y0, x1, y1), _ = self._arm_outline(np.asarray(joints, dtype=np.float64), scene.arm, to_box=True)
        if x1 > x0 and y1 > y0:
            box = backdrop.plain[y0:y1, x0:x1].copy()
            _fill_arm(box, [pixels[part] for part in self._arm_template(scene.arm)[5]])
            box = cv2.multiply(box, self._vignette[y0:y1, x0:x1], scale=gain / 255)
        else:
            box, x0, y0 = lit[:0, :0], 0, 0
        if not backdrop.noise:
            return Exposure(lit, box, x0, y0, None, 0, 0)
        noise = backdrop.noise[_level(rng) + 4]
        dy, dx = _offsets(rng)
        return Exposure(lit, box, x0, y0, noise, dy, dx)

    def background_bounds(self, scene: Scene, backdrop: "Backdrop") -> tuple[np.ndarray, np.ndarray]:
        """(low, high), (H, W, 3) uint8, read-only: the least and the greatest value each pixel of a frame
        of ``scene`` with ``backdrop``'s noise can take outside the box the arm is drawn in
        (:attr:`Exposure.arm_box`): the bench lit at any gain level plus any value of the noise pool,
        saturated. Kept for the last few (bench, noise range) pairs: robots share them."""
        low, high = self._bench_range(scene)
        key = (id(low), backdrop.noise_range)
        found = self._bounds.get(key)
        if found is None or found[0] is not low:
            least, most = backdrop.noise_range
            bounds = (np.clip(low.astype(np.int16) + least, 0, 255).astype(np.uint8), np.clip(high.astype(np.int16) + most, 0, 255).astype(np.uint8))
            for image in bounds:
                image.flags.writeable = False
            found = (low, bounds)
            if len(self._bounds) >= 32:
                self._bounds.pop(next(iter(self._bounds)))
            self._bounds[key] = found
        return found[1]

    def _bench_range(self, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
        """The scene's lit bench, least and greatest over the gain levels, pixel by pixel (kept with the bench)."""
        plain, lit = self._lit_bench(scene)
        ranges = self._bench_ranges.get(id(lit))
        if ranges is None or ranges[0] is not lit:
            levels = np.stack(list(lit.values()))
            ranges = (lit, levels.min(axis=0), levels.max(axis=0))
            if len(self._bench_ranges) >= 8:
                self._bench_ranges.pop(next(iter(self._bench_ranges)))
            self._bench_ranges[id(lit)] = ranges
        return ranges[1], ranges[2]


@functools.lru_cache(maxsize=8)
def shared_camera(params: CameraParams) -> Camera:
    """One camera per set of parameters in a process, shared by the lab
    robots made with them: a camera's set-up (its pose, its vignette, the
    benches it has lit) costs milliseconds, and every trial starts a fresh
    robot. A camera holds nothing a robot changes."""
    return Camera(params)


@dataclass(frozen=True)
class Backdrop:
    """A scene's bench with obstacles and target, plain and lit at each gain
    level, and the sensor noise pool: per offset level, the signed noise (int8)
    added to a frame, saturating."""

    plain: np.ndarray
    lit: dict
    noise: list
    noise_range: tuple[int, int] = (0, 0)  # the least and the greatest value in the noise pool


_NO_NOISE = np.zeros((1, 1, 3), dtype=np.int8)


class Exposure:
    """One camera frame, decided (its lighting, its noise, the arm drawn and lit in its box) but rendered
    only in the parts asked for: the whole :meth:`frame`, a :meth:`window` around the arm, or single
    :meth:`pixels`. Each part is the frame's own, to the bit: every pixel is the bench lit at the frame's
    gain (the arm's box in place of it where the arm is drawn) plus the frame's cut of the noise pool,
    saturated; nothing it reads changes after it is made."""

    def __init__(self, lit: np.ndarray, box: np.ndarray, x0: int, y0: int, noise: np.ndarray | None, dy: int, dx: int):
        self._lit, self._box, self._x0, self._y0 = lit, box, x0, y0
        self._noise, self._dy, self._dx = noise, dy, dx

    @property
    def shape(self) -> tuple[int, int]:
        """The frame's (H, W)."""
        return self._lit.shape[0], self._lit.shape[1]

    @property
    def arm_box(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1): the box the arm is drawn in (empty when no part of it is in view); outside it
        the frame is the bench lit and noised (:meth:`Camera.background_bounds`)."""
        return self._x0, self._y0, self._x0 + self._box.shape[1], self._y0 + self._box.shape[0]

    def frame(self) -> np.ndarray:
        """The whole frame, (H, W, 3) uint8 BGR (rendered anew at each call)."""
        h, w = self.shape
        return self._render(0, 0, w, h)

    def window(self, margin: int) -> tuple[np.ndarray, tuple[int, int]]:
        """The frame's window around :attr:`arm_box`, ``margin`` px wider on every side within the frame
        (empty when the box is), and its corner (x, y) in the frame."""
        x0, y0, x1, y1 = self.arm_box
        if x1 <= x0 or y1 <= y0:
            return self._lit[:0, :0].copy(), (0, 0)
        h, w = self.shape
        wx0, wy0, wx1, wy1 = max(x0 - margin, 0), max(y0 - margin, 0), min(x1 + margin, w), min(y1 + margin, h)
        return self._render(wx0, wy0, wx1, wy1), (wx0, wy0)

    def pixels(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """(N, 3) uint8: the frame's pixels at (xs, ys) (integer frame coordinates, inside it)."""
        xs = np.ascontiguousarray(xs, dtype=np.int64)
        ys = np.ascontiguousarray(ys, dtype=np.int64)
        out = np.empty((len(xs), 3), dtype=np.uint8)
        noise = self._noise if self._noise is not None else _NO_NOISE
        _noisy_pixels(self._lit, self._box, self._x0, self._y0, noise, self._dy, self._dx, self._noise is not None, xs, ys, out)
        return out

    def _render(self, wx0: int, wy0: int, wx1: int, wy1: int) -> np.ndarray:
        x0, y0, x1, y1 = self.arm_box
        if self._noise is None:
            out = self._lit[wy0:wy1, wx0:wx1].copy()
            out[y0 - wy0 : y1 - wy0, x0 - wx0 : x1 - wx0] = self._box
            return out
        # the lit bench with the arm's box in it, and the noise, in one pass (what copying the bench,
        # pasting the box, then cv2.add and cv2.subtract of the noise's positive and negative parts gave)
        out = np.empty((wy1 - wy0, wx1 - wx0, 3), dtype=np.uint8)
        _noisy_frame(self._lit, self._box, x0, y0, self._noise, self._dy, self._dx, out, wx0, wy0)
        return out


def _level(rng: np.random.Generator) -> int:
    """A standard normal quantised to halves and clipped to +-2: an integer in [-4, 4].
    (Python's ``round`` of a float rounds half to even, as ``np.round`` does.)"""
    return max(-4, min(4, round(rng.normal() * 2.0)))


def _offsets(rng: np.random.Generator) -> tuple[int, int]:
    """Where a frame cuts the noise pool: ``rng.integers(0, _NOISE_MARGIN, size=2)``, the same draws to the bit (a
    test holds them so), from one raw 64-bit output at a tenth of the cost. numpy draws a bounded integer below 2**32
    from a 32-bit output each (the raw output's low half, then its high half), and for a range that is a power of two
    dividing 2**32, Lemire's method keeps that many top bits and never rejects."""
    raw = rng.bit_generator.random_raw()
    return (raw & 0xFFFFFFFF) >> (32 - _NOISE_BITS), raw >> (64 - _NOISE_BITS)


_SUPERSAMPLE = 4  # sub-pixels per pixel side for the bench's shapes


_CLIP = 10_000.0  # [px] how far outside the image a drawn polygon is cut (OpenCV's fixed-point coordinates are int32)


def _clip_to_box(polygon: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """The part of a closed polygon (N, 2) inside the box (Sutherland and Hodgman, one side of the box at a time;
    the polygon may be concave: the cut runs along the box's sides, outside the region kept). A polygon inside the
    box is returned as it is."""
    for axis, bound, below in ((0, x0, False), (0, x1, True), (1, y0, False), (1, y1, True)):
        if not len(polygon):
            break
        v = polygon[:, axis] - bound
        inside = v <= 0 if below else v >= 0
        if inside.all():
            continue
        following = np.roll(polygon, -1, axis=0)
        v_next = np.roll(v, -1)
        crosses = inside != np.roll(inside, -1)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(crosses, v / (v - v_next), 0.0)
        cut = polygon + t[:, None] * (following - polygon)
        # each vertex if kept, then where its edge to the next vertex crosses the side
        polygon = np.stack([polygon, cut], axis=1)[np.stack([inside, crosses], axis=1)]
    return polygon


def _fill_coverage(image: np.ndarray, polygon: np.ndarray, colour) -> None:
    """Fill a polygon [px] blending each pixel by the share of it the polygon
    covers (4 x 4 sub-pixels), so that the imaged shape has the polygon's own
    area. (OpenCV's anti-aliased fill also draws an anti-aliased outline,
    which makes every shape about half a pixel larger all round: the target's
    imaged radius came out 6% too large.) Pixel centres are at integer
    coordinates, as in OpenCV."""
    h, w = image.shape[:2]
    polygon = _clip_to_box(polygon, -_CLIP, -_CLIP, w + _CLIP, h + _CLIP)  # a point metres off the bench lies far out
    if len(polygon) < 3:
        return
    x0, y0 = (max(int(np.floor(v)) - 1, 0) for v in polygon.min(axis=0))
    x1, y1 = (min(int(np.ceil(v)) + 2, n) for v, n in zip(polygon.max(axis=0), (w, h)))
    if x1 <= x0 or y1 <= y0:
        return
    k = _SUPERSAMPLE
    fine = np.zeros(((y1 - y0) * k, (x1 - x0) * k), np.uint8)
    local = ((polygon - [x0, y0]) + 0.5) * k - 0.5  # the fine grid's pixel centres at integers too
    cv2.fillPoly(fine, [np.round(local * (1 << _SHIFT)).astype(np.int32)], 255, lineType=cv2.LINE_8, shift=_SHIFT)
    alpha = fine.reshape(y1 - y0, k, x1 - x0, k).mean(axis=(1, 3), dtype=np.float32)[..., None] / 255.0
    patch = image[y0:y1, x0:x1].astype(np.float32)
    image[y0:y1, x0:x1] = np.round(patch * (1.0 - alpha) + np.asarray(colour, np.float32) * alpha).astype(np.uint8)


@njit(cache=True)
def _noise_levels(field, offsets, levels):
    """The noise pool's levels in one pass: for each offset k, the field plus
    the offset rounded half to even and clipped to +-127, in ``levels[k]``
    (int8). What ``np.clip(np.round(field + offset), -127, 127)`` gave."""
    for k in range(offsets.shape[0]):
        offset = offsets[k]
        out = levels[k]
        for i in range(field.shape[0]):
            out[i] = np.int8(min(max(np.rint(field[i] + offset), -127.0), 127.0))


def _noisy_frame(lit: np.ndarray, box: np.ndarray, x0: int, y0: int, noise: np.ndarray, dy: int, dx: int, out: np.ndarray, wx: int = 0, wy: int = 0) -> None:
    """``out``: the window at (wx, wy) of the lit bench ``lit`` (H, W, 3) with ``box`` (the lit arm's box,
    inside the window) at (x0, y0), plus the noise pool's level ``noise`` cut at (dy, dx), saturating to
    [0, 255]. Adding a level's positive part and subtracting its negative part with saturation (cv2.add
    then cv2.subtract) is this one saturating sum, since one of the two parts is 0."""
    h, w = lit.shape[:2]
    bh, bw = box.shape[:2]
    oh, ow = out.shape[:2]
    if bh and bw and not (wx <= x0 and x0 + bw <= wx + ow and wy <= y0 and y0 + bh <= wy + oh):
        raise ValueError("the arm's box must lie inside the window")
    _noisy_rows(lit.reshape(h, 3 * w), box.reshape(bh, 3 * bw), 3 * x0, y0, noise.reshape(noise.shape[0], -1), dy, 3 * dx, out.reshape(oh, 3 * ow), 3 * wx, wy)


@njit(cache=True)
def _noisy_rows(lit, box, a, y0, noise, dy, dx, out, wa, wy):
    """:func:`_noisy_frame` on rows of interleaved channels: ``box`` covers columns a to a + its width, rows
    y0 on; ``out`` columns wa on, rows wy on. (In 16-bit lanes throughout, which the compiler vectorises:
    a Python int would widen them to 64.)"""
    oh, n = out.shape
    bh, bn = box.shape
    for r in range(oh):
        y = wy + r
        inside = y0 <= y < y0 + bh and bn > 0
        start = a - wa if inside else n
        end = start + bn if inside else n
        grain = noise[y + dy, dx + wa : dx + wa + n]
        source = lit[y, wa : wa + n]
        row = out[r]
        _saturating_sum(source[:start], grain[:start], row[:start])
        if inside:
            _saturating_sum(box[y - y0], grain[start:end], row[start:end])
        _saturating_sum(source[end:], grain[end:], row[end:])


@njit(cache=True, inline="always")
def _saturating_sum(source, grain, out):
    """out = source + grain (uint8 plus int8), clipped to [0, 255]."""
    zero, top = np.int16(0), np.int16(255)
    for i in range(out.shape[0]):
        v = np.int16(np.int16(source[i]) + np.int16(grain[i]))
        if v < zero:
            v = zero
        if v > top:
            v = top
        out[i] = np.uint8(v)


@njit(cache=True)
def _noisy_pixels(lit, box, x0, y0, noise, dy, dx, noisy, xs, ys, out):
    """:func:`_noisy_frame`'s pixels at (xs[i], ys[i]) into out[i]."""
    bh, bw = box.shape[0], box.shape[1]
    for i in range(xs.shape[0]):
        x, y = xs[i], ys[i]
        inside = x0 <= x < x0 + bw and y0 <= y < y0 + bh
        for c in range(3):
            v = np.int16(box[y - y0, x - x0, c]) if inside else np.int16(lit[y, x, c])
            if noisy:
                v = np.int16(v + np.int16(noise[y + dy, x + dx, c]))
            out[i, c] = np.uint8(min(max(v, np.int16(0)), np.int16(255)))


@njit(cache=True)
def _outline_kernel(joints, along, across, owner, circle, triangle, rotation, tvec, dist, matrix, width, height, to_box, pixels, out):
    """The arm's outlines' image points into ``pixels``, in fixed point into ``out``, and their box: the
    numpy the renderer used (the link, marker and tip outlines, then
    :meth:`Camera.project`) written out per point, each sum and product in
    the same order and no fused multiply-adds (numba compiles without
    fast-math), so every float is the same to the bit."""
    d = np.empty((3, 2))
    unit = np.empty((3, 2))
    normal = np.empty((3, 2))
    for k in range(3):
        d[k, 0] = joints[k + 1, 0] - joints[k, 0]
        d[k, 1] = joints[k + 1, 1] - joints[k, 1]
        length = max(np.hypot(d[k, 0], d[k, 1]), 1e-9)
        unit[k, 0] = d[k, 0] / length
        unit[k, 1] = d[k, 1] / length
        normal[k, 0] = -unit[k, 1]
        normal[k, 1] = unit[k, 0]
    n_links = along.shape[0]
    n_circle = circle.shape[0]
    k1, k2, p1, p2, k3 = dist[0], dist[1], dist[2], dist[3], dist[4]
    scale = float(1 << _SHIFT)
    low_x = low_y = np.iinfo(np.int32).max
    high_x = high_y = np.iinfo(np.int32).min
    for i in range(out.shape[0]):
        if i < n_links:
            o = owner[i]
            px = joints[o, 0] + along[i] * d[o, 0] + across[i] * normal[o, 0]
            py = joints[o, 1] + along[i] * d[o, 1] + across[i] * normal[o, 1]
        elif i < n_links + 3 * n_circle:
            k = (i - n_links) // n_circle
            j = (i - n_links) % n_circle
            px = joints[k, 0] + circle[j, 0]
            py = joints[k, 1] + circle[j, 1]
        else:
            j = i - n_links - 3 * n_circle
            px = joints[3, 0] + triangle[j, 0] * unit[2, 0] + triangle[j, 1] * normal[2, 0]
            py = joints[3, 1] + triangle[j, 0] * unit[2, 1] + triangle[j, 1] * normal[2, 1]
        x0 = px * rotation[0, 0] + py * rotation[0, 1] + tvec[0]
        x1 = px * rotation[1, 0] + py * rotation[1, 1] + tvec[1]
        x2 = px * rotation[2, 0] + py * rotation[2, 1] + tvec[2]
        a = x0 / x2
        b = x1 / x2
        r2 = a * a + b * b
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        ad = a * radial + 2 * p1 * a * b + p2 * (r2 + 2 * a * a)
        bd = b * radial + p1 * (r2 + 2 * b * b) + 2 * p2 * a * b
        pixels[i, 0] = matrix[0, 0] * ad + matrix[0, 2]
        pixels[i, 1] = matrix[1, 1] * bd + matrix[1, 2]
        u = np.int32(np.rint(pixels[i, 0] * scale))
        v = np.int32(np.rint(pixels[i, 1] * scale))
        out[i, 0] = u
        out[i, 1] = v
        low_x = min(low_x, u >> _SHIFT)
        low_y = min(low_y, v >> _SHIFT)
        high_x = max(high_x, u >> _SHIFT)
        high_y = max(high_y, v >> _SHIFT)
    bx0 = max(low_x - 2, 0)
    by0 = max(low_y - 2, 0)
    bx1 = min(high_x + 3, width)
    by1 = min(high_y + 3, height)
    if to_box and bx1 > bx0 and by1 > by0:
        for i in range(out.shape[0]):
            out[i, 0] -= np.int32(bx0 << _SHIFT)
            out[i, 1] -= np.int32(by0 << _SHIFT)
    return bx0, by0, bx1, by1


def _fill_arm(image: np.ndarray, polygons: list[np.ndarray]) -> None:
    for polygon in polygons[:3]:
        cv2.fillPoly(image, [polygon], LINK, lineType=cv2.LINE_AA, shift=_SHIFT)
    cv2.fillPoly(image, polygons[3:], MARKER, lineType=cv2.LINE_AA, shift=_SHIFT)


def view_outline(camera: Camera, samples: int = 50) -> np.ndarray:
    """Image points of the border of the region the camera must see."""
    x0, x1 = VIEW_X
    y0, y1 = VIEW_Y
    t = np.linspace(0, 1, samples)
    border = np.concatenate([
        np.stack([x0 + (x1 - x0) * t, np.full_like(t, y0)], 1),
        np.stack([np.full_like(t, x1), y0 + (y1 - y0) * t], 1),
        np.stack([x1 - (x1 - x0) * t, np.full_like(t, y1)], 1),
        np.stack([np.full_like(t, x0), y1 - (y1 - y0) * t], 1),
    ])
    return camera.project(border)
