"""Robot trials: programs run on fresh lab robots, over worker processes, kept
in the results database.

A trial is one program run once on a fresh robot of the rig, seeded by its
own ``seed`` (the robot's servo noise and lighting), from the scene's initial
pose or a given start, under a reach margin and the simulator's semantics,
graded by ground truth (the real fingertip within the target's radius when
the program stops and, under strict semantics, no step refused by contact).

A job may stand for several trials that differ only in the reach margin
(``also_margins``, smaller than its ``reach_margin``): one robot run, the
smaller margins' runs read off it (:func:`handeye.act.run_on_robot`'s
``watch``), each graded by ground truth at its own stop. Each row is the row
the job of that margin alone (:meth:`TrialJob.separate_jobs`) would give, and
is stored under that job's key, so it is found whichever way it was run.

A trial's result depends on its job alone (scene, rig, semantics, program,
start, seed, reach margin), never on which worker ran it, how the trials were
chunked or in which order they finished: :func:`run_trials` gives the same
rows on 1 worker as on 2 (tested). Trials go to the workers in chunks of
:data:`CHUNK` (a :class:`handeye.study.experiment.RunPool`'s processes when
given one, else a pool of their own); each finished chunk is written to the
database's ``trials`` table in one transaction, under a key naming all that
the trial depends on (and a digest of the code that runs it), so a run
started again reloads the trials it finished instead of running them again.
Ctrl-C stops the workers, keeps the finished chunks, and raises
:class:`TrialsInterrupted`.
"""

from __future__ import annotations

import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from handeye.act import watch_margins
from handeye.lab.scene import Scene
from handeye.processes import spawn_context
from handeye.program import parse
from handeye.robot import RobotError
from handeye.semantics import DEFAULT, Semantics
from handeye.study.database import Results
from handeye.study.experiment import Interrupted, _init_worker, drain
from handeye.study.rig import Rig
from handeye.vision import VisionError

CHUNK = 10  # trials per task


class TrialsInterrupted(Interrupted):
    """Ctrl-C during robot trials: the workers are stopped; ``saved`` of ``total`` trials are in the database."""

    def __init__(self, saved: int, total: int):
        super().__init__(saved, total)
        self.args = (f"interrupted: {saved} of {total} robot trials saved; run the same command again to go on",)


@dataclass(frozen=True)
class TrialJob:
    """One trial: ``program`` (its text) on a fresh robot seeded by ``SeedSequence(seed)``.

    ``run``: the run the program came from (a label); ``index``: the trial's
    index among the program's trials; ``start``: the pose the robot is reset
    to first (``None``: it stays at the scene's initial pose); ``film``: keep
    where the real arm went after every step (for the viewer); ``also_margins``:
    smaller reach margins [px] whose trials are read off this one's run (the
    same trial but for the margin: one row each, see :func:`run_trial`)."""

    run: int
    index: int
    program: str
    seed: tuple[int, ...]
    start: tuple[float, float, float] | None = None
    reach_margin: float = 0.0
    film: bool = False
    also_margins: tuple[float, ...] = ()

    def __post_init__(self):
        if self.also_margins != ():
            object.__setattr__(self, "also_margins", watch_margins(self.also_margins, self.reach_margin))  # distinct, finite, >= 0, below reach_margin
            if self.film:
                raise ValueError("a filmed trial cannot also stand for the trials of other reach margins (also_margins)")

    @property
    def margins(self) -> tuple[float, ...]:
        """The reach margins of the trials this job stands for: its own, then ``also_margins``."""
        return (self.reach_margin, *self.also_margins)

    def separate_jobs(self) -> tuple["TrialJob", ...]:
        """The jobs of the trials this job stands for, one a margin (in :attr:`margins`' order): their rows are this job's."""
        if not self.also_margins:
            return (self,)
        return (replace(self, also_margins=()), *(replace(self, reach_margin=m, also_margins=()) for m in self.also_margins))

    def key(self, context: str) -> str:
        fields = {"context": context, "run": self.run, "index": self.index, "program": self.program, "seed": list(self.seed),
                  "start": None if self.start is None else [float(a) for a in self.start], "reach_margin": float(self.reach_margin), "film": self.film}
        if self.also_margins:  # only then: a job without keeps the key it always had
            fields["also_margins"] = [float(m) for m in self.also_margins]
        return json.dumps(fields, sort_keys=True)


def context_digest(scene: Scene, rig: Rig, semantics: Semantics) -> str:
    """A digest of what every trial of a batch shares: the scene, the rig (its arm, camera and the code that models them),
    the semantics, and the code that runs and grades a program on the robot."""
    from handeye import act, program, robot
    from handeye.files import code_digest
    from handeye.presentation import playback

    described = scene.to_toml() if hasattr(scene, "to_toml") else repr(scene)  # a real rig's bench (a frozen dataclass) has no TOML
    blob = {"scene": described, "rig": _rig_description(rig, scene), "semantics": semantics.to_json(), "code": code_digest(act, program, robot, playback)}
    blob["trials"] = code_digest(sys.modules[__name__])
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _rig_description(rig: Rig, scene: Scene) -> dict:
    try:
        return rig.description(scene)
    except Exception:  # a rig that cannot describe itself: its type
        return {"rig": type(rig).__name__}


def run_trial(scene: Scene, rig: Rig, semantics: Semantics, job: TrialJob) -> dict | list[dict]:
    """One trial as a plain record (what the database stores); for a job with ``also_margins``, the records of
    :meth:`TrialJob.separate_jobs`, in order, from one robot run: each equal to :func:`run_trial` of that job
    (a smaller margin's run stops no later, and is graded by ground truth at that moment)."""
    from handeye.act import run_on_robot
    from handeye.presentation.playback import robot_film

    robot = rig.robot(scene, seed=np.random.SeedSequence(list(job.seed)))
    if job.start is not None:
        try:
            robot.reset(job.start)
        except RobotError:  # a start that grazes an obstacle with this robot's servo error: no trial of the program
            skipped = lambda: {"run": job.run, "index": job.index, "start": list(job.start), "skipped": True}
            return [skipped() for _ in job.margins] if job.also_margins else skipped()
    program = parse(job.program)
    base: dict = {"run": job.run, "index": job.index}
    if job.start is not None:
        base["start"] = list(job.start)
    failed = lambda exc: base | {"success": False, "robot_reached": False, "error": str(exc)}
    if job.also_margins:
        rows: dict[float, dict] = {}
        keep = lambda margin, outcome: rows.__setitem__(margin, base | _graded(scene, rig, semantics, robot, outcome))  # at that margin's stop
        try:
            outcome, _ = run_on_robot(robot, program, reach_margin=job.reach_margin, semantics=semantics, watch=job.also_margins, on_watch=keep)
        except VisionError as exc:  # the margins whose runs had stopped keep their rows
            return [rows[m] if m in rows else failed(exc) for m in job.margins]
        rows[job.reach_margin] = base | _graded(scene, rig, semantics, robot, outcome)
        return [rows[m] for m in job.margins]
    row = dict(base)
    try:
        if job.film:
            outcome, film = robot_film(robot, program, reach_margin=job.reach_margin, semantics=semantics)
            row["film"] = film.to_json()
        else:
            outcome = run_on_robot(robot, program, reach_margin=job.reach_margin, semantics=semantics)
    except VisionError as exc:
        return failed(exc)
    row |= _graded(scene, rig, semantics, robot, outcome)
    if job.film:
        row["trajectory"] = [list(p) for p in outcome.trajectory]
    return row


def _graded(scene: Scene, rig: Rig, semantics: Semantics, robot, outcome) -> dict:
    """A run's outcome and its grade, the robot standing where the run stopped."""
    clean = not semantics.strict or outcome.contacts == 0
    row = {"robot_reached": outcome.reached, "dead": outcome.dead, "evaluations": outcome.evaluations, "moves": outcome.moves, "contacts": outcome.contacts}
    if not rig.ground_truth:  # a real rig: no tape measure, only what its own vision saw
        row |= {"success": bool(outcome.reached and clean), "graded": "vision (no ground truth on a real rig)", "final_distance_px": outcome.final_distance}
    else:
        miss = float(np.hypot(*(robot.true_joints()[3] - np.asarray(scene.target.center))))
        row |= {"success": bool(miss <= scene.target.radius and clean), "reached_mm": miss <= scene.target.radius, "miss_mm": miss}
    return row


def _run_chunk(scene: Scene, rig: Rig, semantics: Semantics, jobs: list[TrialJob]) -> list[dict]:
    return [run_trial(scene, rig, semantics, job) for job in jobs]


def run_trials(
    results: Results | None,
    study: str,
    scene: Scene,
    rig: Rig,
    jobs: list[TrialJob],
    *,
    semantics: Semantics = DEFAULT,
    workers: int = 1,
    pool=None,
    progress: Callable[[int, int], None] | None = None,
    chunk: int = CHUNK,
) -> list[dict]:
    """The rows of ``jobs``, in their order: the trials stored in ``results`` under ``study`` reloaded, the others run
    (on ``pool``'s processes, else on ``workers`` processes of its own, else here when 1) and stored chunk by chunk.
    A job with ``also_margins`` has a list of rows, one for each of its :meth:`TrialJob.separate_jobs`, each stored
    under that job's key; when only some of them are stored, only the others' trials run (one run for them all)."""
    if rig.max_workers is not None:  # a real rig is one arm, held by this process
        pool, workers = None, 1
    context = context_digest(scene, rig, semantics)
    keys = [[alone.key(context) for alone in job.separate_jobs()] for job in jobs]
    stored = results.trials(study) if results is not None else {}
    rows: list[list[dict | None]] = [[stored.get(k) for k in ks] for ks in keys]
    todo = [i for i, found in enumerate(rows) if any(row is None for row in found)]
    runs = {i: _missing(jobs[i], rows[i]) for i in todo}  # for each: the job to run, and which of the rows its rows fill
    total, done = sum(len(ks) for ks in keys), sum(row is not None for found in rows for row in found)
    if progress:
        progress(done, total)
    chunks = [todo[i : i + chunk] for i in range(0, len(todo), chunk)]

    def keep(indices: list[int], batch: list) -> None:
        nonlocal done
        batch = json.loads(json.dumps(batch))  # as the database gives it back: a resumed run's rows equal an uninterrupted one's
        items = []
        for i, result in zip(indices, batch):
            for slot, row in zip(runs[i][1], result if isinstance(result, list) else [result]):
                rows[i][slot] = row
                items.append((keys[i][slot], row))
        if results is not None:
            results.add_trials(study, items)
        done += len(items)
        if progress:
            progress(done, total)

    try:
        if chunks and pool is None and workers <= 1:
            for indices in chunks:
                keep(indices, _run_chunk(scene, rig, semantics, [runs[i][0] for i in indices]))
        elif chunks:
            own = pool is None
            active = _TrialPool(workers) if own else pool
            drain(active, own, lambda: {active.call(_run_chunk, scene, rig, semantics, [runs[i][0] for i in indices]): indices for indices in chunks}, keep)
    except KeyboardInterrupt:
        raise TrialsInterrupted(sum(row is not None for found in rows for row in found), total) from None
    return [found if job.also_margins else found[0] for job, found in zip(jobs, rows)]  # type: ignore[misc]


def _missing(job: TrialJob, found: list[dict | None]) -> tuple[TrialJob, list[int]]:
    """The job that runs the trials of ``job`` not in ``found`` (all of them: ``job`` itself), and for each of its
    rows the index of its margin in ``job.margins``."""
    margins = list(job.margins)
    missing = [m for m, row in zip(margins, found) if row is None]
    if len(missing) < len(margins):
        top = max(missing)  # the largest margin's trial runs; the smaller ones are read off it
        job = replace(job, reach_margin=top, also_margins=tuple(m for m in missing if m != top))
    return job, [margins.index(m) for m in job.margins]


class _TrialPool:
    """Spawned worker processes for trials alone (when no :class:`RunPool` is at hand); stopped as a RunPool is."""

    def __init__(self, workers: int):
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=spawn_context(), initializer=_init_worker, initargs=([],))

    def call(self, fn, *args):
        return self._pool.submit(fn, *args)

    def stop(self) -> None:
        from handeye.study.experiment import RunPool

        RunPool.stop(self)  # type: ignore[arg-type]

    def close(self) -> None:
        self._pool.shutdown(wait=True)


def reliable_threshold(trials: int) -> int:
    """Successes a program needs in ``trials`` trials to count as one that runs successfully: at least 95% of them,
    ceil(0.95 K) (19 of 20, the closest reading of the paper's "successfully run" that still allows a rare slip)."""
    return -(-95 * trials // 100)
