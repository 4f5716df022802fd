"""Robust transfer: programs that survive the robot.

The paper: "Although the result is satisfactory, it is not robust. The
initial condition must be exactly the same as in the simulation, even a small
deviation can lead to failure." Here both kinds of program, paper-style (one
exact run per evaluation) and robust (evolved on perturbed episodes, see
:mod:`handeye.simulator.perturb`), are run on the lab's robot from perturbed
starts and graded by ground truth.

The starts: every lattice pose whose joints each lie 1 or 2 steps (5 to 10
degrees, either way) from the scene's initial pose, and where the real arm
can stand (no contact), the camera reads all four joints inside the view, and
the fingertip is not already on the target. Trial t of a program starts from
the t-th of those poses in a seeded shuffle (cycling when there are fewer
poses than trials), on a fresh robot seeded by (seed, t, 19), so every
program of a problem meets the same starts with the same servo and camera
noise: the comparison is paired. The trials run as
trial jobs (:func:`robust_jobs`), chunked over
the workers and, given a results database, stored one by one (study
:data:`STUDY`) and reloaded when run again.

Three styles go to the robot: paper-style programs under the
paper's reach rule (``"paper"``: stop when vision sees the fingertip on the
target), the same programs under the robust reach margin (``"control"``:
stop only when vision sees it ``reach_margin`` px inside the rim), and robust
programs under that margin (``"robust"``). Control minus paper is what the
stop rule alone gains, robust minus control what robust evolution gains
(:func:`gains`). Each rate's "at least 95%" is decided on its Wilson
interval (:func:`target_verdict`).

The paper and control trials of a program are one robot run
(:func:`trial_margins`): the control trial's, the paper trial read off it
(a :class:`handeye.study.trials.TrialJob` with ``also_margins``). They share
the program, the start, the robot's seed and the readings, and the
controller reads the reach margin only in its termination check, so the
two runs are the same, command for command and frame for frame, up to the
first check at which vision sees the fingertip within the target's radius:
there the paper trial stops (reached) and is graded by ground truth at that
moment, the control trial goes on unless it is also 1 px inside. Every
other stop (PAIN, stuck, the evaluation limit, stranded out of view) is
common; when none of those checks comes, the paper trial is the control
trial. Each row is stored under the key of the paper or control job run
alone, so :func:`trial_programs` of either margin finds it, and the results
equal those of the two run apart (tests/study/test_shared_trials.py,
tests/act/test_watched_margins.py). Robust programs run as before.
"""

from __future__ import annotations

import itertools
from typing import Callable

import numpy as np

from handeye.semantics import DEFAULT, Semantics
from handeye.lab.scene import Scene
from handeye.robot import RobotError, STEP_DEGREES
from handeye.simulator.world import VIEW_MARGIN
from handeye.study.database import Results
from handeye.study.rig import Rig
from handeye.study.trials import CHUNK, TrialJob, run_trials
from handeye.grading.statistics import wilson_interval
from handeye.vision import VisionError, locate_joints

OFFSETS = (-2, -1, 1, 2)  # lattice steps per joint
STYLES = ("paper", "control", "robust")  # in the table's order
STUDY = "robust"  # the results database's study of these trials


def style_margin(style: str, reach_margin: float) -> float:
    """The reach rule [px] a style runs under on the robot: the paper's (0) for
    ``"paper"``, the perturbation's ``reach_margin`` for ``"control"`` (paper-style
    programs) and ``"robust"``."""
    if style not in STYLES:
        raise ValueError(f"style must be one of {', '.join(STYLES)}, got {style!r}")
    return 0.0 if style == "paper" else float(reach_margin)


def perturbed_starts(scene: Scene, rig: Rig = Rig(), seed: int = 0) -> list[tuple[float, float, float]]:
    """The valid perturbed starts of a scene, in a seeded order (which poses
    are valid does not depend on the seed: each must take three robots of
    fixed seeds, so that servo settling noise does not decide)."""
    robots = [rig.robot(scene, seed=np.random.SeedSequence([13, k])) for k in range(3)]
    robot = robots[0]
    starts = []
    for offset in itertools.product(OFFSETS, repeat=3):
        pose = tuple(float(a + STEP_DEGREES * k) for a, k in zip(scene.initial, offset))
        if not all(low <= a <= high for a, (low, high) in zip(pose, scene.arm.ranges)):
            continue
        try:
            for r in reversed(robots):
                r.reset(pose)
        except RobotError:
            continue  # the real arm would touch an obstacle there
        frame = robot.capture()
        try:
            joints = locate_joints(frame)
        except VisionError:
            continue
        h, w = frame.shape[:2]
        if (joints < VIEW_MARGIN).any() or (joints[:, 0] > w - 1 - VIEW_MARGIN).any() or (joints[:, 1] > h - 1 - VIEW_MARGIN).any():
            continue
        if np.hypot(*(robot.true_joints()[3] - np.asarray(scene.target.center))) <= scene.target.radius:
            continue
        starts.append(pose)
    order = np.random.default_rng(np.random.SeedSequence([seed, 17])).permutation(len(starts))
    return [starts[i] for i in order]


def robust_jobs(programs: list[tuple[int, str]], starts: list, trials: int, seed: int, reach_margin: float = 0.0, also_margins: tuple[float, ...] = ()) -> list[TrialJob]:
    """The trials of each (run, program), in order: trial t from ``starts[t % len(starts)]`` on a robot seeded
    ``SeedSequence([seed, t, 19])``, the same robot and start for every program (paired); with ``also_margins``
    (smaller than ``reach_margin``) each job stands for those margins' trials too (:class:`TrialJob`)."""
    return [TrialJob(run, t, text, (seed, t, 19), tuple(float(a) for a in starts[t % len(starts)]), float(reach_margin), also_margins=tuple(also_margins))
            for run, text in programs for t in range(trials)]


def trial_programs(scene: Scene, programs: list[tuple[int, str]], *, rig: Rig = Rig(), trials: int = 50, seed: int = 0, workers: int = 1, reach_margin: float = 0.0,
                   semantics: Semantics = DEFAULT, pool=None, results_db: Results | None = None, progress: Callable[[int, int], None] | None = None, chunk: int = CHUNK) -> dict:
    """Each (run, program) on the robot from ``trials`` perturbed starts: success rates, per program and in all.
    ``reach_margin`` [px]: the controller's reach rule (0 for paper-style programs, the
    perturbation's for robust ones: each program runs under the rule it was evolved for).

    The trials (:func:`robust_jobs`) go through :func:`handeye.study.trials.run_trials` in chunks of ``chunk``: on
    ``pool``'s processes (a :class:`handeye.study.experiment.RunPool`), else on ``workers`` processes of their own,
    else here (a real rig always here); with ``results_db`` each finished chunk is stored under the study
    :data:`STUDY` and a trial stored before is reloaded, not run again. The result depends on none of ``workers``,
    ``pool``, ``chunk`` or what was stored."""
    return trial_margins(scene, programs, reach_margins=(reach_margin,), rig=rig, trials=trials, seed=seed, workers=workers, semantics=semantics, pool=pool,
                         results_db=results_db, progress=progress, chunk=chunk)[0]


def trial_margins(scene: Scene, programs: list[tuple[int, str]], *, reach_margins: tuple[float, ...], rig: Rig = Rig(), trials: int = 50, seed: int = 0, workers: int = 1,
                  semantics: Semantics = DEFAULT, pool=None, results_db: Results | None = None, progress: Callable[[int, int], None] | None = None, chunk: int = CHUNK) -> list[dict]:
    """:func:`trial_programs` of the same programs under each of ``reach_margins`` (in their order), equal to it
    margin for margin, from one robot run per trial: the largest margin's, the smaller margins' trials read off it
    (paper-style programs' "paper" and "control" trials: the same programs, starts and robots, the reach rule
    aside). Each trial is stored as :func:`trial_programs` stores it (the same key), so either finds it."""
    if not reach_margins:
        raise ValueError("reach_margins: give at least one reach margin")
    for m in reach_margins:
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not 0.0 <= m < float("inf"):
            raise ValueError(f"reach_margins: {m!r} is not a finite number of pixels >= 0")
    distinct = sorted({float(m) for m in reach_margins}, reverse=True)
    starts = perturbed_starts(scene, rig, seed)
    if not starts:
        return [{"starts": 0, "programs": len(programs), "trials": 0, "successes": 0, "rate": None, "interval": [None, None], "rim_misses": 0, "reach_margin": m, "per_program": []}
                for m in reach_margins]
    jobs = robust_jobs(programs, starts, trials, seed, distinct[0], tuple(distinct[1:]))
    results = run_trials(results_db, STUDY, scene, rig, jobs, semantics=semantics, workers=workers, pool=pool, progress=progress, chunk=chunk)
    if len(distinct) == 1:
        results = [[r] for r in results]
    return [_transfer([r[distinct.index(float(m))] for r in results], programs, trials, len(starts), m) for m in reach_margins]


def _transfer(rows_all: list[dict], programs: list[tuple[int, str]], trials: int, starts: int, reach_margin: float) -> dict:
    """The success rates of :func:`trial_programs` from its trials' rows (``trials`` a program, in order)."""
    per_program = []
    for i, (run, _) in enumerate(programs):
        rows = rows_all[i * trials : (i + 1) * trials]
        skipped = sum(1 for r in rows if r.get("skipped"))
        rows = [r for r in rows if not r.get("skipped")]
        wins = sum(r["success"] for r in rows)
        per_program.append({"run": run, "trials": len(rows), "successes": wins, "rate": wins / len(rows) if rows else None,
                            "contacts_mean": float(np.mean([r.get("contacts", 0) for r in rows])) if rows else None,
                            # failures the robot's own vision saw as a reach: the fingertip stopped just off the target's rim
                            "rim_misses": sum(1 for r in rows if not r.get("reached_mm", r["success"]) and r.get("robot_reached")),
                            "skipped": skipped})
    total = sum(p["trials"] for p in per_program)
    wins = sum(p["successes"] for p in per_program)
    low, high = wilson_interval(wins, total) if total else (None, None)
    return {"starts": starts, "programs": len(programs), "trials": total, "successes": wins, "rate": wins / total if total else None,
            "interval": [low, high], "rim_misses": sum(p["rim_misses"] for p in per_program), "reach_margin": reach_margin, "per_program": per_program}
