"""Faults on the bench, each with its test: the serial port vanishing mid-run, a controller that does not answer,
a camera that gives black frames or no frame, a port that cannot be opened, an arm that stands far from where it
should start, Ctrl-C, SIGTERM and any other exception (the servos released every time), a corrupted replay."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from handeye.lab.emulator import Faults
from handeye.lab.scene import load_scene
from handeye.rig.config import parse_rig
from handeye.rig.errors import CameraError, RigError
from handeye.rig.robot import RigRobot
from handeye.robot import Joint
from lab_helpers import assert_no_traceback

RELEASE = b"#0P0#1P0#2P0\r"


def _rig(emulator, tmp_path, **kwargs):
    path = emulator.write_rig(tmp_path / "rig.toml", **kwargs)
    return path, parse_rig(path.read_text(), str(path))


@pytest.mark.slow
def test_port_vanishes_mid_run(emulate, bench, rig_cache, tmp_path, monkeypatch, run_cli):
    """`reproduce --rig` on the emulated bench, the cable pulled during the programs' runs on the robot: exit 1 with one line
    naming the port, the arm stopped (nothing more reaches it), and the GP runs written so far kept in results.sqlite."""
    cache, _, _ = rig_cache
    monkeypatch.setenv("HANDEYE_CACHE", str(cache))
    emulator = emulate(bench, faults=Faults(vanish_after=13))  # start-up takes 3 commands: VER, the first move, Q
    path, _ = _rig(emulator, tmp_path, name="bench")
    out = tmp_path / "report"
    result = run_cli("reproduce", "--rig", path, "--out", out, "--runs-scale", "0.1", "--scale-runs", "2", "--workers", "1", "--paper-only")
    assert result.exit_code == 1, (result.stdout, result.stderr)
    assert_no_traceback(result)
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].startswith(f"error: servo port {emulator.port} vanished mid-run"), result.stderr
    assert emulator.unplugged and len(emulator.received) == 14
    moves = len(emulator.moves)
    time.sleep(0.2)
    assert len(emulator.moves) == moves  # stopped: nothing more reaches the arm
    with sqlite3.connect(out / "results.sqlite") as db:
        runs = db.execute("SELECT name, count(*) FROM runs JOIN experiments ON id = experiment GROUP BY name ORDER BY name").fetchall()
    assert runs == [("bench/model", 2), ("bench/random", 2), ("bench/table", 2)]


def test_controller_does_not_answer(emulate, tmp_path, run_cli):
    """No reply to Q within timeout_ms: exit 1 saying which command went unanswered, and the servos released; no reply to VER: rig check fails the same way."""
    emulator = emulate(load_scene("problem1"), faults=Faults(silent={"Q"}))
    path, rig = _rig(emulator, tmp_path, timeout_ms=150)
    started = time.monotonic()
    with pytest.raises(RigError, match=rf"the servo controller on {emulator.port} did not answer Q \(is a move done\?\) within 150 ms"):
        RigRobot(rig)
    assert time.monotonic() - started < 2.0
    assert emulator.wait(lambda e: e.received[-1] == RELEASE)
    result = run_cli("rig", "jog", path, "elbow", "-")
    assert result.exit_code == 1 and "did not answer Q" in result.stderr and emulator.wait(lambda e: e.received[-1] == RELEASE)
    assert_no_traceback(result)
    emulator.faults.silent = {"VER"}
    result = run_cli("rig", "check", path)
    assert result.exit_code == 1 and f"the servo controller on {emulator.port} did not answer VER within 150 ms (is it powered, on this port, at this baud rate?)" in result.stderr
    assert_no_traceback(result)


def test_camera_gives_black_frames(emulate, tmp_path, run_cli):
    """Black frames at start: rig check and the robot refuse, naming the camera; black frames mid-run: the capture fails and the servos are released."""
    emulator = emulate(load_scene("problem1"), faults=Faults(black=True))
    path, rig = _rig(emulator, tmp_path)
    result = run_cli("rig", "check", path, "--overlay", tmp_path / "o.png")
    assert result.exit_code == 1 and f"camera '{emulator.camera_path}' gives black frames (brightest pixel 0 of 255)" in result.stderr, result.stderr
    assert_no_traceback(result)
    with pytest.raises(CameraError, match="gives black frames"):
        RigRobot(rig)
    emulator.faults.black = False
    emulator.film()
    robot = RigRobot(rig)
    emulator.faults.black = True
    with pytest.raises(CameraError, match="gives black frames"):
        robot.step(Joint.ELBOW, 1)
    assert emulator.wait(lambda e: e.received[-1] == RELEASE)
    with pytest.raises(RigError, match="the servos were released"):
        robot.step(Joint.ELBOW, 1)


def test_camera_gives_no_frame_and_port_cannot_be_opened(emulate, tmp_path, run_cli):
    """A camera that cannot be opened, one that opens but gives nothing, and a port that is not there: exit 1, saying what was tried."""
    emulator = emulate(load_scene("problem1"))
    text = emulator.rig_toml()
    cases = [
        (text.replace(f'device = "{emulator.camera_path}"', f'device = "{tmp_path / "nocam.avi"}"\nmode = "file"'), f"camera '{tmp_path / 'nocam.avi'}' cannot be opened (tried cv2.VideoCapture("),
        (text.replace(f'device = "{emulator.camera_path}"', "device = 57"), "camera 57 cannot be opened (tried cv2.VideoCapture(57) on the device)"),
        (text.replace(f'port = "{emulator.port}"', 'port = "/dev/ttyNOPE9"'), "servo port /dev/ttyNOPE9 cannot be opened at 115200 baud (pyserial serial_for_url): [Errno 2]"),
    ]
    empty = tmp_path / "empty.avi"
    empty.write_bytes(b"")
    cases.append((text.replace(f'device = "{emulator.camera_path}"', f'device = "{empty}"'), f"camera '{empty}' cannot be opened"))
    for k, (rig_text, words) in enumerate(cases):
        path = tmp_path / f"rig{k}.toml"
        path.write_text(rig_text)
        result = run_cli("rig", "check", path)
        assert result.exit_code == 1 and words in result.stderr, (k, result.stderr)
        assert_no_traceback(result)


def test_refuses_to_start_far_from_the_initial_pose(emulate, tmp_path):
    """The first frame shows the elbow far from the initial pose: refused before anything moves (the first move would run at
    full speed). A miswired elbow (its pulse_at 40 degrees off): refused after the first move, the servos released."""
    emulator = emulate(load_scene("problem1"), start_pose=(90.0, -90.0, -45.0))
    _, rig = _rig(emulator, tmp_path)
    with pytest.raises(RigError, match=r"refusing to start: the first frame shows the elbow at -9[01] deg where -45 is commanded \(tolerance 20\)"):
        RigRobot(rig)
    assert emulator.wait(lambda e: e.received == [b"VER\r", RELEASE])  # nothing moved
    emulator = emulate(load_scene("problem1"))
    wrong = emulator.rig_toml().replace("pulse_at = [[-150, 750], [0, 1500], [150, 2250]]", "pulse_at = [[-150, 550], [0, 1300], [150, 2050]]")
    with pytest.raises(RigError, match="after the move to the initial pose the camera sees the elbow at -8[4-6] deg where -45 is commanded"):
        RigRobot(parse_rig(wrong, str(tmp_path / "wrong.toml")))
    assert emulator.wait(lambda e: e.received[-1] == RELEASE) and emulator.robot.commanded == (90.0, -85.0, -45.0)  # 1300 - 45 x 5 = 1075 us, which the servo takes for -85


def test_ctrl_c_and_any_exception_release_the_servos(emulate, tmp_path):
    """Ctrl-C inside a step, or any error from below the driver: the servos are released before it propagates, and the robot refuses more."""
    for fault in (KeyboardInterrupt, OSError("the USB hub browned out")):
        emulator = emulate(load_scene("problem1"))
        _, rig = _rig(emulator, tmp_path)
        robot = RigRobot(rig)

        def broken(*args, **kwargs):
            raise fault

        robot.camera.capture = broken
        with pytest.raises(type(fault) if isinstance(fault, Exception) else KeyboardInterrupt):
            robot.step(Joint.WRIST, 1)
        assert emulator.wait(lambda e: e.received[-1] == RELEASE)
        with pytest.raises(RigError, match="the servos were released"):
            robot.reset((90.0, -45.0, -45.0))
        robot.close()


@pytest.mark.slow
def test_sigterm_mid_sweep_releases_the_servos(emulate, bench, tmp_path):
    """SIGTERM to `handeye calibrate --rig` in the middle of its sweep: the servos are released, it says so and exits 130."""
    emulator = emulate(bench.cleared(), time_scale=0.2)  # moves take a fifth of T: the sweep is slow enough to catch
    path, _ = _rig(emulator, tmp_path, name="bench")
    env = {**os.environ, "HANDEYE_CACHE": str(tmp_path / "cache")}
    process = subprocess.Popen([sys.executable, "-m", "handeye.cli", "calibrate", "--rig", str(path), "--repeats", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert emulator.wait(lambda e: len(e.moves) > 20, timeout=30), "the sweep did not start"
        process.send_signal(signal.SIGTERM)
        stdout, stderr = process.communicate(timeout=30)
    finally:
        process.kill()
    assert process.returncode == 130, (stdout, stderr)
    assert emulator.wait(lambda e: e.received[-1] == RELEASE)
    assert stderr.count("servos released: Terminated: SIGTERM") == 1 and "Traceback" not in stderr
    assert len(emulator.moves) < 200  # it stopped mid-sweep (216 poses)
