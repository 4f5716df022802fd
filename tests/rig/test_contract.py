"""RigRobot passes the Robot contract the LabRobot passes, through pyserial and the emulator's pseudo-terminal
and camera file, contact judged by its own vision; and the driver never imports the lab."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from handeye.lab.robot import LabRobot
from handeye.lab.scene import BUILTIN, load_scene
from handeye.rig.config import parse_rig
from handeye.rig.robot import RigRobot
from robot_contract import check_robot


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN)
def test_rig_robot_honours_contract(emulate, tmp_path, name):
    """The contract in every problem, with the lab's imperfect servos and noisy camera behind the emulator; RigRobot sees
    the same refusals at the range and by contact as the LabRobot of the same seed does on its own (its steps within 2)."""
    scene = load_scene(name)
    emulator = emulate(scene, seed=3)
    robot = RigRobot(parse_rig(emulator.rig_toml(), str(tmp_path / "rig.toml")))
    start = robot.commanded
    report = check_robot(robot)
    lab = check_robot(LabRobot(scene, seed=3))
    assert report.moved > 0 and report.refused_at_limit == lab.refused_at_limit
    assert report.refused_by_contact == lab.refused_by_contact > 0
    assert abs(report.steps - lab.steps) <= 2
    assert robot.commanded == start
    robot.close()
    assert not emulator.warnings


def test_contact_names_a_link_and_an_obstacle(emulate, tmp_path):
    """problem1: the shoulder turned clockwise from (90, -45, -45) twice brings the finger into the block; the refusal
    names the finger and the block (region 0), and the servo is sent back to where it stood."""
    emulator = emulate(load_scene("problem1"))
    robot = RigRobot(parse_rig(emulator.rig_toml(), str(tmp_path / "rig.toml")))
    from handeye.robot import Joint

    assert robot.step(Joint.SHOULDER, -1).moved
    refused = robot.step(Joint.SHOULDER, -1)
    assert not refused.moved and not refused.at_limit
    assert [(c.link, c.obstacle) for c in refused.contacts] == [("finger", 0)]
    assert robot.commanded == (85.0, -45.0, -45.0) and emulator.robot.commanded == (85.0, -45.0, -45.0)
    assert emulator.received[-4:] == [b"#0P1400T84\r", b"Q\r", b"#0P1450T84\r", b"Q\r"]  # the step, and back
    robot.close()


def test_the_driver_never_imports_the_lab():
    """handeye.rig's driver modules import the Robot interface and vision, never handeye.lab (only the emulate command reaches the lab's emulator)."""
    folder = Path(__import__("handeye.rig", fromlist=["x"]).__file__).parent
    for path in sorted(folder.glob("*.py")):
        tree = ast.parse(path.read_text())
        names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module] + [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        lab = [n for n in names if n.startswith("handeye.lab")]
        assert lab == ([] if path.name != "cli.py" else ["handeye.lab.emulator"]), (path.name, lab)
