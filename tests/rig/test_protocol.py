"""The SSC-32 protocol byte for byte, worked by hand: the bytes of a move, a poll, a stop, over pyserial's
``loop://`` and through the emulator on a pseudo-terminal, as the driver sends them to a real controller."""

from __future__ import annotations

import serial

from handeye.lab.scene import load_scene
from handeye.rig.config import parse_rig
from handeye.rig.robot import RigRobot
from handeye.rig.servo import SSC32, SerialLink
from handeye.robot import Joint, apply_motion


def test_encoding_worked_by_hand():
    """A one-servo move, a group move, the poll, the version query and the pulse-off release."""
    assert SSC32.move_bytes({0: 1550}, 84) == b"#0P1550T84\r"
    assert SSC32.move_bytes({2: 1238, 0: 1500, 1: 1275}, 334) == b"#0P1500#1P1275#2P1238T334\r"  # channel order, one T for the group
    assert SSC32.QUERY == b"Q\r"
    assert SSC32.VERSION == b"VER\r"
    assert SSC32.release_bytes((0, 1, 2)) == b"#0P0#1P0#2P0\r"


def test_bytes_on_the_wire_over_loop_url():
    """pyserial's loop:// echoes what is written: the move's bytes arrive as encoded, and an echoed 'Q' is not a reply."""
    link = SerialLink("loop://", 115200, 0.2)
    protocol = SSC32(link, 0.2)
    protocol.move({1: 1275}, 84)
    assert link.port.read(11) == b"#1P1275T84\r"
    protocol.release((0, 1, 2))
    assert link.port.read(13) == b"#0P0#1P0#2P0\r"
    link.close()


def test_pulses_worked_by_hand(emulate, tmp_path):
    """Start-up, one step and the stop, as the emulator on /dev/pts received them through pyserial.

    The emulator's calibration (its rig file): shoulder 600 us at 0 deg, 2400 at 180 (10 us/deg); elbow 750 at -150,
    1500 at 0, 2250 at 150 (5 us/deg); wrist 800 at -120, 1500 at 0, 2300 at 120 (5.833 us/deg below 0). The initial
    pose (90, -45, -45) is 600 + 900 = 1500, 1500 - 225 = 1275, 1500 - 262.5 = 1237.5 -> 1238 us (half up). The first
    move's T is start_tolerance / max_speed = 20 / 60 s = 333.3 -> 334 ms; a 5-degree step at 60 deg/s is 83.3 -> 84 ms.
    s- turns the shoulder anticlockwise to 95 deg: 1550 us.
    """
    emulator = emulate(load_scene("problem1"))
    rig = parse_rig(emulator.rig_toml(), str(tmp_path / "rig.toml"))
    assert str(rig.servo.port).startswith("/dev/pts/")
    robot = RigRobot(rig)
    assert robot.version == "SSC32-V2.50USB"
    assert emulator.received[:3] == [b"VER\r", b"#0P1500#1P1275#2P1238T334\r", b"Q\r"]
    assert emulator.replies[:2] == [b"SSC32-V2.50USB", b"."]
    before = len(emulator.received)
    result = apply_motion(robot, "s-")
    assert result.moved and robot.commanded == (95.0, -45.0, -45.0)
    assert emulator.received[before:] == [b"#0P1550T84\r", b"Q\r"]
    assert emulator.robot.commanded == (95.0, -45.0, -45.0)
    robot.close()
    assert emulator.wait(lambda e: e.received[-1] == b"#0P0#1P0#2P0\r") and emulator.released == {0, 1, 2}
    assert not emulator.warnings  # every move carried T, every pulse landed on the lattice


def test_every_move_is_speed_limited(emulate, tmp_path):
    """Over a reset and steps, every move carries T, and no joint is asked to turn faster than max_speed."""
    emulator = emulate(load_scene("problem1"))
    rig = parse_rig(emulator.rig_toml(extra="\n[safety]\nmax_speed = 40\n"), str(tmp_path / "rig.toml"))
    robot = RigRobot(rig)
    robot.reset((80.0, -30.0, -60.0))
    for joint, direction in ((Joint.ELBOW, 1), (Joint.WRIST, -1), (Joint.SHOULDER, 1)):
        robot.step(joint, direction)
    robot.reset((90.0, -45.0, -45.0))
    robot.close()
    moves = [m for m in emulator.moves if any(p for p in m.pulses.values())][1:]  # after the first (its T is the start-up's)
    assert len(moves) >= 5
    by_channel = {j.channel: j for j in rig.joints}
    lattice = lambda ch, pulse: 5.0 * round(by_channel[ch].angle(pulse) / 5.0)  # the commanded angle the pulse stands for
    previous = {0: 90.0, 1: -45.0, 2: -45.0}
    for move in moves:
        assert move.time_ms is not None
        for ch, pulse in move.pulses.items():
            angle = lattice(ch, pulse)
            assert abs(angle - previous[ch]) / (move.time_ms / 1000) <= 40.0, move
            previous[ch] = angle
