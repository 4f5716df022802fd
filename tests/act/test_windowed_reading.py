"""The robot controller reads a lab robot's frames only where they matter (its exposures: the window
around the arm, the few pixels outside it that could pass for a marker's); the runs are the same as
when it reads every whole frame (a robot behind a proxy that overrides capture, which has no exposures)."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.act import RobotController, run_on_robot
from handeye.gp.operators import random_program
from handeye.lab.robot import LabRobot
from handeye.lab.scene import BUILTIN, load_scene
from handeye.robot import RobotProxy
from handeye.semantics import Semantics
from handeye.vision import VisionError


class _WholeFrames(RobotProxy):
    """A proxy that takes every frame whole (it overrides capture, so it has no exposures)."""

    def capture(self):
        return self.robot.capture()


def _run(robot, program, **kwargs):
    poses = []
    try:
        run = run_on_robot(robot, program, on_pose=lambda pose, joints: poses.append((pose, None if joints is None else joints.tobytes())), **kwargs)
    except VisionError as exc:
        return str(exc)
    return (run.reached, run.dead, run.evaluations, run.moves, run.commands, run.contacts, run.final_distance, run.trajectory, run.pain, run.not_see, run.states, poses)


@pytest.mark.parametrize("name", BUILTIN)
def test_windowed_runs_equal_whole_frame_runs(name):
    """Random programs from the initial pose and from other starts, under two semantics and reach margins:
    the run on the lab robot (read through its exposures) equals the run on the same robot behind a proxy
    (every frame captured and read whole), on-pose readings included."""
    scene = load_scene(name)
    rng = np.random.default_rng(40 + BUILTIN.index(name))
    runs = 0
    for k in range(12):
        program = random_program(rng)
        kwargs = {"semantics": Semantics(termination="move") if k % 2 else Semantics(), "reach_margin": 1.5 * (k % 3 == 2)}
        lab, proxied = LabRobot(scene, seed=k), _WholeFrames(LabRobot(scene, seed=k))
        assert RobotController(LabRobot(scene, seed=k)).reader.candidates is not None
        assert RobotController(RobotProxy(LabRobot(scene, seed=k))).reader.candidates is not None  # a plain proxy forwards the exposures
        assert RobotController(_WholeFrames(LabRobot(scene, seed=k))).reader.candidates is None
        if k % 3 == 1:
            start = tuple(float(a + 5 * rng.integers(-2, 3)) for a in scene.initial)
            try:
                lab.reset(start)
                proxied.reset(start)
            except Exception:
                continue
        assert _run(lab, program, **kwargs) == _run(proxied, program, **kwargs)
        np.testing.assert_array_equal(lab.true_angles, proxied.robot.true_angles)
        runs += 1
    assert runs >= 8
