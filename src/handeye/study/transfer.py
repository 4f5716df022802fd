"""Transfer to the robot (paper, section 6, Table 2): evolved programs run on
the lab's robot through the Robot interface, vision in the loop and the
servos' errors on, graded against ground truth.

"To validate solutions, we select 20 programs from the best individual of
each run of problem 1 and problem 2, 5 programs from the problem 3, and run
them with the real robot." We take, from each run that found a solution, in
run order and up to those counts, its best solution: the lowest-cost program
that reached the target in the last generation that had one (the final
generation's, unless the solutions were lost).
"""

from __future__ import annotations

import numpy as np

from handeye.lab.scene import Scene
from handeye.program import parse
from handeye.semantics import DEFAULT, Semantics
from handeye.study.playback import robot_film
from handeye.study.rig import Rig
from handeye.vision import VisionError

PAPER_COUNTS = {"problem1": 20, "problem2": 20, "problem3": 5}


def select_programs(records: list[dict], count: int) -> list[tuple[int, str]]:
    """(run, best solution) of the first ``count`` runs that solved."""
    chosen = [(r["run"], r["best_solution"]) for r in records if r["solved_generation"] is not None and r.get("best_solution")]
    return chosen[:count]


def transfer(scene: Scene, programs: list[tuple[int, str]], rig: Rig = Rig(), seed: int = 0, semantics: Semantics = DEFAULT) -> list[dict]:
    """Run each program once on a fresh lab robot (seeded by (seed, run)) under the simulator's ``semantics``;
    success is judged by ground truth: the real fingertip within the target's radius [mm] when the program
    stops (and, under strict semantics, no step refused by contact on the way).
    Each row keeps the run's film (where the real arm was imaged after each
    step, for the viewer) under ``film``. A real rig (``rig.ground_truth``
    False) has no ground truth: success is then the robot's own vision
    seeing the fingertip on the target, and the row says so (``graded``)."""
    rows = []
    for run, text in programs:
        robot = rig.robot(scene, seed=np.random.SeedSequence([seed, run, 7]))
        try:
            outcome, film = robot_film(robot, parse(text), semantics=semantics)
        except VisionError as exc:
            rows.append({"run": run, "success": False, "robot_reached": False, "error": str(exc)})
            continue
        if not rig.ground_truth:  # a real rig: no tape measure, only what its own vision saw
            rows.append({"run": run, "success": outcome.reached and (not semantics.strict or outcome.contacts == 0), "graded": "vision (no ground truth on a real rig)", "robot_reached": outcome.reached, "dead": outcome.dead,
                         "evaluations": outcome.evaluations, "moves": outcome.moves, "contacts": outcome.contacts, "final_distance_px": outcome.final_distance,
                         "trajectory": [list(p) for p in outcome.trajectory], "program": text, "film": film.to_json()})
            continue
        tip = robot.true_joints()[3]
        miss = float(np.hypot(*(tip - np.asarray(scene.target.center))))
        rows.append({
            "run": run,
            "success": miss <= scene.target.radius and (not semantics.strict or outcome.contacts == 0),
            "reached_mm": miss <= scene.target.radius,
            "robot_reached": outcome.reached,
            "dead": outcome.dead,
            "evaluations": outcome.evaluations,
            "moves": outcome.moves,
            "contacts": outcome.contacts,
            "miss_mm": miss,
            "trajectory": [list(p) for p in outcome.trajectory],
            "program": text,
            "film": film.to_json(),
        })
    return rows
