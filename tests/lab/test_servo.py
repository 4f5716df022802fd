"""The imperfect servos: bias, backlash by approach side, Gaussian settling noise; and the ideal arm.

Model (docs/lab.md, handeye/lab/arm.py): reached = commanded + bias - backlash/2 x
(+1 after an anticlockwise approach, -1 after a clockwise one) + N(0, noise).
Tolerances are 5 standard errors, so a correct lab fails them with
probability below 1e-6 per check; the seeds are fixed anyway.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from handeye.lab.arm import ServoParams, ServoState
from handeye.robot import MOTIONS, Joint, apply_motion
from lab_helpers import lab_settings

N = 2000
SIGMAS = 5.0


def test_default_servo_params_are_the_documented_ones():
    """The default servos are the documented ones (docs/lab.md): bias (0.4, -0.3, 0.5), backlash (0.6, 0.6, 0.8), noise (0.15, 0.15, 0.2) degrees."""
    p = ServoParams()
    assert p.bias == (0.4, -0.3, 0.5)
    assert p.backlash == (0.6, 0.6, 0.8)
    assert p.noise == (0.15, 0.15, 0.2)


def _errors_by_side(robot, joint: Joint, n: int) -> tuple[np.ndarray, np.ndarray]:
    """true - commanded of ``joint`` after n anticlockwise and n clockwise steps, alternating."""
    anticlockwise, clockwise = np.empty(n), np.empty(n)
    for i in range(n):
        assert robot.step(joint, +1).moved
        anticlockwise[i] = robot.true_angles[joint] - robot.commanded[joint]
        assert robot.step(joint, -1).moved
        clockwise[i] = robot.true_angles[joint] - robot.commanded[joint]
    return anticlockwise, clockwise


@pytest.mark.parametrize("joint", list(Joint), ids=lambda j: j.name.lower())
def test_servo_error_statistics(empty_scene, make_robot, joint):
    """After anticlockwise approaches the mean error is bias - backlash/2 (backlash lags), after clockwise bias + backlash/2, the spread is the noise sd."""
    p = ServoParams()
    robot = make_robot(empty_scene, seed=11)
    robot.reset((90.0, 0.0, 0.0))
    up, down = _errors_by_side(robot, joint, N)
    bias, half, sd = p.bias[joint], p.backlash[joint] / 2, p.noise[joint]
    mean_tol = SIGMAS * sd / np.sqrt(N)
    sd_tol = SIGMAS * sd / np.sqrt(2 * (N - 1))
    assert abs(up.mean() - (bias - half)) < mean_tol
    assert abs(down.mean() - (bias + half)) < mean_tol
    assert abs(up.std(ddof=1) - sd) < sd_tol
    assert abs(down.std(ddof=1) - sd) < sd_tol
    # The dead band separates the two sides by the full backlash.
    assert abs((down.mean() - up.mean()) - 2 * half) < SIGMAS * sd * np.sqrt(2 / N)
    # Fresh noise every step: consecutive errors are uncorrelated.
    r = np.corrcoef(up[:-1], up[1:])[0, 1]
    assert abs(r) < SIGMAS / np.sqrt(N)


def test_reset_approaches_every_joint_anticlockwise(empty_scene, make_robot):
    """A reset settles every joint as after an anticlockwise approach: mean error bias - backlash/2 per joint."""
    p = ServoParams()
    robot = make_robot(empty_scene, seed=12)
    errors = np.empty((N, 3))
    for i in range(N):
        robot.reset((90.0, 0.0, 0.0))
        errors[i] = robot.true_angles - np.array(robot.commanded)
    expected = np.array(p.bias) - np.array(p.backlash) / 2
    tol = SIGMAS * np.array(p.noise) / np.sqrt(N)
    assert np.all(np.abs(errors.mean(axis=0) - expected) < tol)


def test_servo_state_reached_is_the_model():
    """ServoState.reached without noise is exactly commanded + bias - backlash/2 x direction (backlash lags)."""
    state = ServoState(ServoParams(noise=(0.0, 0.0, 0.0)), np.random.default_rng(0))
    commanded = np.array([10.0, -20.0, 30.0])
    assert state.reached(commanded, 0, +1) == pytest.approx(10.0 + 0.4 - 0.3)
    assert state.reached(commanded, 1, -1) == pytest.approx(-20.0 - 0.3 + 0.3)
    assert state.reached(commanded, 2, +1) == pytest.approx(30.0 + 0.5 - 0.4)
    np.testing.assert_allclose(state.settle_all(commanded), [10.1, -20.6, 30.1])


def test_ideal_servo_params_are_zero():
    """ServoParams.ideal() has no bias, no backlash and no noise."""
    p = ServoParams.ideal()
    assert p.bias == p.backlash == p.noise == (0.0, 0.0, 0.0)


@lab_settings
@given(commands=st.lists(st.sampled_from(sorted(MOTIONS)), max_size=60), seed=st.integers(0, 2**32 - 1))
def test_ideal_servos_reach_commanded_exactly(empty_scene, make_robot, commands, seed):
    """With ServoParams.ideal() the true angles equal the commanded ones bit for bit, after reset and after every step."""
    robot = make_robot(empty_scene, seed=seed, servo=ServoParams.ideal())
    np.testing.assert_array_equal(robot.true_angles, robot.commanded)
    for command in commands:
        apply_motion(robot, command)
        np.testing.assert_array_equal(robot.true_angles, robot.commanded)
    robot.reset((35.0, -10.0, 115.0))
    np.testing.assert_array_equal(robot.true_angles, [35.0, -10.0, 115.0])
