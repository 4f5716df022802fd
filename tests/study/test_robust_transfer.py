"""Robust transfer (perturbed starts on the lab's robot), the planners against GP, and `evolve --robust`."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from handeye.lab.scene import load_scene
from handeye.program import parse
from handeye.robot import STEP_DEGREES
from handeye.simulator.execute import Simulator
from handeye.study.baselines import compare
from handeye.study.rig import Rig
from handeye.study.robust import perturbed_starts, trial_programs
from handeye.study.worlds import prepare


@pytest.mark.parametrize("name", ["problem1", "problem2", "problem3"])
def test_perturbed_starts_are_one_or_two_steps_per_joint_and_real(name):
    """Every start moves each joint by 1 or 2 steps; the real arm can stand there; the order is seeded."""
    scene = load_scene(name)
    starts = perturbed_starts(scene, seed=0)
    assert 10 <= len(starts) <= 64 and len(set(starts)) == len(starts)
    for pose in starts:
        offsets = [round((a - b) / STEP_DEGREES) for a, b in zip(pose, scene.initial)]
        assert all(abs(k) in (1, 2) for k in offsets), offsets
        Rig().robot(scene).reset(pose)  # raises if the arm would touch an obstacle
    assert perturbed_starts(scene, seed=0) == starts
    again = perturbed_starts(scene, seed=1)
    assert sorted(again) == sorted(starts) and again != starts


def test_trials_are_paired_and_counted():
    """Two programs meet the same starts; the rate is successes over trials; a program that cannot move never succeeds."""
    scene = load_scene("problem2")
    still = "(if-not see? hit? out?)"  # no motion terminal: the arm never moves
    out = trial_programs(scene, [(0, still), (1, still)], trials=6, seed=0)
    assert out["trials"] == 12 and out["successes"] == 0 and out["rate"] == 0.0
    assert [p["trials"] for p in out["per_program"]] == [6, 6]
    assert out["interval"][0] == 0.0 and 0 < out["interval"][1] < 0.3


def test_gp_never_beats_the_lattice_optimum(lab_table, monkeypatch):
    """No program reaches the target in fewer moves than breadth-first search finds: checked on evolved solutions."""
    from handeye.gp.evolve import GPConfig, evolve

    _, path = lab_table
    monkeypatch.setenv("HANDEYE_CACHE", str(path.parent.parent))
    prepared = prepare("problem2")
    simulator = Simulator(prepared.world)
    records = []
    for seed in range(40):
        if len(records) >= 2:
            break
        result = evolve(simulator, GPConfig.scaled(200), seed=seed)
        if result.best_solution is not None:
            from handeye.program import to_sexpr

            records.append({"run": seed, "best_solution": to_sexpr(result.best_solution), "seconds": 0.1})
    assert records
    out = compare(prepared, records, repeats=2, time_limit=2.0)
    assert out["bfs"]["found"] and out["bfs"]["valid"]
    assert out["gp"]["moves_min"] >= out["bfs"]["path_steps"]
    assert out["gp"]["over_optimum_median"] >= 1.0
    for method in ("rrtconnect", "prm"):
        assert out[method]["runs"] == 2 and out[method]["invalid"] == 0


def test_evolve_robust_cli(lab_table, tmp_path):
    _, path = lab_table
    env = {**os.environ, "HANDEYE_CACHE": str(path.parent.parent)}
    cli = lambda *a: subprocess.run([sys.executable, "-m", "handeye.cli", "evolve", "problem1", "--population", "40", "--generations", "3", *a], capture_output=True, text=True, env=env)
    done = cli("--robust", "--episodes", "4", "--json", "-o", str(tmp_path / "best.sexp"))
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["perturbation"]["episodes"] == 4 and data["perturbation"]["start_steps"] == [1, 2]
    bad = cli("--robust", "--slip", "1.5")
    assert bad.returncode == 2 and "slip" in bad.stderr and "Traceback" not in bad.stderr
