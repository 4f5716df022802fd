"""The robust study's robot trials (perturbed starts) on the trial runner (issue 15): equal, bit for bit, to the
implementation they replace; independent of workers and chunks (tests/study/test_experiment.py); stored trial by
trial and reloaded, not run again; and the online seeds of ``reproduce`` side by side on the workers."""

import numpy as np
import pytest

from handeye.act import run_on_robot
from handeye.lab.scene import load_scene
from handeye.program import parse
from handeye.robot import RobotError
from handeye.semantics import DEFAULT, PREVIOUS
from handeye.study import trials as trials_module
from handeye.study.database import Results
from handeye.study.rig import Rig
from handeye.study.robust import STUDY, perturbed_starts, robust_jobs, trial_programs
from handeye.grading.statistics import wilson_interval
from handeye.vision import VisionError

# problem1's best solutions of paper-style GP runs 3 and 19 and of robust run 13 (seed 0, the lab's table): programs that
# succeed from some perturbed starts and fail from others
EVOLVED = [
    (3, "(if-not (if-not see? (if-or hit? (if-or (if-and e+ e+ dec? hit?) (if-or (if-not e+ w- dec?) (if-not e+ dec? inc?) hit? dec?) (if-not dec? w- e+) "
        "(if-not s- see? see?)) (if-or (if-not e+ w- dec?) (if-not e+ (if-not see? w+ dec?) inc?) hit? dec?) (if-not (if-and s+ s+ w+ out?) inc? "
        "(if-and s- dec? w- see?))) (if-not (if-and (if-not dec? w- w+) out? (if-not hit? s- s-) (if-not see? inc? s+)) (if-or see? hit? (if-and s- e+ "
        "out? (if-and see? w- e- w-)) out?) (if-or (if-not w- s- s+) out? w- hit?))) out? e-)"),
    (19, "(if-and (if-not inc? (if-or s- inc? (if-not e+ inc? out?) w+) (if-or (if-or (if-and dec? s+ (if-or s- see? s+ s+) out?) (if-or e- hit? see? s-) "
         "s+ see?) (if-not (if-or (if-not e- e+ w-) w- see? e-) s- hit?) (if-or (if-and hit? dec? s- dec?) (if-not w- see? out?) (if-and e- hit? e+ dec?) s+) "
         "(if-and (if-or s- hit? inc? s-) (if-not e- s+ dec?) (if-and out? see? s+ e-) s-))) inc? dec? s+)"),
    (13, "(if-not s- hit? (if-and see? see? (if-and out? (if-or out? (if-and (if-or (if-not inc? e- hit?) (if-and s+ out? inc? (if-not hit? see? (if-or s- "
         "(if-or e+ hit? e+ s-) w+ hit?))) (if-and s+ out? (if-and out? w- inc? hit?) (if-not hit? see? (if-or s- e+ w+ hit?))) (if-not hit? dec? (if-not out? "
         "w- e+))) s+ (if-not e+ e- (if-or hit? e+ s+ (if-or w+ e+ inc? e+))) hit?) (if-and w- s+ e- e+) hit?) (if-not see? see? e+) s+) e+))"),
]
STILL = (5, "(if-not see? hit? out?)")  # no motion terminal: the arm never moves


# -- the implementation replaced (src/handeye/study/robust.py before issue 15), kept as the reference ----------------
def _old_trials(scene, rig, run, text, starts, trials, seed, reach_margin=0.0, semantics=DEFAULT):
    program = parse(text)
    rows = []
    for t in range(trials):
        start = starts[t % len(starts)]
        robot = rig.robot(scene, seed=np.random.SeedSequence([seed, t, 19]))  # the same for every program: paired
        try:
            robot.reset(start)
        except RobotError:
            rows.append({"start": list(start), "skipped": True})
            continue
        try:
            outcome = run_on_robot(robot, program, reach_margin=reach_margin, semantics=semantics)
        except VisionError as exc:
            rows.append({"start": list(start), "success": False, "error": str(exc)})
            continue
        miss = float(np.hypot(*(robot.true_joints()[3] - np.asarray(scene.target.center))))
        success = miss <= scene.target.radius and (not semantics.strict or outcome.contacts == 0)
        rows.append({"start": list(start), "success": success, "reached_mm": miss <= scene.target.radius, "robot_reached": outcome.reached,
                     "contacts": outcome.contacts, "moves": outcome.moves, "miss_mm": round(miss, 2)})
    return rows


def _old_trial_programs(scene, programs, *, rig=Rig(), trials=50, seed=0, reach_margin=0.0, semantics=DEFAULT):
    starts = perturbed_starts(scene, rig, seed)
    results = [_old_trials(scene, rig, run, text, starts, trials, seed, reach_margin, semantics) for run, text in programs]
    per_program = []
    for (run, _), rows in zip(programs, results):
        skipped = sum(1 for r in rows if r.get("skipped"))
        rows = [r for r in rows if not r.get("skipped")]
        wins = sum(r["success"] for r in rows)
        per_program.append({"run": run, "trials": len(rows), "successes": wins, "rate": wins / len(rows) if rows else None,
                            "contacts_mean": float(np.mean([r.get("contacts", 0) for r in rows])) if rows else None,
                            "rim_misses": sum(1 for r in rows if not r.get("reached_mm", r["success"]) and r.get("robot_reached")),
                            "skipped": skipped})
    total = sum(p["trials"] for p in per_program)
    wins = sum(p["successes"] for p in per_program)
    low, high = wilson_interval(wins, total) if total else (None, None)
    return {"starts": len(starts), "programs": len(programs), "trials": total, "successes": wins, "rate": wins / total if total else None,
            "interval": [low, high], "rim_misses": sum(p["rim_misses"] for p in per_program), "reach_margin": reach_margin, "per_program": per_program}, results


def _as_old(row: dict) -> dict:
    """A trial runner's row in the replaced implementation's keys."""
    if row.get("skipped"):
        return {"start": row["start"], "skipped": True}
    if "error" in row:
        return {"start": row["start"], "success": row["success"], "error": row["error"]}
    keys = ("start", "success", "reached_mm", "robot_reached", "contacts", "moves")
    return {k: row[k] for k in keys} | {"miss_mm": round(row["miss_mm"], 2)}


@pytest.mark.parametrize("reach_margin, semantics", [(0.0, DEFAULT), (1.0, PREVIOUS)])
def test_robust_trials_equal_the_replaced_implementation_bit_for_bit(reach_margin, semantics):
    """The same trials as the per-program implementation they replace: trial for trial (start, seed, outcome) and the
    same summary, float for float, under the paper's reach rule and the strict semantics and under a margin and lenient
    ones; the programs succeed from some starts and not from others."""
    scene = load_scene("problem1")
    programs = [EVOLVED[0], EVOLVED[2], STILL]
    old, old_rows = _old_trial_programs(scene, programs, trials=8, seed=0, reach_margin=reach_margin, semantics=semantics)
    new = trial_programs(scene, programs, trials=8, seed=0, reach_margin=reach_margin, semantics=semantics)
    assert new == old
    starts = perturbed_starts(scene, seed=0)
    jobs = robust_jobs(programs, starts, 8, 0, reach_margin)
    rows = trials_module.run_trials(None, STUDY, scene, Rig(), jobs, semantics=semantics)
    assert [_as_old(r) for r in rows] == [r for per in old_rows for r in per]
    assert 0 < old["successes"] < old["trials"]


def test_robust_trials_are_stored_one_by_one_and_reloaded_not_run_again(tmp_path, monkeypatch):
    """With a results database every trial is stored (study "robust"); the same call again runs no robot; after a kill
    (here: the last chunks' rows deleted) only the missing trials run, and the result equals the uninterrupted one."""
    import sqlite3

    calls = []
    real = trials_module.run_trial
    monkeypatch.setattr(trials_module, "run_trial", lambda *a: calls.append(a[-1]) or real(*a))
    scene, path = load_scene("problem1"), tmp_path / "r.sqlite"
    programs = [EVOLVED[1], STILL]
    db = Results(path)
    first = trial_programs(scene, programs, trials=6, seed=0, reach_margin=1.0, results_db=db, chunk=4)
    assert len(calls) == 12 and len(db.trials(STUDY)) == 12
    assert trial_programs(scene, programs, trials=6, seed=0, reach_margin=1.0, results_db=db, chunk=4) == first and len(calls) == 12
    db.close()
    with sqlite3.connect(path) as raw:  # a reproduce killed after two chunks of four: eight trials kept
        keys = [k for (k,) in raw.execute("SELECT key FROM trials WHERE study=?", (STUDY,))]
        lost = [k for k in keys if json_index(k) >= 8]
        raw.executemany("DELETE FROM trials WHERE study=? AND key=?", [(STUDY, k) for k in lost])
    assert len(lost) == 4
    db = Results(path)
    again = trial_programs(scene, programs, trials=6, seed=0, reach_margin=1.0, results_db=db, chunk=4)
    assert again == first and len(calls) == 16 and {(j.run, j.index) for j in calls[12:]} == {(5, 2), (5, 3), (5, 4), (5, 5)}
    trial_programs(scene, programs, trials=6, seed=0, reach_margin=0.0, results_db=db)  # another reach rule: other trials
    assert len(calls) == 28
    db.close()


def json_index(key: str) -> int:
    """A stored trial's position among the jobs of the test above (6 trials a program, STILL second)."""
    import json

    job = json.loads(key)
    return job["index"] + (6 if job["run"] == STILL[0] else 0)


def test_online_seeds_side_by_side_equal_the_sequential_ones(tmp_path):
    """reproduce's online stage: the seeds on 2 workers (a RunPool's, or processes of their own) give the rows of the
    seeds one after the other, in seed order (the wall time aside); each is stored as the sequential stage stores it,
    and reloaded, not run again."""
    from handeye.study.experiment import RunPool
    from handeye.study.online_study import online_study
    from handeye.study.reproduce import _stored, _stored_map

    strip = lambda rows: [{k: v for k, v in r.items() if k != "seconds"} for r in rows]
    calls = [(("problem1",), {"seed": k, "rig": Rig(), "max_cycles": 2}) for k in range(2)]
    sequential_db = Results(tmp_path / "s.sqlite")
    sequential = [_stored(sequential_db, "online", online_study)(*args, **kwargs) for args, kwargs in calls]
    with RunPool([], 2) as pool:
        pooled_db = Results(tmp_path / "p.sqlite")
        pooled = _stored_map(pooled_db, "online", online_study, calls, pool=pool)
    own = _stored_map(Results(tmp_path / "o.sqlite"), "online", online_study, calls, workers=2)
    assert strip(pooled) == strip(sequential) == strip(own)
    assert [r["seed"] for r in pooled] == [0, 1]
    reloaded = _stored_map(pooled_db, "online", lambda *a, **k: pytest.fail("ran again"), calls, workers=2)
    assert reloaded == pooled
    assert _stored_map(sequential_db, "online", lambda *a, **k: pytest.fail("ran again"), calls, workers=2) == sequential  # the same stage keys
