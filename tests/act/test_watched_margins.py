"""A run watching smaller reach margins (``run_on_robot(..., watch=, on_watch=)``): each watched margin's run,
read off the one run, equals a separate run under that margin from the same robot, field for field (reached,
dead, evaluations, moves, commands, contacts, final distance, trajectory, PAIN, not-see, states), the robot
standing where that separate run left it when ``on_watch`` is called; the run itself equals a run without
watching. The robust study's "paper" trial (margin 0) is read off its "control" trial (1 px) this way."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from handeye.act import RobotController, run_on_robot
from handeye.gp.operators import initial_population
from handeye.lab.scene import load_scene
from handeye.program import parse
from handeye.robot import STEP_DEGREES, RobotError
from handeye.semantics import DEFAULT, PREVIOUS, Semantics
from handeye.simulator.execute import RunLimits
from handeye.study.rig import Rig
from handeye.study.robust import perturbed_starts
from handeye.vision import VisionError

PROBLEMS = ("problem1", "problem2", "problem3")
# the default readings, the other termination reading, the other conditions reading, and release 0.1's (both flipped)
READINGS = (DEFAULT, Semantics(termination="move"), Semantics(conditions="short-circuit"), PREVIOUS)
SNAPSHOT = Path(__file__).resolve().parents[2] / "docs" / "results" / "reproduce.json"


def _robot(scene, seed, start):
    robot = Rig().robot(scene, seed=np.random.SeedSequence(list(seed)))
    if start is not None:
        robot.reset(start)
    return robot


def _compare(scene, program, seed, start, semantics, reach_margin=1.0, watch=(0.0,), limits=RunLimits(), check_main=True) -> list[str] | None:
    """The watching run against separate runs under each watched margin (and, with ``check_main``, under
    ``reach_margin`` without watching); asserts they are equal. What each watched run was: "early" (it stopped
    before the run), "zero" (it did no evaluation, the run did some), "same" (it is the run); None: no run (the
    start grazes an obstacle, or vision cannot read the first frame)."""
    try:
        robot = _robot(scene, seed, start)
    except RobotError:
        return None
    heard: list[tuple[float, object, np.ndarray, int]] = []
    try:
        run, watched = run_on_robot(robot, program, limits, reach_margin=reach_margin, semantics=semantics, watch=watch,
                                    on_watch=lambda m, r: heard.append((m, r, robot.true_angles, robot.moves)))
    except VisionError:
        with pytest.raises(VisionError):
            run_on_robot(_robot(scene, seed, start), program, limits, reach_margin=watch[0], semantics=semantics)
        return None
    assert list(watched) == [float(m) for m in watch]
    assert sorted(m for m, *_ in heard) == sorted(watched) and len(heard) == len(watch)  # each margin heard once
    kinds = []
    for margin, seen, angles, commands in heard:
        alone = _robot(scene, seed, start)
        separate = run_on_robot(alone, program, limits, reach_margin=margin, semantics=semantics)
        assert watched[margin] is seen
        assert seen == separate, (margin, seen, separate)
        assert np.array_equal(angles, alone.true_angles) and commands == alone.moves  # the robot where that run left it
        kinds.append("same" if seen == run else "zero" if seen.evaluations == 0 else "early")
    if check_main:
        alone = _robot(scene, seed, start)
        assert run_on_robot(alone, program, limits, reach_margin=reach_margin, semantics=semantics) == run
        assert np.array_equal(robot.true_angles, alone.true_angles)
    return kinds


def near_starts(scene, count: int, rng: np.random.Generator, within: float = 1.6) -> list[tuple[float, float, float]]:
    """``count`` lattice poses whose real fingertip lies from just inside the target's rim to ``within`` radii
    of its centre, where a robot of seed 0 stands clear and vision reads the arm inside the view: starts from
    which random programs often reach, some of them on the rim."""
    grids = np.meshgrid(*[np.arange(low, high + 1e-9, STEP_DEGREES) for low, high in scene.arm.ranges], indexing="ij")
    poses = np.stack([g.ravel() for g in grids], axis=1)
    distance = np.hypot(*(scene.arm.joints(poses)[:, -1] - np.asarray(scene.target.center)).T)
    near = np.flatnonzero((distance > scene.target.radius - 1.5) & (distance < within * scene.target.radius))
    out = []
    for i in rng.permutation(near):
        pose = tuple(float(a) for a in poses[i])
        robot = Rig().robot(scene, seed=0)
        try:
            robot.reset(pose)
            if RobotController(robot)._look() is None:
                continue
        except (RobotError, VisionError):
            continue
        out.append(pose)
        if len(out) == count:
            break
    return out


def _random_programs(name: str, count: int, seed: int, limits: RunLimits) -> Counter:
    scene = load_scene(name)
    rng = np.random.default_rng([seed, PROBLEMS.index(name)])
    starts = near_starts(scene, 24, rng)
    kinds: Counter = Counter()
    for k, program in enumerate(initial_population(rng, count)):
        semantics = READINGS[k % len(READINGS)]
        start = starts[k % len(starts)]
        if k % 5 == 4:  # two watched margins, given out of order, under a larger reach margin
            found = _compare(scene, program, (seed, k), start, semantics, reach_margin=2.0, watch=(1.0, 0.0), limits=limits, check_main=True)
        else:
            found = _compare(scene, program, (seed, k), start, semantics, limits=limits, check_main=k % 2 == 0)
        kinds.update(found or ["none"])
    return kinds


@pytest.mark.parametrize("name", PROBLEMS)
def test_watched_runs_of_random_programs_equal_separate_runs(name):
    """70 random programs a problem (the GP's initial population, 210 in all) from starts near the target, the four
    readings in turn, at most 30 evaluations: the watched margin-0 run equals the separate margin-0 run and the run
    the separate 1 px run; every fifth program watches 1 px and 0 px under 2 px. Some watched runs stop early (the
    fingertip seen on the target, not yet 1 px inside), others are the run itself."""
    kinds = _random_programs(name, 70, 0, RunLimits(max_evaluations=30))
    assert kinds["early"] >= 3 and kinds["same"] >= 40, kinds


@pytest.mark.slow
@pytest.mark.parametrize("name", PROBLEMS)
def test_watched_runs_of_many_random_programs_equal_separate_runs(name):
    """As above with 50 programs a problem and the paper's limits (100 evaluations). (300 a problem took 3 minutes of
    the suite's 12 for what the 210 above already cover; 100 gave 11 to 14 early stops a problem and over 100 same runs.)"""
    kinds = _random_programs(name, 50, 1, RunLimits())
    assert kinds["early"] >= 2 and kinds["same"] >= 30, kinds


def _evolved(name: str, count: int) -> list[str]:
    """Paper-style programs evolved on the problem: Table 2's first programs in the results snapshot (the robust
    study's paper and control programs are these)."""
    table = json.loads(SNAPSHOT.read_text())["problems"][name]["transfer"]["table"]["per_program"]
    return [p["program"] for p in table[:count]]


def test_watched_runs_of_evolved_programs_from_perturbed_starts_equal_separate_runs():
    """Evolved programs of problems 1 to 3 from the robust study's perturbed starts, on its robots (seeded
    (0, t, 19)), under the default readings, the other termination and the other conditions reading: the paper
    run (margin 0) read off the control run (1 px) equals the separate paper run, and the control run the separate
    one. On some trials the paper run stops early (and the control run goes on), on others the two are one run."""
    kinds: Counter = Counter()
    for name in PROBLEMS:
        scene = load_scene(name)
        starts = perturbed_starts(scene, seed=0)
        for p, text in enumerate(_evolved(name, 3)):
            program = parse(text)
            for t in range(4):
                semantics = READINGS[(p + t) % 3]
                kinds.update(_compare(scene, program, (0, t, 19), starts[t], semantics) or ["none"])
    assert kinds["early"] >= 1 and kinds["same"] >= 10, kinds  # 2 early and 34 the same when written


def test_a_start_within_the_watched_radius_alone_gives_a_run_of_no_evaluation():
    """A start where vision sees the fingertip on the target but less than 1 px inside its rim: the margin-0 run
    stops before its first evaluation (reached, no command, one state), heard before the robot moves, equal to the
    separate margin-0 run; the run under 1 px goes on. Under both termination readings."""
    scene = load_scene("problem1")
    grids = np.meshgrid(*[np.arange(low, high + 1e-9, STEP_DEGREES) for low, high in scene.arm.ranges], indexing="ij")
    poses = np.stack([g.ravel() for g in grids], axis=1)
    distance = np.hypot(*(scene.arm.joints(poses)[:, -1] - np.asarray(scene.target.center)).T)
    found = []
    for i in np.argsort(distance)[:300]:  # the poses nearest the target's centre (vision sees some of them just inside the rim)
        pose = tuple(float(a) for a in poses[i])
        try:
            controller = RobotController(_robot(scene, (0,), pose))
        except (RobotError, VisionError):
            continue
        if controller.target_radius - 1.0 < controller.distance <= controller.target_radius and controller._look() is not None:
            found.append(((0,), pose))
            if len(found) == 3:
                break
    assert found
    program = parse("(if-not dec? (if-or inc? s+ e- w+) (if-and see? w- e+ s-))")  # moves from every start
    for seed, start in found[:3]:
        for semantics in (DEFAULT, PREVIOUS):
            assert _compare(scene, program, seed, start, semantics) == ["zero"]
            robot = _robot(scene, seed, start)
            heard = []
            run, watched = run_on_robot(robot, program, reach_margin=1.0, semantics=semantics, watch=(0.0,), on_watch=lambda m, r: heard.append(robot.moves))
            paper = watched[0.0]
            assert paper.reached and not paper.dead and paper.evaluations == paper.commands == paper.moves == 0 and len(paper.states) == 1
            assert paper.trajectory == [start] and heard == [0] and run.evaluations > 0


def test_watching_needs_margins_below_the_reach_margin():
    """A watched margin not below the reach margin, negative, not finite, not a number, or given twice is refused,
    the error naming it; no watch at all gives the run alone (not a pair)."""
    scene = load_scene("problem1")
    robot = Rig().robot(scene, seed=0)
    program = parse("(if-not see? s+ s-)")
    for watch, reach_margin, named in (((1.0,), 1.0, "1.0"), ((2.5,), 1.0, "2.5"), ((0.0,), 0.0, "0.0"), ((-0.5,), 1.0, "-0.5"), ((math.nan,), 1.0, "nan"),
                                       ((math.inf,), 1.0, "inf"), ((0.5, 0.5), 1.0, "0.5"), (("0",), 1.0, "'0'"), ((True,), 1.0, "True"), (0.0, 1.0, "0.0")):
        with pytest.raises(ValueError, match="watch") as error:
            run_on_robot(robot, program, reach_margin=reach_margin, watch=watch)
        assert named in str(error.value), (watch, str(error.value))
        with pytest.raises(ValueError, match="watch"):
            RobotController(robot, reach_margin=reach_margin, watch=watch)
    run = run_on_robot(Rig().robot(scene, seed=0), program, reach_margin=1.0)
    assert run == run_on_robot(Rig().robot(scene, seed=0), program, reach_margin=1.0, watch=())
    assert run_on_robot(Rig().robot(scene, seed=0), program, reach_margin=1.0, watch=(0.0,))[0] == run
