"""The Robot interface: the only way the system touches an arm and a camera.

Everything after this module (vision, kinematics, simulator, GP, study) drives
a robot by the paper's joint commands (section 5: "s+ drives the shoulder motor
clockwise 1 step (5 degrees)") and reads camera images, nothing else. The
simulated lab implements it in :class:`handeye.lab.robot.LabRobot`; a real arm
and webcam would implement the same four members.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol, runtime_checkable

import numpy as np

STEP_DEGREES = 5.0  # [deg] one motor step, section 5 of the paper


class Joint(IntEnum):
    SHOULDER = 0
    ELBOW = 1
    WRIST = 2


LINK_NAMES = ("upper_arm", "forearm", "finger")

#: The paper's six motion terminals: (joint, direction). Direction +1 turns the
#: joint anticlockwise (its angle grows), -1 clockwise; ``s+`` is clockwise.
MOTIONS: dict[str, tuple[Joint, int]] = {
    "s+": (Joint.SHOULDER, -1),
    "s-": (Joint.SHOULDER, +1),
    "e+": (Joint.ELBOW, -1),
    "e-": (Joint.ELBOW, +1),
    "w+": (Joint.WRIST, -1),
    "w-": (Joint.WRIST, +1),
}


class RobotError(RuntimeError):
    """A command the robot cannot carry out at all: a pose out of range or in
    contact for ``reset``, a malformed command. (A refused step is not an
    error: it is a :class:`StepResult` with ``moved`` False.)"""


def lattice_pose(pose, joint_ranges) -> np.ndarray:
    """``pose`` (three joint angles [deg]) as an array, if every angle lies in
    its joint's range and a whole number of steps from its low end; else
    :class:`RobotError` naming the joint (what ``reset`` accepts)."""
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (3,):
        raise RobotError(f"a pose has 3 joint angles, got {pose.shape}")
    for j, (angle, (low, high)) in enumerate(zip(pose, joint_ranges)):
        if not low <= angle <= high:
            raise RobotError(f"joint {Joint(j).name.lower()} angle {angle:g} is outside its range [{low:g}, {high:g}]")
        steps = (angle - low) / STEP_DEGREES
        if abs(steps - round(steps)) > 1e-9:
            raise RobotError(f"joint {Joint(j).name.lower()} angle {angle:g} is not a whole number of {STEP_DEGREES:g}-degree steps from {low:g}")
    return pose


@dataclass(frozen=True)
class Contact:
    """One link of the arm touching one obstacle."""

    link: str  # one of LINK_NAMES
    obstacle: int  # index of the obstacle in the scene


@dataclass(frozen=True)
class StepResult:
    """What the robot reports after one step command.

    ``moved`` is False when the step did not happen: it would have pushed a
    link into an obstacle (``contacts`` says which) or a joint beyond its range
    (``at_limit``).
    """

    moved: bool
    commanded: tuple[float, float, float]
    contacts: tuple[Contact, ...] = field(default=())
    at_limit: bool = False

    @property
    def blocked(self) -> bool:
        return bool(self.contacts)


@runtime_checkable
class Robot(Protocol):
    """A 3-joint planar arm with a camera looking at it.

    ``commanded`` is what the controller has commanded (multiples of the step
    in degrees), never what the servos actually reached: a real controller
    does not know that either.

    Optional, outside the protocol: a ``vision`` member
    (:class:`handeye.vision.VisionParams`) with the thresholds that read this
    robot's camera (a real rig's, tuned to its bench); without one, the lab's.
    """

    @property
    def joint_ranges(self) -> tuple[tuple[float, float], ...]: ...

    @property
    def commanded(self) -> tuple[float, float, float]: ...

    def reset(self, pose: tuple[float, float, float]) -> None:
        """Drive the arm to ``pose`` (degrees, multiples of the step)."""

    def step(self, joint: Joint, direction: int) -> StepResult:
        """Turn one joint one step: ``direction`` +1 anticlockwise, -1 clockwise."""

    def capture(self) -> np.ndarray:
        """A camera frame: (H, W, 3) uint8, BGR."""


class RobotProxy:
    """A Robot that forwards every member to another robot: a base for
    wrappers that watch or count what passes (override what you need)."""

    def __init__(self, robot: Robot):
        self.robot = robot

    @property
    def joint_ranges(self) -> tuple[tuple[float, float], ...]:
        return self.robot.joint_ranges

    @property
    def commanded(self) -> tuple[float, float, float]:
        return self.robot.commanded

    def reset(self, pose: tuple[float, float, float]) -> None:
        self.robot.reset(pose)

    def step(self, joint: Joint, direction: int) -> StepResult:
        return self.robot.step(joint, direction)

    def capture(self) -> np.ndarray:
        return self.robot.capture()

    @property
    def vision(self):
        """The wrapped robot's optional vision parameters (a real rig's, tuned to its bench), or None."""
        return getattr(self.robot, "vision", None)

    # optional, outside the protocol: the lab's frames rendered only where they are read (see handeye.lab.robot)
    @property
    def exposes(self) -> bool:
        """Whether :meth:`exposure` stands for :meth:`capture`: the wrapped robot's does, and this proxy
        leaves capture as it is (a proxy that changes or watches frames overrides capture)."""
        return type(self).capture is RobotProxy.capture and "capture" not in vars(self) and bool(getattr(self.robot, "exposes", False))

    def exposure(self):
        return self.robot.exposure()

    def background_bounds(self):
        return self.robot.background_bounds()


def apply_motion(robot: Robot, command: str) -> StepResult:
    """Send one of the paper's motion terminals (``s+``, ``e-``, ...) to a robot."""
    joint, direction = MOTIONS[command]
    return robot.step(joint, direction)
