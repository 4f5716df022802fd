"""Transfer to the robot (paper, section 6, Table 2): evolved programs run on
the lab's robot through the Robot interface, vision in the loop and the
servos' errors on, graded against ground truth.

"To validate solutions, we select 20 programs from the best individual of
each run of problem 1 and problem 2, 5 programs from the problem 3, and run
them with the real robot." We take, from each run that found a solution, in
run order and up to those counts, its best solution: the lowest-cost program
that reached the target in the last generation that had one (the final
generation's, unless the solutions were lost).

The paper runs each program once; one run of 20 programs leaves "65% of 20"
anywhere from about 43 to 82%. Here each program runs :data:`TRIALS` (20)
times, each trial on a fresh robot with its own servo noise and lighting,
from the scene's initial pose; a program is *reliable* when it succeeds in at
least ceil(0.95 K) of its K trials (19 of 20: the closest reading of the
paper's "successfully run"), and Table 2 gives both the share of trials that
succeed and the share of reliable programs (docs/semantics.md, "Table 2").
"""

from __future__ import annotations

import numpy as np

from handeye.lab.scene import Scene
from handeye.semantics import DEFAULT, Semantics
from handeye.study.database import Results
from handeye.study.rig import Rig
from handeye.grading.statistics import wilson_interval
from handeye.study.trials import TrialJob, reliable_threshold, run_trials

PAPER_COUNTS = {"problem1": 20, "problem2": 20, "problem3": 5}


def select_programs(records: list[dict], count: int) -> list[tuple[int, str]]:
    """(run, best solution) of the first ``count`` runs that solved."""
    chosen = [(r["run"], r["best_solution"]) for r in records if r["solved_generation"] is not None and r.get("best_solution")]
    return chosen[:count]


TRIALS = 20  # robot trials per program of Table 2, each on a fresh robot


def table2_jobs(programs: list[tuple[int, str]], trials: int = TRIALS, seed: int = 0) -> list[TrialJob]:
    """Trial k of the program of run r on a fresh robot seeded by ``SeedSequence([seed, r, k, 7])``, from the scene's
    initial pose; trial 0 is filmed (the viewer's). The seed depends on (seed, run, trial) alone: the programs evolved
    on the table and on the model from the same run index meet the same robots."""
    return [TrialJob(run=run, index=k, program=text, seed=(seed, run, k, 7), film=k == 0) for run, text in programs for k in range(trials)]


def summarise_trials(programs: list[tuple[int, str]], rows: list[dict], trials: int) -> dict:
    """Per program: its trials (``trials``, an int), successes, rate and Wilson interval, whether it is reliable
    (at least :func:`reliable_threshold` successes), its trial 0 (``first``, with the film) ; overall: the share of
    trials that succeed and the share of programs that are reliable, each with a Wilson interval."""
    need = reliable_threshold(trials)
    per_program = []
    for i, (run, text) in enumerate(programs):
        mine = rows[i * trials : (i + 1) * trials]
        wins = sum(bool(r["success"]) for r in mine)
        first = dict(mine[0])
        film = first.pop("film", None)
        per_program.append({"run": run, "program": text, "trials": len(mine), "successes": wins, "rate": wins / len(mine),
                            "interval": list(wilson_interval(wins, len(mine))), "reliable": wins >= need,
                            "contacts_mean": float(np.mean([r.get("contacts", 0) for r in mine])),
                            "errors": sum(1 for r in mine if "error" in r), "first": first, "film": film})
    n = len(per_program)
    total = sum(p["trials"] for p in per_program)
    wins = sum(p["successes"] for p in per_program)
    reliable = sum(p["reliable"] for p in per_program)
    return {
        "programs": n, "trials_per_program": trials, "reliable_threshold": need,
        "reliable": reliable, "reliable_rate": reliable / n if n else None, "reliable_interval": list(wilson_interval(reliable, n)) if n else [None, None],
        "trials": total, "successes": wins, "rate": wins / total if total else None, "interval": list(wilson_interval(wins, total)) if total else [None, None],
        "per_program": per_program,
    }


def transfer(scene: Scene, programs: list[tuple[int, str]], rig: Rig = Rig(), seed: int = 0, semantics: Semantics = DEFAULT, *, trials: int = TRIALS,
             results: Results | None = None, workers: int = 1, pool=None, progress=None) -> dict:
    """Run each program ``trials`` times on fresh lab robots (see :func:`table2_jobs`) under the simulator's ``semantics``,
    over ``workers`` processes (or ``pool``'s), the trials kept in ``results`` (and reloaded from it); success is judged by
    ground truth: the real fingertip within the target's radius [mm] when the program stops (and, under strict semantics,
    no step refused by contact on the way). A real rig (``rig.ground_truth`` False) has no ground truth: success is then
    the robot's own vision seeing the fingertip on the target, and each trial says so (``graded``).
    Returns :func:`summarise_trials`'s summary."""
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    jobs = table2_jobs(programs, trials, seed)
    rows = run_trials(results, "table2", scene, rig, jobs, semantics=semantics, workers=workers, pool=pool, progress=progress)
    return summarise_trials(programs, rows, trials)
