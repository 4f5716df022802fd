"""The bench's commands: `rig emulate` (a process serving a pseudo-terminal and a camera file) with `rig check` writing
its overlay from it; `rig jog` with its frames; `rig record` and `--rig replay:`, which refuses a command that differs
from the recording, naming the first difference, and a corrupted recording."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zipfile

import cv2
import numpy as np
import pytest

from handeye.lab.scene import load_scene
from handeye.rig.record import Recording
from lab_helpers import assert_no_traceback
from rig_helpers import BENCH


@pytest.mark.slow
def test_emulate_then_check_writes_the_overlay(tmp_path, run_cli):
    """`handeye rig emulate SCENE --rig-out rig.toml` runs until stopped; `handeye rig check rig.toml --overlay` reads the
    controller's version and a frame from it and draws what vision finds; SIGTERM stops the emulator."""
    rig = tmp_path / "rig.toml"
    process = subprocess.Popen([sys.executable, "-m", "handeye.cli", "rig", "emulate", "problem1", "--rig-out", str(rig)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while not rig.exists() and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.05)
        assert rig.exists(), process.communicate(timeout=5)
        overlay = tmp_path / "overlay.png"
        result = run_cli("rig", "check", rig, "--overlay", overlay)
        assert result.exit_code == 0, result.stderr
        assert "): SSC32-V2.50USB" in result.stdout and "a 320x240 frame (median of 3)" in result.stdout
        assert "obstacles" in result.stdout and "ready to start" in result.stdout and f"wrote {overlay}" in result.stdout
        picture = cv2.imread(str(overlay))
        assert picture.shape == (480, 640, 3)
        data = json.loads(run_cli("rig", "check", rig, "--json").stdout)
        assert data["version"] == "SSC32-V2.50USB" and data["start"]["ok"] and data["vision"]["obstacle_regions"] == 1
        from handeye.study.rig import Rig
        from handeye.vision import observe

        lab = observe(Rig().robot(load_scene("problem1"), seed=0).capture()).target_radius  # the lab's camera, read directly
        assert abs(data["vision"]["target"]["radius"] - lab) < 0.3  # through the video file's compression
        process.send_signal(signal.SIGTERM)
        stdout, _ = process.communicate(timeout=10)
    finally:
        process.kill()
    assert process.returncode == 0 and "emulating an SSC-32 on /dev/pts/" in stdout and "stopped: 2 commands, 0 moves" in stdout  # the two checks: VER each, nothing moved, stdout


def test_jog_one_step_with_frames(emulate, tmp_path, run_cli):
    """`rig jog rig.toml wrist -`: one step (w- turns the wrist anticlockwise), the frames before and after written, the servos released at the end."""
    emulator = emulate(load_scene("problem1"))
    rig = emulator.write_rig(tmp_path / "rig.toml")
    result = run_cli("rig", "jog", rig, "wrist", "-", "-o", tmp_path, "--json")
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["moved"] and data["commanded"] == [90.0, -45.0, -40.0] and 2.0 < data["fingertip_moved_px"] < 4.5
    before, after = cv2.imread(data["before"]), cv2.imread(data["after"])
    assert before.shape == after.shape == (240, 320, 3) and np.abs(before.astype(int) - after).max() > 100
    assert emulator.wait(lambda e: e.received[-1] == b"#0P0#1P0#2P0\r") and emulator.robot.commanded == (90.0, -45.0, -40.0)
    again = json.loads(run_cli("rig", "jog", rig, "shoulder", "+", "-o", tmp_path, "--json").stdout)  # a new session starts from the initial pose
    assert again["moved"] and again["commanded"] == [85.0, -45.0, -45.0] and not again["contacts"]
    bad = run_cli("rig", "jog", rig, "knee", "+")
    assert bad.exit_code == 2 and "joint must be one of shoulder, elbow, wrist" in bad.stderr
    sent = len(emulator.received)
    (tmp_path / "a-file").write_text("x")
    for args, words in ((("jog", rig, "shoulder", "+", "-o", tmp_path / "a-file"), "is a file, not a folder"), (("check", rig, "--overlay", tmp_path), "is a folder")):
        refused = run_cli("rig", *args)  # the output is refused before the port is opened: no command reaches the controller
        assert refused.exit_code == 2 and words in refused.stderr, refused.stderr
    assert len(emulator.received) == sent


@pytest.mark.slow
def test_record_and_replay(emulate, bench, rig_cache, tmp_path, monkeypatch, run_cli):
    """Record `show PROGRAM bench --robot` on the emulated rig; replay it with no rig at all (the emulator gone): the same run,
    frame for frame. A replay of another program is refused at the first command that differs, naming it."""
    cache, _, _ = rig_cache
    monkeypatch.setenv("HANDEYE_CACHE", str(cache))
    emulator = emulate(bench)
    rig = emulator.write_rig(tmp_path / "rig.toml", name="bench")
    program = "(if-not see? (if-and dec? hit? s+ e-) (if-or hit? inc? w- s+))"
    recording = tmp_path / "session.npz"
    result = run_cli("rig", "record", rig, "-o", recording, "--", "show", program, "bench", "--robot", "-o", tmp_path / "live.gif", "--json")
    assert result.exit_code == 0, result.stderr
    live = json.loads(result.stdout)  # the command's JSON alone on stdout; the recording's line on stderr
    assert f"to {recording}" in result.stderr
    good = recording.read_bytes()
    # a recording is never lost to a command that opened no session, and a bad -o is refused before any session
    for args in (["--", "nosuchcommand"], ["--", "show", program, "bench", "--robot", "-o", "/proc/x.gif"]):
        failed = run_cli("rig", "record", rig, "-o", recording, *args)
        assert failed.exit_code == 2 and recording.read_bytes() == good, failed.stderr
    for bad, words in ((tmp_path, "is a folder"), (tmp_path / "r.png", "must end in .npz"), ("/proc/x.npz", "cannot write in /proc")):
        refused = run_cli("rig", "record", rig, "-o", bad)
        assert refused.exit_code == 2 and words in refused.stderr and "Traceback" not in refused.stderr, refused.stderr
    assert not (tmp_path / "r.png").exists()
    emulator.stop()

    kept = Recording(recording)
    kinds = [e[1] for e in kept.events]
    assert kinds[:2] == ["tx", "rx"] and kept.events[0][2] == "VER\r" and kept.events[1][2] == "SSC32-V2.50USB"
    assert kinds.count("frame") == len(kept.frames) > 0 and all(b[0] >= a[0] for a, b in zip(kept.events, kept.events[1:]))  # timestamped in order
    assert "[scene]" in kept.meta["rig_file"] and kept.meta["rig_source"] == str(rig)

    replay = run_cli("show", program, "bench", "--robot", "--rig", f"replay:{recording}", "-o", tmp_path / "replay.gif", "--json")
    assert replay.exit_code == 0, replay.stderr
    again = json.loads(replay.stdout)
    assert {k: again[k] for k in ("reached", "moves", "contacts", "evaluations", "frames")} == {k: live[k] for k in ("reached", "moves", "contacts", "evaluations", "frames")}

    other = run_cli("show", "(if-not see? w+ s+)", "bench", "--robot", "--rig", f"replay:{recording}", "-o", tmp_path / "other.gif")
    assert other.exit_code == 1
    assert_no_traceback(other)
    assert f"error: replay of {recording}: command " in other.stderr and "differs from the recording: sent b'#" in other.stderr, other.stderr


def test_corrupted_replays_are_refused(emulate, tmp_path, run_cli):
    """A truncated recording, one with a byte flipped, one whose events name a frame it does not hold, and one of another format: exit 2 naming the file."""
    emulator = emulate(load_scene("problem1"))
    rig = emulator.write_rig(tmp_path / "rig.toml")
    recording = tmp_path / "check.npz"
    result = run_cli("rig", "record", rig, "-o", recording)
    assert result.exit_code == 0, result.stderr
    assert run_cli("rig", "check", f"replay:{recording}").exit_code == 0  # the recorded check replays
    data = recording.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    flipped = tmp_path / "flipped.npz"
    middle = bytearray(data)
    middle[len(data) // 2] ^= 0xFF
    flipped.write_bytes(bytes(middle))
    wrong_frame, wrong_format = tmp_path / "wrong-frame.npz", tmp_path / "wrong-format.npz"
    with np.load(recording) as npz:
        arrays = {k: npz[k] for k in npz.files}
    events = json.loads(bytes(arrays["events"]).decode())
    index = next(i for i, e in enumerate(events) if e[1] == "frame")
    events[index][2] = 999
    np.savez_compressed(wrong_frame, **{**arrays, "events": np.frombuffer(json.dumps(events).encode(), np.uint8)})
    meta = json.loads(bytes(arrays["meta"]).decode()) | {"format": 99}
    np.savez_compressed(wrong_format, **{**arrays, "meta": np.frombuffer(json.dumps(meta).encode(), np.uint8)})
    for path, words in ((truncated, "not a readable rig recording"), (flipped, "not a readable rig recording"),
                        (wrong_frame, f"events[{index}]: names frame 999, the recording has"), (wrong_format, "meta.format: recording format 99, this version reads 1"),
                        (tmp_path / "none.npz", "no such recording")):
        result = run_cli("rig", "check", f"replay:{path}")
        assert result.exit_code == 2 and f"error: {path}" in result.stderr and words in result.stderr, (path.name, result.stderr)
        assert_no_traceback(result)
