"""The online learner on the lab's robot, against the full sweep (issue 7, part 2).

:mod:`handeye.online` learns from an empty table on a robot; this study runs
it on the lab's :class:`LabRobot` for one scene and grades what it learned by
ground truth, as the transfer study (:mod:`handeye.study.transfer`) grades
programs evolved on the full table: the program runs once from the scene's
initial pose on a fresh lab robot (seeded ``SeedSequence([seed, k, 7])`` for
the k-th program graded), vision in the loop and the servos' errors on, and it
succeeds when the real fingertip is within the target's radius [mm] when the
program stops.

Choices:

- The learner's robot is ``rig.robot(scene, seed=seed)`` and the learner's
  seed is ``seed``; the grading robots are other, fresh robots, and their
  moves are not counted (grading is the experimenter's tape measure, not
  learning).
- ``until="transfer"`` (the default): whenever the learner's robot reports
  the target reached, the program is graded; if it fails, the learner goes on
  (it resets and evolves again, as if the robot's vision had not seen it
  reach), so ``moves_until_transfer`` is the robot moves until a solution
  that transfers. The first reported reach is reported as well
  (``first_reached``: what the learner alone would have stopped with).
  ``until="reached"``: the learner stops at the first reported reach and that
  program is graded.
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

Measure: ``python -m handeye.study.online problem1 problem2 problem3 --seeds 3``
(``--json`` for the rows, ``--until reached`` to stop at the first reach).
"""

from __future__ import annotations

import time

import numpy as np

from handeye.act import run_on_robot
from handeye.geometry import lattice_axes
from handeye.kinematics.table import cached_path, load_cached
from handeye.lab.scene import Scene, load_scene
from handeye.online import learn_online
from handeye.program import parse, to_sexpr
from handeye.robot import STEP_DEGREES
from handeye.study.rig import Rig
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


def grade(scene: Scene, program: np.ndarray, rig: Rig = Rig(), seed: int = 0, run: int = 0) -> dict:
    """One run of the program on a fresh lab robot, judged by ground truth (as the transfer study does)."""
    robot = rig.robot(scene, seed=np.random.SeedSequence([seed, run, 7]))
    try:
        outcome = run_on_robot(robot, program)
    except VisionError as exc:
        return {"run": run, "success": False, "robot_reached": False, "error": str(exc)}
    tip = robot.true_joints()[3]
    miss = float(np.hypot(*(tip - np.asarray(scene.target.center))))
    return {
        "run": run,
        "success": miss <= scene.target.radius,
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
    until: str = "transfer",
    babble_steps: int = 4,
    log=lambda message: None,
) -> dict:
    """Learn online on the lab's robot in one scene; robot moves until a solution that transfers, against the sweep's."""
    if until not in ("transfer", "reached"):
        raise ValueError(f"until must be 'transfer' or 'reached', got {until!r}")
    started = time.perf_counter()
    scene = load_scene(scene_name)
    robot = rig.robot(scene, seed=seed)
    grades: list[dict] = []

    def accept(program: np.ndarray) -> bool:
        row = grade(scene, program, rig, seed, len(grades)) | {"program": to_sexpr(program)}
        grades.append(row)
        return bool(row["success"])

    result = learn_online(robot, seed=seed, max_cycles=max_cycles, babble_steps=babble_steps, accept=accept if until == "transfer" else None, log=log)
    if until == "reached" and result.reached:
        accept(parse(result.program))
    reached = [r for r in result.history if r.robot_reached]
    first = None
    if reached:
        first = {"cycle": reached[0].cycle, "moves": reached[0].moves, "transfers": grades[0]["success"], "miss_mm": grades[0].get("miss_mm")}
    transferred = bool(grades) and bool(grades[-1]["success"])
    final = result.history[-1] if result.history else None
    sweep, source = sweep_moves(scene, rig)
    shape = result.table.shape if result.table is not None else (0, 0, 0)
    moves_until = final.moves if transferred and final is not None else None
    return {
        "scene": scene.name,
        "seed": seed,
        "until": until,
        "max_cycles": max_cycles,
        "cycles": result.cycles,
        "moves": result.moves,
        "babble_moves": result.babble_moves,
        "run_moves": result.run_moves,
        "reset_moves": result.reset_moves,
        "fallback_resets": result.fallback_resets,
        "poses_known": result.poses_known,
        "lattice_poses": int(np.prod(shape)),
        "robot_reached": result.reached,
        "program": result.program,
        "first_reached": first,
        "transferred": transferred,
        "moves_until_transfer": moves_until,
        "cycles_until_transfer": final.cycle + 1 if transferred and final is not None else None,
        "grades": grades,
        "sweep_moves": sweep,
        "sweep_source": source,
        "sweep_moves_one_repeat": planned_sweep_moves(shape, 1) if result.table is not None else None,
        "sweep_over_online": sweep / moves_until if moves_until else None,
        "seconds": time.perf_counter() - started,
        "history": [r.to_json() for r in result.history],
    }


def main(argv: list[str] | None = None) -> None:
    """``python -m handeye.study.online [SCENE ...] [--seeds N] [--max-cycles K] [--json]``: the measurement table."""
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m handeye.study.online", description=main.__doc__)
    parser.add_argument("scenes", nargs="*", default=["problem1", "problem2", "problem3"])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--max-cycles", type=int, default=20)
    parser.add_argument("--until", choices=("transfer", "reached"), default="transfer")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for name in args.scenes:
        for seed in range(args.seeds):
            row = online_study(name, seed, max_cycles=args.max_cycles, until=args.until)
            rows.append(row)
            if not args.json:
                first = row["first_reached"]
                print(
                    f"{name} seed {seed}: {row['cycles']} cycles, {row['moves']} moves "
                    f"(babble {row['babble_moves']}, runs {row['run_moves']}, resets {row['reset_moves']}), "
                    f"{row['poses_known']} poses known; first reach: "
                    + (f"cycle {first['cycle']}, {first['moves']} moves, transfers {first['transfers']}" if first else "none")
                    + f"; transferred {row['transferred']} after {row['moves_until_transfer']} moves; "
                    f"sweep {row['sweep_moves']} ({row['sweep_source']}); {row['seconds']:.1f} s",
                    flush=True,
                )
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
