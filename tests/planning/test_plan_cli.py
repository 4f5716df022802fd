"""`handeye plan` end to end on problem1.

A real look-up table takes over a minute to sweep, so the command is given
(`--table`) a table written from the lab's ground truth instead: the camera's
projection of every lattice pose with the servos at their mean error, what a
perfect sweep would record. The world is still made from problem1's camera
image by the vision system, as for any table.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from handeye.cli import app
from handeye.kinematics.table import LookupTable
from handeye.lab.camera import Camera
from handeye.lab.scene import load_scene
from handeye.grading.groundtruth import lattice_truth
from handeye.study.rig import Rig

HANDEYE = Path(sys.executable).with_name("handeye")


@pytest.fixture(scope="module")
def truth_table(tmp_path_factory) -> Path:
    scene = load_scene("problem1")
    rig = Rig()
    truth = lattice_truth(scene, Camera(rig.camera), rig.servo)
    table = LookupTable(
        points=truth[..., 1:, :].astype(np.float32),
        readable=np.ones(truth.shape[:3], np.uint8),
        shoulder=truth[..., 0, :].reshape(-1, 2).mean(axis=0),
        ranges=tuple(tuple(float(v) for v in r) for r in scene.arm.ranges),
        step=5.0,
        repeats=1,
        rig={"ground truth": True},
    )
    return table.save(tmp_path_factory.mktemp("truth") / "truth-table.npz")


def run(*args):
    return CliRunner().invoke(app, list(args))


def test_bfs_json(truth_table):
    """`plan problem1 --method bfs --json`: found, and path_steps moves along a path of path_steps + 1 poses,
    starting at the scene's initial pose, each one 5-degree step of one joint."""
    result = run("plan", "problem1", "--method", "bfs", "--json", "--table", str(truth_table))
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert {"found", "path_steps", "path", "seconds"} <= set(data)
    assert data["found"] is True and data["valid"] is True
    assert isinstance(data["path_steps"], int) and data["path_steps"] == len(data["path"]) - 1
    assert data["path"][0] == list(load_scene("problem1").initial)
    steps = np.abs(np.diff(np.array(data["path"]), axis=0))
    assert (np.sort(steps, axis=1) == [0, 0, 5]).all()
    assert data["path_steps"] >= 20  # problem1 cannot be done straight: the arm folds under the block


def test_rrtconnect_json_and_human_output(truth_table):
    """The sampling planner through the command: the same keys, a float path_steps, a valid path;
    without --json a one-line summary."""
    result = run("plan", "problem1", "--method", "rrtconnect", "--json", "--table", str(truth_table), "--time-limit", "5", "--seed", "2")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["found"] is True and data["valid"] is True
    assert isinstance(data["path_steps"], float) and data["path"][0] == list(load_scene("problem1").initial)
    human = run("plan", "problem1", "--table", str(truth_table))
    assert human.exit_code == 0 and "problem1, bfs: a path of" in human.stdout


def test_unknown_method_is_bad_input():
    """An unknown method exits 2 with an error line naming the option, the value and the choices, no traceback (a click
    choice, checked before any scene is prepared, so no table is needed)."""
    completed = subprocess.run([str(HANDEYE), "plan", "problem1", "--method", "astar"], capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2
    assert "'--method'" in completed.stderr and "'astar'" in completed.stderr and "'bfs', 'rrtconnect', 'prm'" in completed.stderr
    assert "Traceback" not in completed.stderr + completed.stdout


def test_bad_seed_and_kinematics_are_bad_input(truth_table):
    """--seed 0 (OMPL's generator takes seeds from 1) and an unknown --kinematics exit 2 naming the value."""
    for args, value in ((("--method", "prm", "--seed", "0"), "--seed"), (("--kinematics", "nope"), "nope")):
        result = run("plan", "problem1", *args, "--table", str(truth_table))
        assert result.exit_code == 2, result.output
        assert value in result.output and "Traceback" not in result.output
        assert result.exception is None or isinstance(result.exception, SystemExit)


def test_no_path_exits_1(truth_table, monkeypatch):
    """A planner that finds no path: exit 1 (the work failed), with --json still the whole answer ("found": false) on
    stdout, and without it the one line saying so."""
    import handeye.planning.scenes as scenes
    from handeye.planning.result import Plan

    monkeypatch.setattr(scenes, "plan_scene", lambda method, prepared, **kw: Plan(method, False, (), None, 0.01, detail={"status": "Timeout"}))
    result = run("plan", "problem1", "--method", "rrtconnect", "--json", "--table", str(truth_table))
    assert result.exit_code == 1, result.output
    data = json.loads(result.stdout)
    assert data["found"] is False and data["path"] == [] and data["scene"] == "problem1"
    human = run("plan", "problem1", "--method", "rrtconnect", "--table", str(truth_table))
    assert human.exit_code == 1 and "problem1, rrtconnect: no path found in 0.01 s (Timeout)" in human.stdout
