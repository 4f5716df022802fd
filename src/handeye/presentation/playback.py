"""Playing a program back: the arm's image positions frame by frame, in the
simulator (as the look-up table predicts them) and on the lab's robot (where
the camera really images the arm), for the report's viewer and for
``handeye show``.

A frame is the arm after one step that moved: (4, 2) image positions of the
shoulder, elbow, wrist and fingertip [px]. The robot's frames are ground truth
(the camera's projection of the real arm, without sensor noise), so that the
viewer shows where the real arm went, not where the program believed it was;
a step refused by contact is kept as a count on the frame it left the arm in.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field

import cv2
import numpy as np
from PIL import Image

from handeye.act import RobotRun, run_on_robot
from handeye.semantics import DEFAULT, Semantics
from handeye.files import write_atomic
from handeye.robot import Joint, Robot, RobotProxy, StepResult
from handeye.simulator.execute import Outcome, Simulator
from handeye.simulator.world import SimWorld

SIM_COLOUR = (208, 58, 176)  # BGR: purple, apart from the camera's orange arm
ROBOT_COLOUR = (60, 200, 60)  # BGR: green
TRAIL_COLOUR = (255, 255, 255)


#: The most frames an animation holds. A longer run is shown every k-th frame, its last kept too
#: (:func:`sampled`), and a robot's camera frames are kept at most this many while it runs (:class:`_Kept`), so that
#: a program of thousands of moves makes a GIF of bounded size and memory (a frame is about 1 MB while drawn).
MAX_FRAMES = 1200


def sampled(count: int, limit: int = MAX_FRAMES) -> list[int]:
    """The indices of the frames an animation of ``count`` frames shows: all of them up to ``limit``; else every
    k-th from the first (k the least that fits) and the last."""
    if count <= limit:
        return list(range(count))
    k = -(-(count - 1) // (limit - 1))
    return list(range(0, count - 1, k)) + [count - 1]


class _Kept:
    """Camera frames kept at most ``limit`` at a time while a run goes on: every frame while they fit, then every
    2nd, 4th, ... from the first (the stride doubling whenever they would not), with the index each was taken at;
    the last frame taken is always kept."""

    def __init__(self, limit: int = MAX_FRAMES):
        self.limit, self.stride, self.items, self.last, self.count = max(int(limit), 2), 1, [], None, 0

    def append(self, image: np.ndarray) -> None:
        index, self.count = self.count, self.count + 1
        self.last = (index, image)
        if index % self.stride:
            return
        self.items.append(self.last)
        if len(self.items) > self.limit - 1:  # room is kept for the last frame
            self.stride *= 2
            self.items = [item for item in self.items if item[0] % self.stride == 0]

    def frames(self) -> tuple[list[int], list[np.ndarray]]:
        """(indices, images) of the frames kept, in order."""
        items = self.items + ([self.last] if self.last is not None and self.items[-1][0] != self.last[0] else [])  # frame 0 is always kept
        return [i for i, _ in items], [image for _, image in items]


@dataclass
class Film:
    """The frames of one program's run."""

    frames: list[np.ndarray]  # each (4, 2) [px]
    contacts: list[int]  # steps refused by contact while the arm stood in that frame
    images: list[np.ndarray] = field(default_factory=list)  # camera frames (robot runs, when kept): at most MAX_FRAMES of them
    image_index: list[int] = field(default_factory=list)  # which of the camera's frames each of ``images`` is (0: the first taken)
    image_count: int = 0  # the camera frames the run took

    def to_json(self, digits: int = 1) -> dict:
        return {"frames": [np.round(f.reshape(-1), digits).tolist() for f in self.frames], "contacts": list(self.contacts)}


class FilmingRobot(RobotProxy):
    """A robot that remembers where the arm was after every step: the lab's true pixels
    (and, with ``keep_images``, the camera frames the controller took). A
    real rig has no ground truth: its film is where its vision saw the arm
    (``last_joints()``; the previous frame's where it could not read one)."""

    def __init__(self, robot: Robot, keep_images: bool = False):
        super().__init__(robot)
        self.keep_images = keep_images
        self._kept = _Kept()
        self.film = Film([], [])
        self.film.frames.append(self._where())
        self.film.contacts.append(0)

    def _where(self) -> np.ndarray:
        if hasattr(self.robot, "true_pixels"):
            return self.robot.true_pixels()
        seen = self.robot.last_joints()
        if seen is None:
            return self.film.frames[-1].copy() if self.film.frames else np.zeros((4, 2))
        return seen

    def reset(self, pose) -> None:
        self.robot.reset(pose)
        self.film.frames.append(self._where())
        self.film.contacts.append(0)

    def step(self, joint: Joint, direction: int) -> StepResult:
        result = self.robot.step(joint, direction)
        if result.moved:
            self.film.frames.append(self._where())
            self.film.contacts.append(0)
        elif result.contacts:
            self.film.contacts[-1] += 1
        return result

    def capture(self) -> np.ndarray:
        image = self.robot.capture()
        if self.keep_images:
            self._kept.append(image.copy())  # a copy: a camera's driver may reuse its buffer for the next frame
        return image

    def kept_images(self) -> None:
        """Put the camera frames kept so far (:class:`_Kept`) in the film."""
        self.film.image_index, self.film.images = self._kept.frames()
        self.film.image_count = self._kept.count


def kinematics_grid(prepared) -> np.ndarray:
    """(S, E, W, 4, 2): where a prepared scene's kinematics puts the arm at every lattice pose."""
    from handeye.planning.scenes import scene_inputs

    return scene_inputs(prepared)[0]


def sim_film(world: SimWorld, joints: np.ndarray, program: np.ndarray, semantics: Semantics = DEFAULT) -> tuple[Outcome, Film]:
    """A program's run in the simulator and its frames, the arm where the
    world's kinematics (``joints``: (S, E, W, 4, 2)) puts it."""
    outcome = Simulator(world, semantics=semantics).run(program, trace=True)
    frames = [np.asarray(joints[world.index(p)], dtype=np.float64) for p in outcome.trajectory]
    return outcome, Film(frames, [0] * len(frames))


def robot_film(robot: Robot, program: np.ndarray, keep_images: bool = False, reach_margin: float = 0.0, semantics: Semantics = DEFAULT) -> tuple[RobotRun, Film]:
    """A program's run on a lab robot and where the real arm went (``reach_margin``, ``semantics``: see :func:`handeye.act.run_on_robot`)."""
    filming = FilmingRobot(robot, keep_images)
    if keep_images:
        filming.capture()
    run = run_on_robot(filming, program, reach_margin=reach_margin, semantics=semantics)
    filming.kept_images()
    return run, filming.film


def draw_arm(image: np.ndarray, joints: np.ndarray, colour, trail: np.ndarray | None = None, contact: bool = False, scale: int = 1) -> np.ndarray:
    """The arm's links and joints drawn over a camera image (BGR), with the fingertip's trail so far."""
    out = image.copy()
    shift = 4
    k = float(scale * (1 << shift))
    if trail is not None and len(trail) > 1:
        points = np.round(trail * k).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [points], False, TRAIL_COLOUR, max(1, scale), cv2.LINE_AA, shift)
    pts = np.round(joints * k).astype(np.int32)
    for a, b in zip(pts[:-1], pts[1:]):
        cv2.line(out, tuple(a), tuple(b), colour, 3 * scale, cv2.LINE_AA, shift)
    for p in pts:
        cv2.circle(out, tuple(p), int(3 * k / 2), (30, 30, 30) if not contact else (0, 0, 255), -1, cv2.LINE_AA, shift)
    return out


def render_frames(background: np.ndarray, film: Film, colour, scale: int = 2, label: str = "") -> list[np.ndarray]:
    """The film drawn frame by frame over ``background`` (the scene's camera image), enlarged ``scale`` times."""
    big = cv2.resize(background, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    big = cv2.addWeighted(big, 0.7, np.full_like(big, 255), 0.3, 0)  # the arm of the still image fades behind the animated one
    tips = np.array([f[3] for f in film.frames]) if film.frames else np.zeros((0, 2))
    out = []
    for i in sampled(len(film.frames)):  # a long run every k-th frame (MAX_FRAMES at most), the trail whole
        joints = film.frames[i]
        frame = draw_arm(big, joints, colour, tips[: i + 1], film.contacts[i] > 0, scale)
        if label:
            cv2.putText(frame, f"{label}  {i}/{len(film.frames) - 1}", (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
        out.append(frame)
    return out


def write_gif(frames: list[np.ndarray], path, fps: float = 12.0, hold: int = 12) -> None:
    """An animated GIF (Pillow) of BGR frames; the last frame is held ``hold`` frames longer."""
    if not frames:
        raise ValueError("no frames to write")
    # octree keeps small saturated regions (the target) that a median-cut palette merges away
    pictures = [Image.fromarray(cv2.cvtColor(f, cv2.COLOR_BGR2RGB)).quantize(256, method=Image.Quantize.FASTOCTREE) for f in frames]
    durations = [int(round(1000 / fps))] * len(pictures)
    durations[-1] += hold * durations[-1]
    buffer = io.BytesIO()
    pictures[0].save(buffer, format="GIF", save_all=True, append_images=pictures[1:], duration=durations, loop=0, optimize=False)
    write_atomic(path, buffer.getvalue())
