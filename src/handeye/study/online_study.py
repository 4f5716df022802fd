"""The online learner on the lab's robot, against the full sweep graded by ground truth.

:mod:`handeye.online` learns from an empty table on a robot and decides by
itself, from the robot's own vision and contact reports, when it is done (its
stopping rule: a *seen reach*, then ``checks`` re-runs that are seen reaches
too). This study runs it on the lab's :class:`LabRobot` for one scene and
afterwards grades by ground truth what it learned, as the transfer study
(:mod:`handeye.study.transfer`) grades programs evolved on the full table:
the program runs once from the scene's initial pose on a fresh lab robot,
vision in the loop and the servos' errors on, and it succeeds when the real
fingertip is within the target's radius [mm] when the program stops and,
under the strict reading (the default), no step was refused by contact.

Choices:

- **No oracle.** The learner is given the robot alone (``rig.robot(scene,
  seed=seed)``, the learner's seed ``seed``): no scene, no judge. Ground
  truth is read only after :func:`handeye.online.learn_online` has returned,
  on other, fresh robots (seeded ``SeedSequence([seed, cycle * grade_runs +
  r, 7])`` for the r-th grading run of the program of cycle ``cycle``),
  whose moves are not counted (grading is the experimenter's tape measure,
  not learning). tests/study/test_online.py makes the lab robots' ground
  truth raise while the learner runs.
- **Graded**: the program of the first seen reach (``first_seen``: what the
  learner would have stopped with without its checks) and the accepted one
  (``accepted``), each on ``grade_runs`` (1) fresh robots; the same program
  (when the first seen reach was accepted) is graded once. ``confirmed``:
  every grading run succeeded.
- **The headline**: ``accepted_moves``, the robot moves until the learner
  accepted a program (babbling, runs, checks and resets), against the full
  sweep's, in hours at the paper's pace, one second a move
  (:data:`SECONDS_PER_MOVE`; 331,778 moves are 92 hours, the documentation's
  "Calibrate" figure).
- The sweep's cost is the ``moves`` of the cached 3-repeat table of the
  scene's arm and camera when one is cached; otherwise the serpentine plan's
  count, which is what the sweep costs in the empty workspace (every planned
  step moves there): ``repeats x S x (E x W - 1) + (repeats x S - 1)``,
  331,778 for 3 repeats and 110,592 for one. No table is built here.
- The paper-style evolution's transfer success rate comes from the transfer
  study (``handeye reproduce``), not from here.
- ``seconds`` is the wall time of the whole study: the learner (world
  builds, GP runs, robot runs) and the grading runs. The lab's robot takes a
  few milliseconds a step; a real arm about a second, so on one the moves
  dominate.

Measure: ``python -m handeye.study.online_study problem1 problem2 problem3 --seeds 3``
(``--checks K`` the checks, ``--json`` for the rows).
"""

from __future__ import annotations

import time

import numpy as np

from handeye.act import run_on_robot
from handeye.geometry import lattice_axes
from handeye.kinematics.table import cached_path, load_cached
from handeye.lab.scene import Scene, load_scene
from handeye.online import DEFAULT_CHECKS, learn_online
from handeye.program import parse
from handeye.robot import STEP_DEGREES
from handeye.semantics import DEFAULT, Semantics
from handeye.study.rig import Rig
from handeye.grading.summaries import SECONDS_PER_MOVE, hours, summary
from handeye.vision import VisionError

SWEEP_REPEATS = 3


def planned_sweep_moves(shape: tuple[int, int, int], repeats: int) -> int:
    """Robot moves of the full serpentine sweep (handeye.kinematics.table.calibrate) in the empty workspace."""
    s, e, w = shape
    return repeats * s * (e * w - 1) + (repeats * s - 1)


def sweep_moves(scene: Scene, rig: Rig = Rig(), repeats: int = SWEEP_REPEATS) -> tuple[int, str]:
    """(moves, where the figure comes from): the cached table's moves, or the sweep's plan if none is cached."""
    bench = scene.cleared()
    description = rig.description(bench)
    path = cached_path(description, scene.arm.ranges, STEP_DEGREES, repeats)
    table, _ = load_cached(path, description, scene.arm.ranges, STEP_DEGREES, repeats)
    if table is not None:
        return int(table.moves), "cached table"
    shape = tuple(len(a) for a in lattice_axes(np.asarray(scene.arm.ranges), STEP_DEGREES))
    return planned_sweep_moves(shape, repeats), "sweep plan (no cached table)"  # type: ignore[arg-type]


def grade(scene: Scene, program: np.ndarray, rig: Rig = Rig(), seed: int = 0, run: int = 0, semantics: Semantics = DEFAULT) -> dict:
    """One run of the program on a fresh lab robot, judged by ground truth (as the transfer study does):
    the real fingertip within the target's radius when it stops and, under the strict reading, no contact."""
    robot = rig.robot(scene, seed=np.random.SeedSequence([seed, run, 7]))
    try:
        outcome = run_on_robot(robot, program, semantics=semantics)
    except VisionError as exc:
        return {"run": run, "success": False, "robot_reached": False, "error": str(exc)}
    tip = robot.true_joints()[3]
    miss = float(np.hypot(*(tip - np.asarray(scene.target.center))))
    return {
        "run": run,
        "success": miss <= scene.target.radius and (not semantics.strict or outcome.contacts == 0),
        "reached_mm": miss <= scene.target.radius,
        "robot_reached": outcome.reached,
        "dead": outcome.dead,
        "moves": outcome.moves,
        "contacts": outcome.contacts,
        "miss_mm": miss,
    }


def online_study(
    scene_name: str,
    seed: int = 0,
    rig: Rig = Rig(),
    max_cycles: int = 20,
    *,
    checks: int = DEFAULT_CHECKS,
    grade_runs: int = 1,
    babble_steps: int = 4,
    semantics: Semantics = DEFAULT,
    log=lambda message: None,
) -> dict:
    """Learn online on the lab's robot in one scene, stopping on what the robot sees; then grade by ground truth.

    The row's keys: the learner's moves by phase; ``first_seen_moves`` and
    ``accepted_moves`` (None when there was none) with ``first_seen_confirmed``
    and ``accepted_confirmed`` (ground truth's verdict, None when there was
    nothing to grade); ``grades`` every grading run; the sweep's moves and
    both in hours at :data:`SECONDS_PER_MOVE`."""
    if not (isinstance(grade_runs, int) and grade_runs >= 1):
        raise ValueError(f"grade_runs must be a whole number >= 1, got {grade_runs!r}")
    started = time.perf_counter()
    scene = load_scene(scene_name)
    robot = rig.robot(scene, seed=seed)
    result = learn_online(robot, seed=seed, max_cycles=max_cycles, checks=checks, babble_steps=babble_steps, semantics=semantics, log=log)
    # the learning is over: from here on ground truth grades, on fresh robots
    grades: list[dict] = []
    verdicts: dict[int, bool] = {}

    def confirm(record) -> bool | None:
        if record is None:
            return None
        if record.cycle not in verdicts:
            rows = [grade(scene, parse(record.program), rig, seed, record.cycle * grade_runs + r, semantics) | {"cycle": record.cycle, "program": record.program} for r in range(grade_runs)]
            grades.extend(rows)
            verdicts[record.cycle] = all(row["success"] for row in rows)
        return verdicts[record.cycle]

    first, accepted = result.first_seen, result.accepted_cycle
    first_confirmed, accepted_confirmed = confirm(first), confirm(accepted)
    sweep, source = sweep_moves(scene, rig)
    shape = result.table.shape if result.table is not None else (0, 0, 0)
    accepted_moves = result.accepted_moves
    return {
        "scene": scene.name,
        "seed": seed,
        "stopping": "vision",  # the learner stopped on the robot's own reports; ground truth only graded afterwards
        "checks": checks,
        "solution": semantics.solution,
        "max_cycles": max_cycles,
        "cycles": result.cycles,
        "moves": result.moves,
        "babble_moves": result.babble_moves,
        "run_moves": result.run_moves,
        "reset_moves": result.reset_moves,
        "check_moves": result.check_moves,
        "fallback_resets": result.fallback_resets,
        "poses_known": result.poses_known,
        "lattice_poses": int(np.prod(shape)),
        "accepted": result.reached,
        "program": result.program,
        "first_seen_cycle": None if first is None else first.cycle,
        "first_seen_moves": result.first_seen_moves,
        "first_seen_confirmed": first_confirmed,
        "accepted_cycle": None if accepted is None else accepted.cycle,
        "accepted_moves": accepted_moves,
        "accepted_confirmed": accepted_confirmed,
        "grade_runs": grade_runs,
        "grades": grades,
        "sweep_moves": sweep,
        "sweep_source": source,
        "sweep_moves_one_repeat": planned_sweep_moves(shape, 1) if result.table is not None else None,
        "seconds_per_move": SECONDS_PER_MOVE,
        "accepted_hours": hours(accepted_moves),
        "sweep_hours": hours(sweep),
        "sweep_over_online": sweep / accepted_moves if accepted_moves else None,
        "seconds": time.perf_counter() - started,
        "history": [r.to_json() for r in result.history],
    }


def main(argv: list[str] | None = None) -> None:
    """``python -m handeye.study.online_study [SCENE ...] [--seeds N] [--max-cycles K] [--checks C] [--json]``: the measurement table."""
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m handeye.study.online_study", description=main.__doc__)
    parser.add_argument("scenes", nargs="*", default=["problem1", "problem2", "problem3"])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--max-cycles", type=int, default=20)
    parser.add_argument("--checks", type=int, default=DEFAULT_CHECKS, help="re-runs of a seen reach before the learner accepts it")
    parser.add_argument("--grade-runs", type=int, default=1, help="ground-truth runs per graded program (fresh robots, after the learning)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for name in args.scenes:
        for seed in range(args.seeds):
            row = online_study(name, seed, max_cycles=args.max_cycles, checks=args.checks, grade_runs=args.grade_runs)
            rows.append(row)
            if not args.json:
                print(
                    f"{name} seed {seed}: {row['cycles']} cycles, {row['moves']} moves "
                    f"(babble {row['babble_moves']}, runs {row['run_moves']}, resets {row['reset_moves']}; checks {row['check_moves']}), "
                    f"{row['poses_known']} poses known; first seen reach: "
                    + (f"cycle {row['first_seen_cycle']}, {row['first_seen_moves']} moves, confirmed {row['first_seen_confirmed']}" if row["first_seen_moves"] is not None else "none")
                    + "; accepted: "
                    + (f"cycle {row['accepted_cycle']}, {row['accepted_moves']} moves, confirmed {row['accepted_confirmed']}" if row["accepted"] else "none")
                    + f"; sweep {row['sweep_moves']} ({row['sweep_source']}); {row['seconds']:.1f} s",
                    flush=True,
                )
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary(rows)}, indent=2))
        return
    share = lambda s: f"{s['confirmed']} / {s['of']}" + ("" if not s["of"] else f" ({100 * s['wilson'][0]:.0f}% to {100 * s['wilson'][1]:.0f}%)")
    for name in [*args.scenes, None] if len(args.scenes) > 1 else args.scenes:
        s = summary([r for r in rows if name is None or r["scene"] == name])
        minutes = "-" if s["accepted_hours_median"] is None else f"{60 * s['accepted_hours_median']:.1f} min"
        sweep_hours = "-" if s["sweep_hours"] is None else f"{s['sweep_hours']:.0f} h"
        print(f"{name or 'all'}: accepted {s['accepted']} / {s['rows']}, moves to the first seen reach {s['first_seen_moves_median']} "
              f"(median), to acceptance {s['accepted_moves_median']} ({s['accepted_moves_min']} to {s['accepted_moves_max']}); ground truth confirms "
              f"first seen reaches {share(s['first_seen_confirmed'])}, accepted {share(s['accepted_confirmed'])}; "
              f"{minutes} at {SECONDS_PER_MOVE:g} s a move (median) against the sweep's {s['sweep_moves']} moves ({sweep_hours})")

if __name__ == "__main__":
    main()
