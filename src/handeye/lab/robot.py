"""LabRobot: the simulated arm and camera behind the :class:`handeye.robot.Robot` interface.

It is the only implementation of the interface that knows the world's
geometry. Its ``true_*`` members expose ground truth for grading (accuracy
tests, the transfer study); the system under test never calls them.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from handeye.lab import world
from handeye.lab.arm import ServoParams, ServoState
from handeye.lab.camera import Camera, CameraParams, Exposure, shared_camera
from handeye.lab.scene import Scene
from handeye.robot import STEP_DEGREES, Joint, RobotError, StepResult, lattice_pose

LAB_VERSION = 4  # bumped whenever the lab's physics or rendering change, so cached tables are rebuilt
SUBSTEP_DEGREES = 1.0  # [deg] contact is checked along the motion, not only at its end


def rig_description(scene: Scene, camera: CameraParams, servo: ServoParams) -> dict:
    """What identifies an arm and a camera, for the look-up table's cache key."""
    return {"lab_version": LAB_VERSION, "arm": asdict(scene.arm), "camera": asdict(camera), "servo": asdict(servo)}


class LabRobot:
    """A simulated 3-joint arm with imperfect servos, watched by a distorting camera."""

    def __init__(
        self,
        scene: Scene,
        camera: CameraParams | Camera = CameraParams(),
        servo: ServoParams = ServoParams(),
        seed: int | np.random.SeedSequence | None = 0,
    ):
        self.scene = scene
        self.camera = camera if isinstance(camera, Camera) else shared_camera(camera)
        sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        servo_seed, camera_seed = sequence.spawn(2)
        self._servo = ServoState(servo, np.random.default_rng(servo_seed))
        self._camera_rng = np.random.default_rng(camera_seed)
        self._obstacles = world.obstacle_geometries(scene.obstacle_arrays())
        self._edges, self._edge_offsets = world.obstacle_edges(scene.obstacle_arrays())
        self._links = np.asarray(scene.arm.links, dtype=np.float64)
        self._half_width = scene.arm.link_width / 2
        self._clear_limit = self._half_width + world.CLEAR_MARGIN
        self._backdrop = self.camera.backdrop(scene, self._camera_rng)
        self._commanded = np.zeros(3)
        self._actual = np.zeros(3)
        self.moves = 0  # step commands received, moved or not
        self.reset(scene.initial)

    # -- the Robot interface ------------------------------------------------
    @property
    def joint_ranges(self) -> tuple[tuple[float, float], ...]:
        return self.scene.arm.ranges

    @property
    def commanded(self) -> tuple[float, float, float]:
        return tuple(self._commanded.tolist())  # type: ignore[return-value]

    def reset(self, pose) -> None:
        pose = lattice_pose(pose, self.joint_ranges)
        actual = self._servo.settle_all(pose)
        hits = world.contacts(self.scene.arm.joints(actual), self._obstacles, self._half_width)
        if hits:
            raise RobotError(f"pose ({', '.join(f'{a:g}' for a in pose)}) puts the {hits[0].link} into obstacle {hits[0].obstacle}")
        self._commanded = pose.copy()
        self._actual = actual

    def step(self, joint: Joint, direction: int) -> StepResult:
        if direction not in (-1, 1):
            raise RobotError(f"direction must be +1 or -1, got {direction!r}")
        j = int(Joint(joint))
        self.moves += 1
        target = self._commanded.copy()
        target[j] += direction * STEP_DEGREES
        low, high = self.scene.arm.ranges[j]
        if not low - 1e-9 <= target[j] <= high + 1e-9:
            return StepResult(moved=False, commanded=self.commanded, at_limit=True)
        reached = self._servo.reached(target, j, direction)
        if len(self._obstacles):
            start = float(self._actual[j])
            count = max(1, math.ceil(abs(reached - start) / SUBSTEP_DEGREES))
            # most motions pass far from every obstacle: a compiled test vouches for those, and
            # shapely settles the rest exactly as before (tests/lab/test_lab_fast_path.py)
            if not world.clear_along(self._actual, j, start, reached - start, count, self._links, self._edges, self._edge_offsets, self._clear_limit):
                path = np.repeat(self._actual[None, :], count, axis=0)
                path[:, j] = start + (reached - start) * np.arange(1, count + 1) / count
                joints = self.scene.arm.joints(path)
                touching = world.colliding(joints, self._obstacles, self._half_width)
                if touching.any():
                    first = int(np.argmax(touching))
                    hits = world.contacts(joints[first], self._obstacles, self._half_width)
                    return StepResult(moved=False, commanded=self.commanded, contacts=hits)
        self._servo.last_direction[j] = direction
        self._commanded = target
        self._actual[j] = reached
        return StepResult(moved=True, commanded=tuple(target.tolist()))

    def capture(self) -> np.ndarray:
        return self.camera.render(self.scene, self.true_joints(), self._camera_rng, self._backdrop)

    _lab_capture = capture

    # -- optional, outside the Robot protocol: a frame rendered only where it is read ---------
    @property
    def exposes(self) -> bool:
        """Whether :meth:`exposure` stands for :meth:`capture`: unless capture is changed, by a subclass
        or a patch (a test's camera that blanks frames or watches them), in which case use capture."""
        return type(self).capture is LabRobot._lab_capture and "capture" not in vars(self)

    def exposure(self) -> Exposure:
        """The next camera frame as an :class:`handeye.lab.camera.Exposure`, which renders only the parts
        of it asked for (the whole frame, the window around the arm, single pixels): when :attr:`exposes`,
        it stands for :meth:`capture` (the same frame, and the same frames after it)."""
        return self.camera.expose(self.scene, self.true_joints(), self._camera_rng, self._backdrop)

    def background_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high), (H, W, 3) uint8: the least and greatest value each pixel of this robot's frames
        can take outside the box the arm is drawn in (the lit bench with its obstacles and target, and
        any of the sensor's noise)."""
        return self.camera.background_bounds(self.scene, self._backdrop)

    # -- ground truth, for grading only -------------------------------------
    @property
    def true_angles(self) -> np.ndarray:
        return self._actual.copy()

    def true_joints(self) -> np.ndarray:
        """(4, 2) [mm] shoulder, elbow, wrist, fingertip where they really are."""
        points = [0.0, 0.0]
        x = y = heading = 0.0
        for angle, length in zip(self._actual.tolist(), self.scene.arm.links):  # in Python floats: the same sums as in float64
            heading += math.radians(angle)
            x = x + length * math.cos(heading)
            y = y + length * math.sin(heading)
            points += (x, y)
        return np.array(points).reshape(4, 2)

    def true_pixels(self) -> np.ndarray:
        """(4, 2) [px] where the camera images the four points (without noise)."""
        return self.camera.project(self.true_joints())
