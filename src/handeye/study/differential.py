"""Differential testing of the robot's controller against the simulator (issue 13).

The robot's interpreter (:mod:`handeye.act`, which knows the world only
through the :class:`handeye.robot.Robot` interface and its camera) and the
simulator (:mod:`handeye.simulator.execute`, a walk over a
:class:`~handeye.simulator.world.SimWorld`'s arrays) implement one semantics
(docs/semantics.md) twice. Two tools compare them:

- :func:`differential`: the same programs through both, on a
  :class:`WorldRobot`, a robot whose steps, refusals and camera frames come
  from a simulator world, so that any difference is a difference of the two
  interpreters and must not exist. The robot refuses a step exactly where the
  world does: at the joint ranges (``at_limit``), and by contact where the
  world's collide bit or blocked edge says. Into a pose out of view or unknown
  it moves, and its next frame reads as out of view (a joint within the view
  margin, or no arm at all), so that the controller steps back, as on the real
  robot. Its frames draw the arm where the table puts it, in a form that
  vision reads back exactly (see :func:`build_harness`): the controller's
  target, obstacles, fingertip, distances and ``see?`` are the world's to the
  bit.
- :func:`ideal_gap`: the same programs on the lab's ideal robot (perfect
  servos, noiseless camera) and in the simulator of the scene (the table's
  world and the fitted model's): how often the runs part, and where first.

The study layer may import the lab; vision, the simulator and the GP never do.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import cv2
import numpy as np

from handeye.act import run_on_robot
from handeye.program import ProgramError, is_valid, parse, to_sexpr
from handeye.robot import MOTIONS, STEP_DEGREES, Contact, Joint, RobotError, RobotProxy, StepResult, lattice_pose
from handeye.semantics import DEFAULT, Semantics
from handeye.simulator.execute import RunLimits, Simulator
from handeye.simulator.world import VIEW_MARGIN, SimWorld, _segment_clearance, build_world, clearance_map
from handeye.vision import VisionError, locate_joints, observe

MARKER_BGR = (255, 0, 0)  # uniform blueness: every marker pixel weighs the same in vision's centroid
LINK_BGR = (40, 130, 235)  # the lab's orange (vision's link threshold; the world's half width is read from it)
LINK_THICKNESS = 9  # [px] drawn in the first frame (the world's half width is read from them); later frames need only the markers
DISC_RADIUS2 = 5.0  # [half pixels^2 / 4]: a disc of radius sqrt(5) px around a half-pixel centre
CROSS_ARM = 5  # [px] the fingertip's plus sign: arms this long (4.5 around a half-pixel centre)
DISC_EXTENT, CROSS_EXTENT = 2.0, 5.0  # [px] Chebyshev reach of the shapes' pixels from their centre
SEPARATION = 3.5  # [px] markers' reaches plus this apart: no two blobs touch or share vision's centroid box (2 px margin)


class HarnessError(ValueError):
    """An input the differential harness cannot use (a program, scene, table or world); the message names it."""


# -- markers that vision reads back exactly ----------------------------------------------
def snap(joints: np.ndarray) -> np.ndarray:
    """Joint positions [px] on the half-pixel grid (NaN stays NaN)."""
    return np.round(np.asarray(joints, dtype=np.float64) * 2.0) / 2.0


def _shape(parity: tuple[int, int], fingertip: bool) -> np.ndarray:
    """(N, 2) offsets [half pixels] of a marker's pixels from a centre of the given parity (in
    half pixels) per axis: a disc, or for the fingertip a plus sign. Both are symmetric through the
    centre, so the centroid of their (uniform) pixels is the centre exactly."""
    out = []
    for dy in range(-12, 13):
        for dx in range(-12, 13):
            if dx % 2 != parity[0] or dy % 2 != parity[1]:
                continue
            x, y = dx / 2.0, dy / 2.0
            if fingertip:
                if (abs(x) <= 0.5 * parity[0] and abs(y) <= CROSS_ARM) or (abs(y) <= 0.5 * parity[1] and abs(x) <= CROSS_ARM):
                    out.append((dx, dy))
            elif x * x + y * y <= DISC_RADIUS2:
                out.append((dx, dy))
    return np.array(out, dtype=np.int64)


_SHAPES = {(px, py, tip): _shape((px, py), tip) for px in (0, 1) for py in (0, 1) for tip in (False, True)}


def marker_pixels(point, fingertip: bool) -> tuple[np.ndarray, np.ndarray]:
    """(xs, ys) integer pixels of the marker centred on a half-pixel point."""
    c2 = np.round(np.asarray(point, dtype=np.float64) * 2.0).astype(np.int64)
    offsets = _SHAPES[(int(c2[0] % 2), int(c2[1] % 2), fingertip)]
    pixels = (c2 + offsets) // 2
    return pixels[:, 0], pixels[:, 1]


def separated(joints: np.ndarray) -> np.ndarray:
    """(...,) bool: the four markers at ``joints`` (..., 4, 2) lie far enough apart for vision to read them
    one by one (no two blobs merge, none enters another's centroid box). NaN poses are False."""
    joints = np.asarray(joints, dtype=np.float64)
    ok = np.all(np.isfinite(joints), axis=(-1, -2))
    reach = np.array([DISC_EXTENT, DISC_EXTENT, DISC_EXTENT, CROSS_EXTENT])
    with np.errstate(invalid="ignore"):
        for i in range(4):
            for j in range(i + 1, 4):
                gap = np.max(np.abs(joints[..., i, :] - joints[..., j, :]), axis=-1)
                ok &= gap > reach[i] + reach[j] + SEPARATION
    return ok


def draw_frame(background: np.ndarray, joints: np.ndarray | None, links: bool = False) -> np.ndarray:
    """A camera frame: the background with the arm's markers at half-pixel ``joints`` (4, 2)
    (pixels outside the image are cut, as a camera cuts them); with ``links`` the links too.
    ``joints`` None: no arm in view."""
    frame = background.copy()
    if joints is None:
        return frame
    h, w = frame.shape[:2]
    if links:
        ends = [tuple(int(v) for v in np.floor(p + 0.5)) for p in joints]
        for a, b in zip(ends[:-1], ends[1:]):
            cv2.line(frame, a, b, LINK_BGR, LINK_THICKNESS, cv2.LINE_8)
    for k in range(4):
        xs, ys = marker_pixels(joints[k], fingertip=k == 3)
        inside = (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)
        frame[ys[inside], xs[inside]] = MARKER_BGR
    return frame


def _clean_background(background: np.ndarray) -> np.ndarray:
    """The background with no pixel vision could take for a marker or weigh in a marker's centroid:
    blue is cut to B - R <= 0 where it was higher (the obstacles' and target's rims blend toward blue
    by a few grey levels at most). A synthetic bench; both interpreters see the same one."""
    image = np.array(background, dtype=np.uint8, copy=True)
    b, r = image[:, :, 0].astype(np.int16), image[:, :, 2].astype(np.int16)
    bluish = b > r
    image[:, :, 0] = np.where(bluish, r, b).astype(np.uint8)
    return image


# -- the harness ----------------------------------------------------------------------------
@dataclass
class Harness:
    """A world and the frames that show it: what a :class:`WorldRobot` needs."""

    world: SimWorld  # built from ``first_frame`` as vision reads it, and the snapped joints
    joints: np.ndarray  # (S, E, W, 4, 2) the table's joints on the half-pixel grid
    background: np.ndarray  # the bench without the arm: later frames draw the markers on it
    first_frame: np.ndarray  # the frame at the initial pose (with the links): what both sides read the scene from
    unreadable: int  # poses the table knows whose markers would overlap (unknown to the harness's world)
    clearance: np.ndarray  # (H, W) the first frame's obstacle clearance [px], behind the world's contacts
    name: str = ""
    _verified: set = field(default_factory=set, repr=False)
    _markers: dict = field(default_factory=dict, repr=False)  # pose -> its markers' pixels (xs, ys)

    def summary(self) -> dict:
        w = self.world
        return {"name": self.name, "shape": list(w.shape), "known": int(w.known.sum()), "out": int(w.out.sum()), "collide": int(w.collide.sum()),
                "unreadable_dropped": self.unreadable, "target_center": list(w.target_center), "target_radius": w.target_radius, "half_width": w.half_width}


def build_harness(background: np.ndarray, joints: np.ndarray, known: np.ndarray, ranges, step: float, initial, *, name: str = "harness") -> Harness:
    """The harness of a bench image without the arm (``background``, (H, W, 3) uint8 BGR) and a table's
    (S, E, W, 4, 2) joint image positions ``joints`` (shoulder, elbow, wrist, fingertip) where ``known``.

    Vision's joint centres are intensity-weighted centroids of blue blobs; a blob of uniform blueness
    that is symmetric through a half-pixel point has that point as its centroid exactly. So the joints
    are snapped to the half-pixel grid, markers are drawn as such blobs (discs; a plus sign, whose fill
    of its enclosing circle is below vision's triangle threshold, for the fingertip), poses where two
    markers would overlap are dropped (unknown, as a table leaves poses vision cannot read), and the
    world is built (:func:`handeye.simulator.world.build_world`) from the harness's own first frame as
    vision reads it. Every frame a :class:`WorldRobot` draws in view is checked to read back exactly.
    """
    background = np.asarray(background)
    if background.ndim != 3 or background.shape[2] != 3 or background.dtype != np.uint8:
        raise HarnessError(f"{name}: the background must be an (H, W, 3) uint8 BGR image, got {background.shape} {background.dtype}")
    joints = np.asarray(joints, dtype=np.float64)
    known = np.asarray(known)
    if joints.ndim != 5 or joints.shape[3:] != (4, 2):
        raise HarnessError(f"{name}: the table's joints must be (S, E, W, 4, 2), got {joints.shape}")
    if known.shape != joints.shape[:3] or known.dtype != bool:
        raise HarnessError(f"{name}: the table's known poses must be a bool array of the joints' lattice {joints.shape[:3]}, got {known.shape} {known.dtype}")
    if not (isinstance(step, (int, float)) and step > 0):
        raise HarnessError(f"{name}: the lattice step must be a positive number of degrees, got {step!r}")
    ranges = tuple(tuple(float(v) for v in r) for r in ranges)
    lattice = tuple(int(round((high - low) / step)) + 1 for low, high in ranges) if len(ranges) == 3 else None
    if lattice != joints.shape[:3]:
        raise HarnessError(f"{name}: the joint ranges {ranges} at {step:g} degrees make a lattice of {lattice}, but the table is {joints.shape[:3]}")
    initial = tuple(int(i) for i in initial)
    if len(initial) != 3 or not all(0 <= i < n for i, n in zip(initial, joints.shape[:3])):
        raise HarnessError(f"{name}: the initial pose index {initial} is outside the lattice {joints.shape[:3]}")
    snapped = snap(joints)
    readable = known & separated(snapped)
    if not readable[initial]:
        raise HarnessError(f"{name}: the table does not know the initial pose {initial}, or its markers would overlap")
    background = _clean_background(background)
    first = draw_frame(background, snapped[initial], links=True)
    first.flags.writeable = False
    try:
        observation = observe(first)
    except VisionError as exc:
        raise HarnessError(f"{name}: vision cannot read the harness's first frame: {exc}") from None
    digest = hashlib.sha256(first.tobytes() + snapped.tobytes() + readable.tobytes()).hexdigest()[:20]
    world = build_world(first, observation, snapped, readable, initial, ranges, step, "harness", source_hash=digest)
    if world.out[initial] or world.collide[initial]:
        raise HarnessError(f"{name}: in the harness's world the initial pose {initial} is {'out of view' if world.out[initial] else 'on obstacle pixels'}")
    harness = Harness(world, snapped, background, first, int(known.sum() - readable.sum()), clearance_map(observation), name)
    _check_reads(harness, initial, observation.joints)
    return harness


def _check_reads(harness: Harness, index, seen: np.ndarray) -> None:
    """Vision read the frame at ``index`` back exactly (the fingertip, and the three discs as a set:
    which disc is called the elbow does not matter to the controller)."""
    want = harness.joints[index]
    if not (np.array_equal(seen[3], want[3]) and sorted(map(tuple, seen[:3].tolist())) == sorted(map(tuple, want[:3].tolist()))):
        raise AssertionError(f"{harness.name}: vision read the harness's frame at {index} as {seen.tolist()}, drawn at {want.tolist()}")


def table_harness(scene, table, camera=None, *, name: str | None = None) -> Harness:
    """The harness of a lab ``scene`` (a :class:`handeye.lab.scene.Scene`) and a :class:`LookupTable`
    (or any object with ``all_joints()``, ``known``, ``ranges``, ``step``): the bench rendered without
    the arm by the lab's camera, no lighting or noise."""
    from handeye.lab.camera import CameraParams, shared_camera

    name = name or getattr(scene, "name", "scene")
    camera = camera or shared_camera(CameraParams())
    background = camera.render_background(scene)
    joints = table.all_joints()
    if background.shape[:2] != camera.shape:
        raise HarnessError(f"{name}: the background is {background.shape[:2]}, not the camera's {camera.shape}")
    if tuple(tuple(float(v) for v in r) for r in table.ranges) != tuple(tuple(float(v) for v in r) for r in scene.arm.ranges):
        raise HarnessError(f"{name}: the table's joint ranges {tuple(table.ranges)} are not the scene's arm's {tuple(scene.arm.ranges)}")
    try:
        initial = table.index(scene.initial)
    except IndexError as exc:
        raise HarnessError(f"{name}: {exc}") from None
    return build_harness(background, joints, np.asarray(table.known), table.ranges, table.step, initial, name=name)


def scene_harness(scene: str, table=None, *, holes: float = 0.0, seed: int = 0) -> Harness:
    """The harness of a lab scene by name or TOML file (refused by name if unknown) and ``table`` (a
    :class:`LookupTable`, or a path to one), or without one the lab's ground truth (:func:`true_table`,
    ``holes`` of its poses unknown at random)."""
    from handeye.kinematics.table import LookupTable, TableError
    from handeye.lab.scene import load_scene

    try:
        lab_scene = load_scene(scene)
    except ValueError as exc:
        raise HarnessError(f"scene {scene!r}: {exc}") from None
    if table is None:
        table = true_table(lab_scene, holes=holes, seed=seed)
    elif not hasattr(table, "all_joints"):
        try:
            table = LookupTable.load(table)
        except (TableError, OSError) as exc:
            raise HarnessError(f"table {table}: {exc}") from None
    return table_harness(lab_scene, table, name=lab_scene.name)


@dataclass(frozen=True)
class TrueTable:
    """A table from the lab's ground truth: the camera's projection of the ideal arm at every lattice
    pose (no servo error, no vision error). Quick to make (no sweep), for tests."""

    joints: np.ndarray
    known: np.ndarray
    ranges: tuple
    step: float

    def all_joints(self) -> np.ndarray:
        return self.joints

    def index(self, pose) -> tuple[int, int, int]:
        idx = tuple(int(round((a - low) / self.step)) for a, (low, _) in zip(pose, self.ranges))
        if not all(0 <= i < n for i, n in zip(idx, self.known.shape)):
            raise IndexError(f"pose {tuple(pose)} is outside the ranges {self.ranges}")
        return idx  # type: ignore[return-value]


def true_table(scene, camera=None, holes: float = 0.0, seed: int = 0) -> TrueTable:
    """:class:`TrueTable` of a lab scene's arm; ``holes``: the share of poses left unknown at random
    (as a sweep leaves poses vision could not read), the initial pose always known."""
    from handeye.geometry import lattice_axes
    from handeye.lab.camera import CameraParams, shared_camera

    camera = camera or shared_camera(CameraParams())
    ranges = tuple(tuple(float(v) for v in r) for r in scene.arm.ranges)
    axes = lattice_axes(np.asarray(ranges), STEP_DEGREES)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    joints = camera.project(scene.arm.joints(grid))
    known = np.random.default_rng(seed).random(grid.shape[:3]) >= holes
    table = TrueTable(joints, known, ranges, STEP_DEGREES)
    known[table.index(scene.initial)] = True
    return table


class WorldRobot:
    """A :class:`handeye.robot.Robot` whose steps, refusals and frames come from a harness's world.

    ``step`` refuses at the joint ranges (``at_limit``) and by contact exactly where the world's
    collide bit (at the new pose) or blocked edge (half way) is set; any other step moves, into a pose
    out of view or unknown too, whose frame the controller then reads as out of view. ``capture`` draws
    the markers where the (snapped) table puts the joints, or no arm at an unknown pose."""

    def __init__(self, harness: Harness, check: bool = True):
        self.harness = harness
        self.world = harness.world
        self.check = check
        self._index = tuple(self.world.initial)
        self._angles = [[float(low + self.world.step * i) for i in range(n)] for (low, _), n in zip(self.world.ranges, self.world.shape)]
        self._buffer: np.ndarray | None = None  # the frame later captures draw into
        self._drawn = None  # the pixels the last markers cover
        self.steps = 0  # step commands received

    @property
    def joint_ranges(self) -> tuple[tuple[float, float], ...]:
        return self.world.ranges

    @property
    def commanded(self) -> tuple[float, float, float]:
        s, e, w = self._index
        a = self._angles
        return (a[0][s], a[1][e], a[2][w])

    @property
    def index(self) -> tuple[int, int, int]:
        return self._index

    def reset(self, pose) -> None:
        pose = lattice_pose(pose, self.joint_ranges)
        index = self.world.index(pose)
        if self.world.collide[index]:
            raise RobotError(f"pose ({', '.join(f'{a:g}' for a in pose)}) is on obstacle pixels in the harness's world")
        self._index = index

    def _contact(self, there, low, axis: int) -> tuple[Contact, ...]:
        """The links that touch, at the new pose or half way (for the report only; the controller counts the contact)."""
        world, joints, clearance = self.world, self.harness.joints, self.harness.clearance
        points = joints[there]
        if not world.collide[there]:
            other = list(low)
            other[axis] += 1
            points = 0.5 * (joints[tuple(low)] + joints[tuple(other)])
        names = ("upper_arm", "forearm", "finger")
        touching = tuple(Contact(names[k], -1) for k in range(3)
                         if _segment_clearance(clearance, points[k, 0], points[k, 1], points[k + 1, 0], points[k + 1, 1]) <= world.half_width)
        return touching or (Contact("upper_arm", -1),)

    def step(self, joint: Joint, direction: int) -> StepResult:
        if direction not in (-1, 1):
            raise RobotError(f"direction must be +1 or -1, got {direction!r}")
        axis = int(joint)
        if axis not in (0, 1, 2):
            raise RobotError(f"joint must be 0, 1 or 2, got {joint!r}")
        self.steps += 1
        there = list(self._index)
        there[axis] += direction
        there = tuple(there)
        if not 0 <= there[axis] < self.world.shape[axis]:
            return StepResult(moved=False, commanded=self.commanded, at_limit=True)
        low = self._index if direction > 0 else there  # the edge is kept at its lower end
        if self.world.collide[there] or self.world.blocked_edge[(axis,) + low]:
            return StepResult(moved=False, commanded=self.commanded, contacts=self._contact(there, low, axis))
        self._index = there
        return StepResult(moved=True, commanded=self.commanded)

    def capture(self) -> np.ndarray:
        """The frame at the current pose, read-only and valid until the next capture (as a camera
        driver's buffer): at the harness's initial pose its first frame (with the links, what the world
        was built from); elsewhere the bench with the four markers only, all that vision reads after the
        first frame (the controller takes the target and the obstacles from its first frame)."""
        index = self._index
        if index == self.world.initial:
            return self.harness.first_frame
        buffer = self._buffer
        if buffer is None:
            buffer = self._buffer = self.harness.background.copy()
        buffer.flags.writeable = True
        if self._drawn is not None:  # put back the bench where the last markers were
            ys, xs = self._drawn
            buffer[ys, xs] = self.harness.background[ys, xs]
            self._drawn = None
        known = self.world.known[index]
        if known:
            drawn = self.harness._markers.get(index)
            if drawn is None:  # the pixels of a pose's markers, computed once (a few hundred bytes)
                xs, ys = _markers(self.harness.joints[index], buffer.shape)
                drawn = self.harness._markers[index] = (xs.astype(np.int16), ys.astype(np.int16))
            xs, ys = drawn
            buffer[ys, xs] = MARKER_BGR
            self._drawn = (ys, xs)
        buffer.flags.writeable = False
        if known and self.check and not self.world.out[index] and index not in self.harness._verified:
            try:
                seen = locate_joints(buffer)
            except VisionError as exc:
                raise AssertionError(f"{self.harness.name}: vision cannot read the harness's frame at {index} (in view): {exc}") from None
            _check_reads(self.harness, index, seen)
            self.harness._verified.add(index)
        return buffer


def _markers(joints: np.ndarray, shape) -> tuple[np.ndarray, np.ndarray]:
    """(xs, ys) of the four markers' pixels inside an image of ``shape``."""
    parts = [marker_pixels(joints[k], fingertip=k == 3) for k in range(4)]
    xs = np.concatenate([p[0] for p in parts])
    ys = np.concatenate([p[1] for p in parts])
    inside = (xs >= 0) & (xs < shape[1]) & (ys >= 0) & (ys < shape[0])
    return xs[inside], ys[inside]


# -- the comparison ---------------------------------------------------------------------------
STATE_FIELDS = ("pose", "pain", "inc", "dec", "out")


def as_program(program, label: str = "program") -> np.ndarray:
    """A program as int8 codes, from codes or S-expression text; :class:`HarnessError` naming it otherwise."""
    if isinstance(program, str):
        try:
            return parse(program, label)
        except ProgramError as exc:
            raise HarnessError(f"{label}: does not parse: {exc}") from None
    codes = np.asarray(program)
    if codes.ndim != 1 or codes.size == 0 or not np.issubdtype(codes.dtype, np.integer) or not is_valid(codes.astype(np.int8)):
        raise HarnessError(f"{label}: not a program (a 1-D array of opcodes forming one whole tree), got {codes.dtype} {codes.shape}")
    return codes.astype(np.int8)


def _plain(value):
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def compare(harness: Harness, program, semantics: Semantics = DEFAULT, limits: RunLimits = RunLimits(), simulator: Simulator | None = None, label: str = "program") -> dict:
    """One program through :meth:`Simulator.run_states` on the harness's world and through
    :func:`handeye.act.run_on_robot` on a :class:`WorldRobot`: ``{"equal": bool, "divergence": None or
    {"evaluation", "field", "simulator", "robot"}}``, the first difference: per evaluation the state
    (pose, PAIN, inc?, dec?, out?), then the outcome (reached, dead, evaluations, moves, contacts, PAIN,
    final distance, not see?, trajectory; ``evaluation`` None)."""
    codes = as_program(program, label)
    simulator = simulator or Simulator(harness.world, limits, semantics)
    if simulator.world is not harness.world:
        raise HarnessError(f"{label}: the simulator runs another world than the harness's")
    world = harness.world
    outcome, rows = simulator.run_states(codes)
    run = run_on_robot(WorldRobot(harness), codes, limits, semantics=semantics)
    sim_states = [(world.pose(r[:3]), int(r[3]), bool(r[4]), bool(r[5]), bool(r[6])) for r in rows]
    for k in range(max(len(sim_states), len(run.states))):
        if k >= len(sim_states) or k >= len(run.states):
            a = sim_states[k] if k < len(sim_states) else None
            b = run.states[k] if k < len(run.states) else None
            return {"equal": False, "divergence": {"evaluation": k, "field": "state", "simulator": _plain(a), "robot": _plain(b)}}
        for name, a, b in zip(STATE_FIELDS, sim_states[k], run.states[k]):
            if a != b:
                return {"equal": False, "divergence": {"evaluation": k, "field": name, "simulator": _plain(a), "robot": _plain(b)}}
    pairs = (
        ("reached", outcome.reached, run.reached), ("dead", outcome.dead, run.dead), ("evaluations", outcome.evaluations, run.evaluations),
        ("moves", outcome.moves, run.moves), ("contacts", outcome.contacts, run.contacts), ("pain", outcome.pain, run.pain),
        ("final_distance", outcome.final_distance, run.final_distance), ("not_see", outcome.not_see, run.not_see),
        ("trajectory", list(outcome.trajectory), list(run.trajectory)),
    )
    for name, a, b in pairs:
        if a != b:
            if name == "trajectory":
                k = next((i for i, (p, q) in enumerate(zip(a, b)) if p != q), min(len(a), len(b)))
                return {"equal": False, "divergence": {"evaluation": None, "field": f"trajectory[{k}]", "simulator": _plain(a[k]) if k < len(a) else None, "robot": _plain(b[k]) if k < len(b) else None}}
            return {"equal": False, "divergence": {"evaluation": None, "field": name, "simulator": _plain(a), "robot": _plain(b)}}
    return {"equal": True, "divergence": None}


def differential(harness: Harness, programs, semantics: Semantics = DEFAULT, limits: RunLimits = RunLimits(), workers: int = 1) -> dict:
    """Every program (codes or S-expression text) through both interpreters on the harness's world
    (:func:`compare`): ``{"programs", "equal", "semantics", "world", "divergences": [{"index",
    "program", "divergence"}]}``, JSON-able. ``workers`` > 1: the programs in as many contiguous
    parts over spawned processes (each program's comparison is independent: the result is the same)."""
    if not isinstance(semantics, Semantics):
        raise HarnessError(f"semantics must be a Semantics, got {type(semantics).__name__}")
    if not (isinstance(workers, int) and workers >= 1):
        raise HarnessError(f"workers must be a whole number >= 1, got {workers!r}")
    programs = [as_program(p, f"program {k}") for k, p in enumerate(programs)]
    if workers > 1 and len(programs) > 1:
        from concurrent.futures import ProcessPoolExecutor
        from handeye.processes import spawn_context

        parts = [part for part in np.array_split(np.arange(len(programs)), workers) if len(part)]
        with ProcessPoolExecutor(len(parts), mp_context=spawn_context()) as pool:
            futures = [pool.submit(_divergences, harness, [programs[i] for i in part], semantics, limits, int(part[0])) for part in parts]
            divergences = [d for f in futures for d in f.result()]
    else:
        divergences = _divergences(harness, programs, semantics, limits, 0)
    return {"programs": len(programs), "equal": len(programs) - len(divergences), "semantics": semantics.label(), "world": harness.summary(), "divergences": divergences}


def _divergences(harness: Harness, programs: list, semantics: Semantics, limits: RunLimits, first: int) -> list[dict]:
    """The divergences of ``programs`` (numbered from ``first``) on the harness's world."""
    simulator = Simulator(harness.world, limits, semantics)
    divergences = []
    for k, codes in enumerate(programs, start=first):
        result = compare(harness, codes, semantics, limits, simulator, f"program {k}")
        if not result["equal"]:
            divergences.append({"index": k, "program": to_sexpr(codes), "divergence": result["divergence"]})
    return divergences


# -- the reality gap on the lab's ideal robot ---------------------------------------------------
_MOTION_NAMES = {(int(j), d): name for name, (j, d) in MOTIONS.items()}


class _StepLog(RobotProxy):
    """A robot that records the controller's motion commands: (pose before, motion, what became of it:
    ``move``, ``range``, ``contact`` or ``out``, the last when the controller read the next frame as
    out of view and stepped back; its step back is not a command and is not recorded)."""

    def __init__(self, robot):
        super().__init__(robot)
        height, width = robot.capture().shape[:2]
        self.size = (width, height)
        self.commands: list[list] = []
        self._pending = False
        self._skip = False

    def step(self, joint, direction):
        before = self.robot.commanded
        result = self.robot.step(joint, direction)
        if self._skip:
            self._skip = False
            return result
        kind = "range" if result.at_limit else "contact" if result.contacts else "move" if result.moved else "refused"
        self.commands.append([tuple(before), _MOTION_NAMES[(int(joint), int(direction))], kind])
        self._pending = result.moved
        return result

    def on_pose(self, pose, joints) -> None:
        if not self._pending:
            return  # the frame after a step back
        self._pending = False
        width, height = self.size
        if joints is None or (joints < VIEW_MARGIN).any() or (joints[:, 0] > width - 1 - VIEW_MARGIN).any() or (joints[:, 1] > height - 1 - VIEW_MARGIN).any():
            self.commands[-1][2] = "out"
            self._skip = True


_REFUSAL_KIND = {None: "move", "range": "range", "contact": "contact", "out": "out"}


def _parting(world: SimWorld, outcome, run, commands) -> dict | None:
    """Where the robot's run and the simulator's part (None if they do not): the first motion command,
    before the robot's path leaves the simulator's, that the two would treat differently (contact or
    out of view on one side only), else the last common pose (``sensing``: the same steps, but the
    program chose differently, from inc?/dec?/see? read differently, or ``reach``: the same path, but
    one side saw the target reached and the other not), else where one path stops short (``stop``)."""
    from handeye.planning.bfs import step_refusal

    sim, rob = list(outcome.trajectory), [tuple(p) for p in run.trajectory]
    if sim == rob and outcome.reached == run.reached:
        return None
    split = next((i for i, (a, b) in enumerate(zip(sim, rob)) if a != b), min(len(sim), len(rob)))
    moves = 0
    for k, (pose, motion, kind) in enumerate(commands):
        if moves >= split:
            break
        here = world.index(pose)
        joint, direction = MOTIONS[motion]
        there = list(here)
        there[int(joint)] += direction
        verdict = _REFUSAL_KIND[step_refusal(world, here, tuple(there))]
        if verdict != kind and "contact" in (verdict, kind):
            why = "contact on the robot only" if kind == "contact" else "contact in the simulator only"
        elif verdict != kind and "out" in (verdict, kind):
            why = "out of view on the robot only" if kind == "out" else "out of view in the simulator only"
        elif verdict != kind:
            why = f"{kind} on the robot, {verdict} in the simulator"
        else:
            if kind == "move":
                moves += 1
            continue
        return {"why": why, "pose": list(pose), "command": k, "motion": motion, "robot": kind, "simulator": verdict, "move": moves}
    if sim == rob:
        return {"why": "reach", "pose": list(sim[-1]), "command": None, "motion": None, "robot": "reached" if run.reached else "not reached",
                "simulator": "reached" if outcome.reached else "not reached", "move": len(sim) - 1}
    if split >= min(len(sim), len(rob)):
        longer = "robot" if len(rob) > len(sim) else "simulator"
        stopped_reached = outcome.reached if longer == "robot" else run.reached
        return {"why": "reach" if stopped_reached else "stop", "pose": list(sim[split - 1]), "command": None, "motion": None, "robot": len(rob) - 1, "simulator": len(sim) - 1, "move": split - 1,
                "note": f"the {'simulator' if longer == 'robot' else 'robot'} stopped here{' on the target' if stopped_reached else ''}, the {longer} went on"}
    return {"why": "sensing", "pose": list(sim[split - 1]), "command": None, "motion": None, "robot": list(rob[split]), "simulator": list(sim[split]), "move": split - 1}


def ideal_gap(scene: str, programs, *, kinematics=("table", "model"), semantics: Semantics = DEFAULT, limits: RunLimits = RunLimits(), rig=None, table_path=None,
              repeats: int = 3, workers: int = 2, log=lambda message: None) -> dict:
    """The reality gap that the look-up table (or the fitted model) and the pixel collision test leave,
    with the robot's own errors taken away.

    Each program runs once on the lab's *ideal* robot (``ServoParams.ideal()``: no bias, backlash or
    settling noise; ``CameraParams().noiseless()``: no sensor noise or lighting jitter; the lens
    distortion stays) through the controller (:func:`handeye.act.run_on_robot`), and in the simulator
    of the scene as the GP sees it (:func:`handeye.study.worlds.prepare`: the scene photographed by the
    lab's default camera, the cached table swept with the default servos, or the model fitted to it).
    The two *part* when the commanded trajectories (the poses after every step that moved) differ, or
    one side reaches the target and the other not. Since the interpreters agree by construction
    (:func:`differential`), a parting comes from the world model: a step the real arm takes and the
    pixel test refuses (or the reverse), a pose the table calls out of view that the camera reads in
    it (or the reverse), or a fingertip read differently (inc?/dec?/see?, or the target's rim).

    Returns, per kinematics: ``parted`` (count), ``share`` with its 95% Wilson interval, ``why``
    (counts by the first cause, see :func:`_parting`), ``parting_move`` (median and quartiles of the
    number of common moves before the runs part), ``reached`` (runs that reached, robot and simulator),
    and ``partings``: per parted program its index and the first pose where the runs part, the motion
    command there and what each side made of it (JSON-able)."""
    from handeye.lab.arm import ServoParams
    from handeye.lab.camera import CameraParams
    from handeye.study.rig import Rig
    from handeye.study.statistics import wilson_interval
    from handeye.study.worlds import prepare

    if isinstance(kinematics, str):
        kinematics = (kinematics,)
    rig = rig or Rig()
    ideal = Rig(camera=CameraParams().noiseless(), servo=ServoParams.ideal())
    try:
        lab_scene = rig.scene(scene)
    except ValueError as exc:
        raise HarnessError(f"scene {scene!r}: {exc}") from None
    codes = [as_program(p, f"program {k}") for k, p in enumerate(programs)]
    prepared = {k: prepare(scene, kinematics=k, rig=rig, table_path=table_path, repeats=repeats, workers=workers, log=log) for k in kinematics}
    simulators = {k: Simulator(p.world, limits, semantics) for k, p in prepared.items()}
    partings: dict[str, list] = {k: [] for k in kinematics}
    reached = {"robot": 0, **{k: 0 for k in kinematics}}
    for index, program in enumerate(codes):
        robot = _StepLog(ideal.robot(lab_scene, seed=0))
        run = run_on_robot(robot, program, limits, on_pose=robot.on_pose, semantics=semantics)
        reached["robot"] += run.reached
        for k, simulator in simulators.items():
            outcome = simulator.run(program)
            reached[k] += outcome.reached
            where = _parting(simulator.world, outcome, run, robot.commands)
            if where is not None:
                partings[k].append({"index": index, "program": to_sexpr(program), **where,
                                    "robot_reached": run.reached, "simulator_reached": outcome.reached})
    n = len(codes)
    out = {"scene": scene, "programs": n, "semantics": semantics.label(), "robot": "lab, ServoParams.ideal(), CameraParams().noiseless()", "kinematics": {}}
    for k in kinematics:
        parted = len(partings[k])
        low, high = wilson_interval(parted, n) if n else (0.0, 1.0)
        why: dict[str, int] = {}
        for p in partings[k]:
            why[p["why"]] = why.get(p["why"], 0) + 1
        at = [p["move"] for p in partings[k]]
        out["kinematics"][k] = {"parted": parted, "share": parted / n if n else 0.0, "interval": [low, high], "why": dict(sorted(why.items(), key=lambda kv: -kv[1])),
                                "parting_move": {"median": float(np.median(at)), "quartiles": [float(v) for v in np.percentile(at, [25, 75])]} if at else None,
                                "reached": {"robot": reached["robot"], "simulator": reached[k]}, "partings": partings[k]}
    return out


# -- a reproduce database's solutions ------------------------------------------------------------
def database_solutions(path) -> list[dict]:
    """Every solution stored in a results database (``results.sqlite`` of ``handeye reproduce``): each
    run's first and best solution (the same program once), with its experiment's name, scene,
    kinematics and semantics. A missing or foreign file is refused (:class:`HarnessError`) by name."""
    from pathlib import Path

    from handeye.study.database import DatabaseError, Results

    path = Path(path)
    if not path.is_file():
        raise HarnessError(f"{path}: no results database there")
    try:
        results = Results(path)
    except DatabaseError as exc:
        raise HarnessError(str(exc)) from None
    try:
        out = []
        for experiment in results.experiments():
            semantics = Semantics.from_json(experiment["semantics"])
            for run in results.runs(experiment["id"], generations=False):
                texts = [t for t in (run["first_solution"], run["best_solution"]) if t]
                for which, text in zip(("first", "best"), texts):
                    if which == "best" and text == texts[0]:
                        continue
                    out.append({"experiment": experiment["name"], "scene": experiment["scene"], "kinematics": experiment["kinematics"], "semantics": semantics,
                                "run": run["run"], "which": which, "program": text})
        return out
    finally:
        results.close()


def differential_database(path, table, scenes=None) -> dict:
    """:func:`differential` on every solution of a results database, each scene's harness built on
    ``table`` (a :class:`LookupTable` or its path), each program under its experiment's semantics:
    per scene and semantics the counts, and every divergence (with its experiment and run)."""
    solutions = database_solutions(path)
    by_scene: dict[str, list] = {}
    for solution in solutions:
        if scenes is None or solution["scene"] in scenes:
            by_scene.setdefault(solution["scene"], []).append(solution)
    out = {"database": str(path), "solutions": 0, "equal": 0, "scenes": {}, "divergences": []}
    for scene, items in sorted(by_scene.items()):
        harness = scene_harness(scene, table)
        groups: dict[Semantics, list] = {}
        for item in items:
            groups.setdefault(item["semantics"], []).append(item)
        row = out["scenes"][scene] = {"solutions": len(items), "equal": 0, "world": harness.summary()}
        for semantics, group in groups.items():
            result = differential(harness, [g["program"] for g in group], semantics)
            row["equal"] += result["equal"]
            for d in result["divergences"]:
                item = group[d["index"]]
                out["divergences"].append({"scene": scene, "experiment": item["experiment"], "run": item["run"], "which": item["which"], **d})
        out["solutions"] += row["solutions"]
        out["equal"] += row["equal"]
    return out


# -- a command line for the measurements (the lead wires it into handeye's CLI) ----------------------
def gap_summary(gap: dict) -> dict:
    """A gap without its per-program partings: the figures (per kinematics, with its first three partings), and how many programs."""
    return {"programs": gap["programs"], "robot": gap["robot"], "kinematics": {k: {kk: vv for kk, vv in row.items() if kk != "partings"} | {"first_partings": row["partings"][:3]}
                                                                            for k, row in gap["kinematics"].items()}}


def main(argv=None) -> int:
    """``python -m handeye.study.differential check|gap [--programs N] [--database PATH] [--problems ...] [--out FILE]``:
    ``check`` runs the differential (harness on the lab's ground truth, or on the cached table with
    ``--table``), ``gap`` the ideal robot's gap (table and model), on N random programs per problem
    (seeded) and, with ``--database``, on every solution stored there; JSON to ``--out`` or stdout."""
    import argparse
    import json
    import sys
    import time

    from handeye.gp.operators import initial_population

    parser = argparse.ArgumentParser(prog="python -m handeye.study.differential")
    parser.add_argument("what", choices=("check", "gap"))
    parser.add_argument("--programs", type=int, default=500)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--database", default=None)
    parser.add_argument("--problems", nargs="+", default=["problem1", "problem2", "problem3"])
    parser.add_argument("--table", action="store_true", help="check: on the cached look-up table (swept if missing) instead of the ground truth")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    try:
        solutions = database_solutions(args.database) if args.database else []
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    report: dict = {"what": args.what, "programs": args.programs, "seed": args.seed, "database": args.database, "problems": {}}
    for problem in args.problems:
        started = time.time()
        randoms = initial_population(np.random.default_rng([args.seed, args.problems.index(problem)]), args.programs, *DEFAULT.initial_sizes) if args.programs else []
        stored = [s for s in solutions if s["scene"] == problem]
        row: dict = {}
        if args.what == "check":
            table = None
            if args.table:
                from handeye.lab.scene import load_scene
                from handeye.study.rig import table_for

                table, _, _ = table_for(load_scene(problem))
            harness = scene_harness(problem, table)
            row["random"] = differential(harness, randoms)
            groups: dict = {}
            for s in stored:
                groups.setdefault(s["semantics"], []).append(s["program"])
            row["solutions"] = [differential(harness, programs, semantics) for semantics, programs in groups.items()]
        else:
            if randoms:
                row["random"] = gap_summary(ideal_gap(problem, randoms))
            if stored:
                groups = {}
                for s in stored:
                    groups.setdefault(s["semantics"], []).append(s["program"])
                row["solutions"] = {semantics.label(): {"programs": len(programs), **gap_summary(ideal_gap(problem, programs, semantics=semantics))} for semantics, programs in groups.items()}
        row["seconds"] = round(time.time() - started, 1)
        report["problems"][problem] = row
        print(f"{problem}: {row['seconds']} s", file=sys.stderr, flush=True)
    text = json.dumps(report, indent=1, default=str)
    if args.out:
        from pathlib import Path

        Path(args.out).write_text(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
