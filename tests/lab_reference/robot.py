# Reference copy of src/handeye/lab/robot.py as of commit 12b42e5, before the speed work
# (issue 15). Do not edit: tests/lab/test_lab_fast_path.py holds the fast path
# bit-equal to it. Only the imports of the other reference modules differ.
"""LabRobot: the simulated arm and camera behind the :class:`handeye.robot.Robot` interface.

It is the only implementation of the interface that knows the world's
geometry. Its ``true_*`` members expose ground truth for grading (accuracy
tests, the transfer study); the system under test never calls them.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from lab_reference import world
from handeye.lab.arm import ServoParams, ServoState
from lab_reference.camera import Camera, CameraParams
from handeye.lab.scene import Scene
from handeye.robot import STEP_DEGREES, Joint, RobotError, StepResult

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
        self.camera = camera if isinstance(camera, Camera) else Camera(camera)
        sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        servo_seed, camera_seed = sequence.spawn(2)
        self._servo = ServoState(servo, np.random.default_rng(servo_seed))
        self._camera_rng = np.random.default_rng(camera_seed)
        self._obstacles = world.obstacle_geometries(scene.obstacle_arrays())
        self._half_width = scene.arm.link_width / 2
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
        return tuple(float(a) for a in self._commanded)  # type: ignore[return-value]

    def reset(self, pose) -> None:
        pose = np.asarray(pose, dtype=np.float64)
        if pose.shape != (3,):
            raise RobotError(f"a pose has 3 joint angles, got {pose.shape}")
        for j, (angle, (low, high)) in enumerate(zip(pose, self.joint_ranges)):
            if not low <= angle <= high:
                raise RobotError(f"joint {Joint(j).name.lower()} angle {angle:g} is outside its range [{low:g}, {high:g}]")
            steps = (angle - low) / STEP_DEGREES
            if abs(steps - round(steps)) > 1e-9:
                raise RobotError(f"joint {Joint(j).name.lower()} angle {angle:g} is not a whole number of {STEP_DEGREES:g}-degree steps from {low:g}")
        actual = self._servo.settle_all(pose)
        hits = world.contacts(self.scene.arm.joints(actual), self._obstacles, self._half_width)
        if hits:
            raise RobotError(f"pose ({', '.join(f'{a:g}' for a in pose)}) puts the {hits[0].link} into obstacle {hits[0].obstacle}")
        self._commanded = pose.copy()
        self._actual = actual

    def step(self, joint: Joint, direction: int) -> StepResult:
        if direction not in (-1, 1):
            raise RobotError(f"direction must be +1 or -1, got {direction!r}")
        joint = Joint(joint)
        self.moves += 1
        target = self._commanded.copy()
        target[joint] += direction * STEP_DEGREES
        low, high = self.joint_ranges[joint]
        if not low - 1e-9 <= target[joint] <= high + 1e-9:
            return StepResult(moved=False, commanded=self.commanded, at_limit=True)
        reached = self._servo.reached(target, joint, direction)
        if len(self._obstacles):
            start = self._actual[joint]
            count = max(1, int(np.ceil(abs(reached - start) / SUBSTEP_DEGREES)))
            path = np.repeat(self._actual[None, :], count, axis=0)
            path[:, joint] = start + (reached - start) * np.arange(1, count + 1) / count
            joints = self.scene.arm.joints(path)
            touching = world.colliding(joints, self._obstacles, self._half_width)
            if touching.any():
                first = int(np.argmax(touching))
                hits = world.contacts(joints[first], self._obstacles, self._half_width)
                return StepResult(moved=False, commanded=self.commanded, contacts=hits)
        self._servo.last_direction[joint] = direction
        self._commanded = target
        self._actual[joint] = reached
        return StepResult(moved=True, commanded=self.commanded)

    def capture(self) -> np.ndarray:
        return self.camera.render(self.scene, self.true_joints(), self._camera_rng, self._backdrop)

    # -- ground truth, for grading only -------------------------------------
    @property
    def true_angles(self) -> np.ndarray:
        return self._actual.copy()

    def true_joints(self) -> np.ndarray:
        """(4, 2) [mm] shoulder, elbow, wrist, fingertip where they really are."""
        points = np.zeros((4, 2))
        heading = 0.0
        for k, (angle, length) in enumerate(zip(self._actual, self.scene.arm.links)):
            heading += math.radians(angle)
            points[k + 1, 0] = points[k, 0] + length * math.cos(heading)
            points[k + 1, 1] = points[k, 1] + length * math.sin(heading)
        return points

    def true_pixels(self) -> np.ndarray:
        """(4, 2) [px] where the camera images the four points (without noise)."""
        return self.camera.project(self.true_joints())
