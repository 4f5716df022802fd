"""The whole chain on the paper's problems: the lab photographed, vision, the
learned table, the simulator made from them, GP, and the CLI over them."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from small_report_options import SMALL_OPTIONS

from handeye.gp.evolve import GPConfig, evolve
from handeye.lab.scene import load_scene
from handeye.simulator.execute import Simulator
from handeye.study.rig import Rig
from handeye.study.worlds import SceneSetupError, prepare


@pytest.mark.parametrize("name", ["problem1", "problem2", "problem3"])
def test_each_problem_is_solved_in_some_of_20_seeded_runs(lab_table, name):
    """The paper's GP (400 programs, 10 generations) solves each problem in at least one of 20 seeded runs."""
    _, path = lab_table
    world = prepare(name, table_path=path).world
    simulator = Simulator(world)
    solved = [evolve(simulator, GPConfig(), seed=seed).solved for seed in range(20)]
    assert any(solved), f"{name}: no solution in 20 runs"


def test_world_is_made_from_the_image(lab_table):
    """The simulator's target and initial pose come from the camera image and the table: the initial fingertip is where vision saw it."""
    table, path = lab_table
    prepared = prepare("problem1", table_path=path)
    world = prepared.world
    assert world.pose(world.initial) == load_scene("problem1").initial
    from handeye.vision import observe

    seen = observe(prepared.image)
    assert np.linalg.norm(world.tip[world.initial] - seen.fingertip) < 3.0
    assert not world.collide[world.initial] and not world.out[world.initial]
    assert world.reached.any()


def test_a_picture_is_a_scene(lab_table, tmp_path):
    """A PNG of the arm among obstacles is a scene: its initial pose is recovered from the table by the arm's image position."""
    _, path = lab_table
    scene = load_scene("problem3")
    picture = tmp_path / "scene.png"
    cv2.imwrite(str(picture), Rig().robot(scene, seed=4).capture())
    prepared = prepare(str(picture), table_path=path)
    assert prepared.world.pose(prepared.world.initial) == scene.initial
    assert prepared.match_residual < 2.0


def test_a_picture_without_a_target_is_refused(lab_table, tmp_path):
    """A picture vision cannot read gives a SceneSetupError naming the file."""
    _, path = lab_table
    picture = tmp_path / "blank.png"
    cv2.imwrite(str(picture), np.full((240, 320, 3), 190, np.uint8))
    with pytest.raises(SceneSetupError, match="blank.png"):
        prepare(str(picture), table_path=path)


def test_model_kinematics_world(lab_table):
    """--kinematics model builds the same kind of world from the fitted model: it differs from the table's where the camera distorts."""
    _, path = lab_table
    table_world = prepare("problem1", table_path=path).world
    model_world = prepare("problem1", table_path=path, kinematics="model").world
    both = table_world.known & ~table_world.out & ~model_world.out
    gap = np.linalg.norm(table_world.tip[both] - model_world.tip[both], axis=-1)
    assert np.median(gap) > 1.0


def cli(*args):
    return subprocess.run([sys.executable, "-m", "handeye.cli", *map(str, args)], capture_output=True, text=True)


def test_evolve_cli_json(lab_table, tmp_path):
    """`handeye evolve SCENE --json` prints the issue's keys, and the best program is saved."""
    _, path = lab_table
    saved = tmp_path / "best.sexp"
    done = cli("evolve", "problem2", "--table", path, "--seed", 1, "--population", 100, "--generations", 3, "--json", "-o", saved)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert {"solved", "solved_generation", "generations", "best_program", "trajectory"} <= set(data)
    assert [g["generation"] for g in data["generations"]] == [0, 1, 2]
    assert {"generation", "best_cost", "mean_cost_top", "best_size"} <= set(data["generations"][0])
    assert data["trajectory"][0] == list(load_scene("problem2").initial)
    assert saved.read_text().strip() == data["best_program"]


def test_run_cli_json_and_program_file(lab_table, tmp_path):
    """`handeye run PROGRAM SCENE --json`: inline and from a file, the issue's keys."""
    _, path = lab_table
    program = tmp_path / "p.sexp"
    program.write_text("(if-not see? s+ (if-and inc? hit? s- e+))\n")
    for source in ("(if-not see? s+ (if-and inc? hit? s- e+))", program):
        done = cli("run", source, "problem1", "--table", path, "--json")
        assert done.returncode == 0, done.stderr
        data = json.loads(done.stdout)
        assert {"reached", "dead", "evaluations", "final_distance", "trajectory"} <= set(data)


def test_run_cli_parse_error_says_where(lab_table):
    """A program that does not parse: exit 2, the position and the reason, no traceback."""
    _, path = lab_table
    done = cli("run", "(if-and s+ s-)", "problem1", "--table", path)
    assert done.returncode == 2
    assert "1:14" in done.stderr and "takes 4 arguments" in done.stderr
    assert "Traceback" not in done.stderr


def test_evolve_cli_bad_inputs(lab_table, tmp_path):
    """Bad kinematics, bad fitness, a corrupt table file: exit 2 with a message, no traceback."""
    _, path = lab_table
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not a table")
    for args, words in (
        (("--kinematics", "magic"), "kinematics"),
        (("--fitness", "nice"), "fitness"),
        (("--table", broken), "broken.npz"),
    ):
        more = () if "--table" in args else ("--table", path)
        done = cli("evolve", "problem1", *args, *more)
        assert done.returncode == 2, done.stderr
        assert words in done.stderr and "Traceback" not in done.stderr


def test_model_is_clearly_worse_than_the_table_where_the_camera_distorts(lab_table):
    """Over the real table, the fitted model's fingertip error is twice the table's on average, 3x at the 99th percentile,
    and 2.5x in the top-left ninth of the image, where the lens compresses most."""
    from handeye.kinematics.model import fit_model
    from handeye.lab.arm import ServoParams
    from handeye.lab.camera import Camera
    from handeye.grading.groundtruth import kinematics_error, lattice_truth

    table, _ = lab_table
    truth = lattice_truth(load_scene("problem1"), Camera(), ServoParams())
    table_error = kinematics_error(table.all_joints(), table.known, truth, 320, 240)
    model_error = kinematics_error(fit_model(table).all_joints(), table.known, truth, 320, 240)
    assert model_error["mean_px"] > 2 * table_error["mean_px"]
    assert model_error["p99_px"] > 3 * table_error["p99_px"]
    assert model_error["grid_mean_px"][0][0] > 2.5 * table_error["grid_mean_px"][0][0]


def test_reproduce_end_to_end_small(lab_table, small_report, tmp_path):
    """`handeye reproduce --runs-scale 0.5 --scale-runs 24` on the cached table writes report.html with Figs. 5-8 and the viewer embedded, results.json with Tables 1
    and 2 and the findings, and the results database; a second call on the same folder redoes no run."""
    import os
    import sqlite3

    _, table_path = lab_table
    env = {**os.environ, "HANDEYE_CACHE": str(table_path.parent.parent)}
    out, done = small_report
    assert done.returncode == 0, done.stderr
    # the session's table is in the cache: a line says so, and no empty "calibrating 0/?" bar stands for the sweep not made
    assert "look-up table loaded from cache" in done.stderr and "calibrating" not in done.stderr and "0/?" not in done.stderr, done.stderr
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 4 and "Table 1" in page and "Table 2" in page
    assert 'id="viewer-data"' in page and "http://" not in page.replace("http://www.w3.org/2000/svg", "") and "https://" not in page
    data = json.loads((out / "results.json").read_text())
    assert {"table1", "table2", "findings", "problems", "distortion"} <= set(data)
    assert [row["problem"] for row in data["table1"]] == ["problem1", "problem2", "problem3"]
    with sqlite3.connect(out / "results.sqlite") as db:
        runs = db.execute("SELECT count(*) FROM runs").fetchone()[0]
        per = dict(db.execute("SELECT name, count(*) FROM runs JOIN experiments ON id = experiment GROUP BY name").fetchall())
    # half the paper's 20, 20, 40 on the model and robust; the table's and random search's at scale (24, the first 10 or 20 the paper's)
    assert per == {f"problem{k}/{kind}": n for k, paper in ((1, 10), (2, 10), (3, 20)) for kind, n in (("table", 24), ("model", paper), ("robust", paper), ("random", 24))}
    assert runs == sum(per.values())
    assert [row["scale_runs"] for row in data["table1"]] == [24, 24, 24] and all("random_effort" in row for row in data["table1"])
    assert data["semantics_name"] == "default" and data["timings"] and all(v["verdict"] in ("holds", "does not hold", "inconclusive") for v in data["verdicts"])
    assert {"robust", "online", "planners"} <= set(data["beyond_tables"]) and len(data["beyond_tables"]["robust"]) == 9
    assert [r["style"] for r in data["beyond_tables"]["robust"][:3]] == ["paper", "control", "robust"] and len(data["beyond_tables"]["robust_gains"]) == 3
    assert "Beyond the paper" in page
    # again, the paper's part alone: no GP run is redone and Table 1 is the same (the whole command again on a
    # finished folder: tests/study/test_table2_resume.py), on a copy: the small report is shared by other tests
    import shutil

    copy = tmp_path / "again"
    shutil.copytree(out, copy)
    again = subprocess.run([sys.executable, "-m", "handeye.cli", "reproduce", "--out", str(copy), "--runs-scale", "0.5", "--scale-runs", "24", *SMALL_OPTIONS[SMALL_OPTIONS.index("--table2-trials"):][:2], "--paper-only"],
                           capture_output=True, text=True, env=env)
    assert again.returncode == 0, again.stderr
    assert json.loads((copy / "results.json").read_text())["table1"] == data["table1"]
    with sqlite3.connect(copy / "results.sqlite") as db:
        assert db.execute("SELECT count(*) FROM runs").fetchone()[0] == runs


def test_reproduce_refuses_a_folder_of_other_files(tmp_path):
    """A folder holding unrelated files is refused before any work, and its files are left alone."""
    (tmp_path / "thesis.tex").write_text("precious")
    done = cli("reproduce", "--out", tmp_path)
    assert done.returncode == 2 and "not a handeye report" in done.stderr and "Traceback" not in done.stderr
    assert (tmp_path / "thesis.tex").read_text() == "precious"
    blocker = tmp_path / "plain-file"
    blocker.write_text("x")
    done = cli("reproduce", "--out", blocker)
    assert done.returncode == 2 and "is a file" in done.stderr
