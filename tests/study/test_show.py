"""`handeye show PROGRAM SCENE [--robot] -o anim.gif`: an animation of one program, in the simulator or on the robot."""

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from handeye.program import parse
from handeye.simulator.execute import Simulator
from handeye.presentation.playback import FilmingRobot, kinematics_grid, robot_film, sim_film
from handeye.study.rig import Rig
from handeye.study.worlds import prepare
from handeye.lab.scene import load_scene

# reaches problem1's target in the simulator in 85 moves (the shortest of a seeded reproduce's solutions; checked below)
WALK = "(if-and (if-not (if-and out? e- s+ e+) hit? s+) w+ out? see?)"


def show(lab_table, *args):
    import os

    _, path = lab_table
    env = {**os.environ, "HANDEYE_CACHE": str(path.parent.parent)}
    return subprocess.run([sys.executable, "-m", "handeye.cli", "show", *map(str, args)], capture_output=True, text=True, env=env)


def test_sim_film_follows_the_simulators_trajectory(lab_table, monkeypatch):
    _, path = lab_table
    monkeypatch.setenv("HANDEYE_CACHE", str(path.parent.parent))
    prepared = prepare("problem1")
    joints = kinematics_grid(prepared)
    program = parse(WALK)
    outcome, film = sim_film(prepared.world, joints, program)
    assert outcome == Simulator(prepared.world).run(program)
    assert len(film.frames) == outcome.moves + 1
    for pose, frame in zip(outcome.trajectory, film.frames):
        np.testing.assert_allclose(frame[3], prepared.world.tip[prepared.world.index(pose)], atol=1e-4)


def test_filming_does_not_change_the_robots_run(lab_table):
    """The filming wrapper only watches: the run is the one an unwatched robot of the same seed makes, and its frames are the real arm's."""
    from handeye.act import run_on_robot

    scene = load_scene("problem1")
    program = parse(WALK)
    plain = run_on_robot(Rig().robot(scene, seed=3), program)
    robot = Rig().robot(scene, seed=3)
    filmed, film = robot_film(robot, program)
    assert filmed == plain
    assert len(film.frames) == len(film.contacts) >= plain.moves + 1
    np.testing.assert_allclose(film.frames[-1], robot.true_pixels())
    assert sum(film.contacts) == plain.contacts


def test_show_writes_a_gif_of_the_simulated_run(lab_table, tmp_path, monkeypatch):
    from handeye.semantics import variant

    target = tmp_path / "anim.gif"
    done = show(lab_table, WALK, "problem1-v1", "--semantics", "v0.1", "-o", target, "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["on"] == "simulator" and data["reached"] is True
    assert {"reached", "dead", "moves", "contacts", "evaluations"} <= set(data)  # the robot's keys too
    monkeypatch.setenv("HANDEYE_CACHE", str(lab_table[1].parent.parent))
    outcome = Simulator(prepare("problem1-v1").world, semantics=variant("v0.1")).run(parse(WALK))
    assert (data["dead"], data["contacts"], data["moves"], data["evaluations"]) == (outcome.dead, outcome.contacts, outcome.moves, outcome.evaluations)
    with Image.open(target) as gif:
        assert gif.n_frames == data["frames"] == data["moves"] + 1
        assert gif.size == (640, 480)  # the camera image, twice as large
        gif.seek(0)
        first = np.asarray(gif.convert("RGB")).copy()
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"))
    assert np.abs(first.astype(int) - last).sum() > 1000  # the arm moved


def test_show_on_the_robot_films_its_camera(lab_table, tmp_path):
    target = tmp_path / "robot.gif"
    done = show(lab_table, WALK, "problem1-v1", "--semantics", "v0.1", "--robot", "-o", target, "--json", "--seed", "1")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["on"] == "robot"
    assert {"reached", "dead", "moves", "contacts", "evaluations"} <= set(data)  # the simulator's keys too
    with Image.open(target) as gif:
        assert gif.n_frames == data["frames"] >= data["moves"] + 1


@pytest.mark.parametrize("args, message", [
    ([WALK, "problem1", "-o", "anim.png"], "must end in .gif"),
    (["(if-and see? s+)", "problem1", "-o", "a.gif"], "<PROGRAM>:1:"),
    ([WALK, "no-such-scene", "-o", "a.gif"], "no-such-scene"),
    ([WALK, "shot.png", "--robot", "-o", "a.gif"], "--robot needs a built-in scene or a TOML scene"),
])
def test_show_bad_input_exits_2_with_a_message(lab_table, tmp_path, args, message):
    done = show(lab_table, *args)
    assert done.returncode == 2
    assert message in done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "a.gif").exists()


def test_the_robots_reach_margin_stops_the_arm_inside_the_rim(lab_table):
    """With reach_margin the controller counts the target reached only when vision sees the fingertip that far
    inside its rim. The walk's last moves go along the target: on robot seed 3 its run ends 1.05 px inside the
    rim, deep enough for a 1 px margin (the same run); on seed 6 it enters 0.74 px inside, where the 1 px rule
    does not stop it and it gets no deeper (the same poses, not reached)."""
    from handeye.act import RobotController, run_on_robot
    from handeye.vision import observe

    from handeye.semantics import PREVIOUS

    scene = load_scene("problem1-v1")  # the walk was found on release 0.1's problem 1, under its readings
    program = parse(WALK)
    for seed, deep_enough in ((3, True), (6, False)):
        radius = observe(Rig().robot(scene, seed=seed).capture()).target_radius
        plain = run_on_robot(Rig().robot(scene, seed=seed), program, semantics=PREVIOUS)
        inside = run_on_robot(Rig().robot(scene, seed=seed), program, reach_margin=1.0, semantics=PREVIOUS)
        assert plain.reached and inside.reached == deep_enough
        assert inside.trajectory == plain.trajectory
        assert (plain.final_distance <= radius - 1.0) == deep_enough
    with pytest.raises(ValueError, match="reach_margin"):
        RobotController(Rig().robot(scene, seed=3), reach_margin=-1.0)


def test_long_runs_are_shown_every_kth_frame_within_the_limit():
    """An animation holds at most playback.MAX_FRAMES frames: a longer run every k-th frame from the first, and its
    last; a robot's camera frames are kept at most that many while it runs, with the index each was taken at (a
    program of 18,000 moves used to hold every frame and run out of memory)."""
    import numpy as np

    from handeye.presentation import playback

    assert playback.sampled(5, 10) == [0, 1, 2, 3, 4]
    assert playback.sampled(10, 10) == list(range(10))
    for count in (11, 1201, 18441, 100_000):
        for limit in (2, 3, 10, 1200):
            picks = playback.sampled(count, limit)
            steps = set(np.diff(picks[:-1])) if len(picks) > 2 else set()
            assert len(picks) <= limit and picks[0] == 0 and picks[-1] == count - 1 and picks == sorted(set(picks)) and len(steps) <= 1, (count, limit)
    for count in (1, 7, 9, 10, 11, 50, 1000, 5000):
        kept = playback._Kept(limit=10)
        for k in range(count):
            kept.append(np.full((2, 2), k))
        index, images = kept.frames()
        assert len(index) <= 10 and index[0] == 0 and index[-1] == count - 1 and index == sorted(set(index)), (count, index)
        assert all(int(image[0, 0]) == i for i, image in zip(index, images)) and kept.count == count
        if count <= 9:
            assert index == list(range(count))
