"""A reusable checker of the :class:`handeye.robot.Robot` contract.

``check_robot(robot)`` drives any Robot implementation through its four
members only (no ground truth), so it can be pointed at the simulated lab
today and at a real arm and webcam later. It raises AssertionError naming the
clause that failed, and leaves the robot at the pose it found it in.

The clauses (docs/lab.md "The Robot interface", handeye/robot.py):

* ``isinstance(robot, handeye.robot.Robot)``;
* ``joint_ranges`` is three ``(low, high)`` pairs, ``low < high``, spanning
  whole steps; ``commanded`` is three floats inside them, on the step lattice;
* ``capture()`` is an ``(H, W, 3)`` uint8 array, the same shape every frame;
* ``reset(pose)`` makes ``commanded == pose``; a pose outside the ranges
  raises :class:`handeye.robot.RobotError` and leaves ``commanded`` as it
  was; so does a step with a direction other than +1 or -1;
* ``step(joint, direction)`` returns a StepResult whose ``commanded`` is the
  robot's; a step that moved changes only that joint's commanded angle, by
  exactly ``direction * STEP_DEGREES``, with no contacts and not at a limit;
  a refused step leaves ``commanded`` unchanged and says why (``at_limit``,
  which is set exactly when the step would leave the joint's range, or named
  contacts);
* driving a joint in one direction is refused within the range's number of
  steps (nothing runs past its range);
* ``apply_motion``: ``s+ e+ w+`` decrease their joint's angle (clockwise),
  ``s- e- w-`` increase it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye.robot import LINK_NAMES, MOTIONS, STEP_DEGREES, Joint, Robot, RobotError, StepResult, apply_motion

_OPPOSITE = {"s+": "s-", "s-": "s+", "e+": "e-", "e-": "e+", "w+": "w-", "w-": "w+"}


@dataclass
class ContractReport:
    """What the checker saw, for tests that want more than a pass."""

    steps: int = 0
    moved: int = 0
    refused_at_limit: int = 0
    refused_by_contact: int = 0


def _pose(robot: Robot) -> tuple[float, float, float]:
    return tuple(float(a) for a in robot.commanded)  # type: ignore[return-value]


def _check_result(robot: Robot, before, joint: int, direction: int, result, report: ContractReport) -> None:
    """One step's result against the contract."""
    report.steps += 1
    after = _pose(robot)
    assert isinstance(result, StepResult), f"step() must return a StepResult, got {type(result).__name__}"
    assert tuple(result.commanded) == after, f"StepResult.commanded {result.commanded} is not robot.commanded {after}"
    low, high = robot.joint_ranges[joint]
    wanted = before[joint] + direction * STEP_DEGREES
    beyond = not (low - 1e-9 <= wanted <= high + 1e-9)
    assert result.at_limit == beyond, (
        f"{Joint(joint).name} {direction:+d} from {before}: at_limit is {result.at_limit}, "
        f"but the step {'would' if beyond else 'would not'} leave the range [{low:g}, {high:g}]"
    )
    for contact in result.contacts:
        assert contact.link in LINK_NAMES, f"contact names an unknown link {contact.link!r}"
        assert isinstance(contact.obstacle, int) and contact.obstacle >= 0, f"contact names a bad obstacle {contact.obstacle!r}"
    if result.moved:
        report.moved += 1
        expected = list(before)
        expected[joint] = wanted
        assert after == tuple(expected), (
            f"{Joint(joint).name} {direction:+d} from {before} moved to {after}, expected {tuple(expected)} "
            f"(one joint, exactly {STEP_DEGREES:g} degrees)"
        )
        assert not result.contacts and not result.at_limit, f"a step that moved reports {result}"
    else:
        assert after == before, f"a refused step changed commanded from {before} to {after}"
        assert result.at_limit or result.contacts, f"a refused step gives no reason: {result}"
        assert not (result.at_limit and result.contacts), f"a step refused at the limit reports contacts: {result}"
        if result.at_limit:
            report.refused_at_limit += 1
        else:
            report.refused_by_contact += 1


def _reset(robot: Robot, pose) -> None:
    robot.reset(pose)
    got = _pose(robot)
    assert got == tuple(float(a) for a in pose), f"reset({tuple(pose)}) left commanded at {got}"


def check_robot(robot: Robot) -> ContractReport:
    """Assert that ``robot`` honours the Robot contract; return what was seen."""
    report = ContractReport()

    # -- static members -----------------------------------------------------
    assert isinstance(robot, Robot), f"{type(robot).__name__} does not implement handeye.robot.Robot"
    ranges = tuple(tuple(float(v) for v in r) for r in robot.joint_ranges)
    assert len(ranges) == 3 and all(len(r) == 2 for r in ranges), f"joint_ranges must be 3 (low, high) pairs, got {ranges}"
    for j, (low, high) in enumerate(ranges):
        assert low < high, f"joint {j} range [{low}, {high}] is empty"
        span = (high - low) / STEP_DEGREES
        assert abs(span - round(span)) < 1e-9, f"joint {j} range [{low}, {high}] is not a whole number of steps"
    start = robot.commanded
    assert isinstance(start, tuple) and len(start) == 3, f"commanded must be a 3-tuple, got {start!r}"
    assert all(isinstance(a, float) for a in start), f"commanded must hold floats, got {start!r}"
    start = _pose(robot)
    for j, (angle, (low, high)) in enumerate(zip(start, ranges)):
        assert low <= angle <= high, f"commanded {start} is outside joint {j}'s range"
        offset = (angle - low) / STEP_DEGREES
        assert abs(offset - round(offset)) < 1e-9, f"commanded {start} is off the {STEP_DEGREES:g}-degree lattice"

    # -- capture --------------------------------------------------------------
    frame = robot.capture()
    assert isinstance(frame, np.ndarray), f"capture() must return an ndarray, got {type(frame).__name__}"
    assert frame.dtype == np.uint8, f"capture() dtype is {frame.dtype}, not uint8"
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 0 and frame.shape[1] > 0, f"capture() shape is {frame.shape}, not (H, W, 3)"
    again = robot.capture()
    assert again.shape == frame.shape and again.dtype == frame.dtype, "capture() changed its frame shape between frames"

    # -- reset to where it is -----------------------------------------------
    _reset(robot, start)

    # -- commands it cannot carry out are RobotErrors, and change nothing ----
    for j, (low, high) in enumerate(ranges):
        for outside in (low - STEP_DEGREES, high + STEP_DEGREES):
            pose = list(start)
            pose[j] = outside
            try:
                robot.reset(tuple(pose))
            except RobotError:
                pass
            else:
                raise AssertionError(f"reset({tuple(pose)}) outside joint {j}'s range did not raise RobotError")
            assert _pose(robot) == start, f"a refused reset({tuple(pose)}) moved commanded to {_pose(robot)}"
    for direction in (0, 2, -5):
        try:
            robot.step(Joint.SHOULDER, direction)
        except RobotError:
            pass
        else:
            raise AssertionError(f"step(SHOULDER, {direction}) did not raise RobotError")
        assert _pose(robot) == start, f"a malformed step(SHOULDER, {direction}) moved commanded to {_pose(robot)}"

    # -- one step of every joint in both directions, and back ---------------
    for joint in Joint:
        for direction in (+1, -1):
            _reset(robot, start)
            result = robot.step(joint, direction)
            _check_result(robot, start, joint, direction, result, report)
            if result.moved:
                moved_to = _pose(robot)
                _reset(robot, start)  # reset to a pose reached before
                _reset(robot, moved_to)  # and to one just stepped to

    # -- driving one way is refused within the range -------------------------
    for joint in Joint:
        low, high = ranges[joint]
        limit = int(round((high - low) / STEP_DEGREES)) + 1
        for direction in (+1, -1):
            _reset(robot, start)
            for _ in range(limit):
                before = _pose(robot)
                result = robot.step(joint, direction)
                _check_result(robot, before, joint, direction, result, report)
                if not result.moved:
                    break
            else:
                raise AssertionError(f"{joint.name} {direction:+d} from {start} was never refused in {limit} steps")

    # -- the paper's motion terminals ----------------------------------------
    for command, (joint, direction) in MOTIONS.items():
        seen = False
        for lead in (None, _OPPOSITE[command]):  # from the start, or after one step the other way
            _reset(robot, start)
            if lead is not None:
                lead_joint, lead_direction = MOTIONS[lead]
                before = _pose(robot)
                result = apply_motion(robot, lead)
                _check_result(robot, before, lead_joint, lead_direction, result, report)
                if not result.moved:
                    continue
            before = _pose(robot)
            result = apply_motion(robot, command)
            _check_result(robot, before, joint, direction, result, report)
            if result.moved:
                change = _pose(robot)[joint] - before[joint]
                sign = -1.0 if command.endswith("+") else 1.0
                assert change == sign * STEP_DEGREES, f"{command} changed {joint.name} by {change:+g}, expected {sign * STEP_DEGREES:+g}"
                seen = True
                break
        assert seen, f"{command} could not be observed moving from {start} or one step beside it"

    _reset(robot, start)
    return report
