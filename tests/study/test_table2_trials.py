"""Table 2 on repeated robot trials (issue 13, section 2): K trials a program on fresh robots, reliable programs,
Wilson and Newcombe intervals, trials kept in the results database and reloaded, not redone."""

import json

import pytest

from handeye.lab.scene import load_scene
from handeye.study import trials as trials_module
from handeye.study.database import Results
from handeye.study.rig import Rig
from handeye.grading.statistics import wilson_interval
from handeye.study.transfer import summarise_trials, table2_jobs, transfer
from handeye.study.trials import TrialJob, reliable_threshold, run_trials
from handeye.grading.verdicts import _table2_finding

# two short hand-written programs (a trial of each takes a few milliseconds)
PROGRAMS = [(3, "(if-not hit? (if-and see? e+ s- w-) (if-or inc? s+ w+ e-))"), (6, "(if-and see? (if-not dec? s- e+) w- (if-not out? w+ e-))")]


def _rows(successes: list[int], trials: int) -> list[dict]:
    """Made-up trial rows: program i succeeds in its first successes[i] trials."""
    return [{"run": i, "index": k, "success": k < wins, "contacts": 0} for i, wins in enumerate(successes) for k in range(trials)]


@pytest.mark.parametrize("trials, need", [(1, 1), (2, 2), (10, 10), (19, 19), (20, 19), (40, 38), (100, 95)])
def test_reliable_means_at_least_95_percent_of_the_trials(trials, need):
    """ceil(0.95 K): 19 of 20 (the closest reading of the paper's "successfully run"), 38 of 40, every trial of 10 or fewer."""
    assert reliable_threshold(trials) == need


def test_the_reliable_threshold_at_18_19_and_20_of_20():
    """18 of 20 is not reliable, 19 and 20 are; the shares and Wilson intervals, per program and overall, by hand."""
    programs = [(0, "s+"), (1, "s-"), (2, "e+")]
    out = summarise_trials(programs, _rows([18, 19, 20], 20), 20)
    assert [p["trials"] for p in out["per_program"]] == [20, 20, 20]
    assert [p["successes"] for p in out["per_program"]] == [18, 19, 20]
    assert [p["reliable"] for p in out["per_program"]] == [False, True, True]
    assert out["per_program"][2]["rate"] == 1.0 and out["per_program"][2]["interval"] == pytest.approx(list(wilson_interval(20, 20)))
    assert out["per_program"][2]["interval"][1] == pytest.approx(1.0) and out["per_program"][2]["interval"][0] == pytest.approx(0.8389, abs=1e-4)
    assert (out["programs"], out["reliable"], out["reliable_threshold"], out["trials_per_program"]) == (3, 2, 19, 20)
    assert out["reliable_rate"] == pytest.approx(2 / 3) and out["reliable_interval"] == pytest.approx(list(wilson_interval(2, 3)))
    assert (out["trials"], out["successes"]) == (60, 57) and out["rate"] == pytest.approx(0.95)
    assert out["interval"] == pytest.approx(list(wilson_interval(57, 60)))


def test_a_program_that_always_succeeds_is_reliable_and_one_that_never_does_is_not():
    out = summarise_trials([(4, "s+"), (5, "s-")], _rows([20, 0], 20), 20)
    assert [(p["run"], p["successes"], p["reliable"]) for p in out["per_program"]] == [(4, 20, True), (5, 0, False)]
    assert out["reliable"] == 1 and out["successes"] == 20 and out["rate"] == 0.5


def test_trial_seeds_depend_on_seed_run_and_trial_alone():
    """Trial k of run r: robot seed (seed, r, k, 7), from the scene's start; only trial 0 is filmed."""
    jobs = table2_jobs(PROGRAMS, trials=3, seed=5)
    assert [(j.run, j.index, j.seed, j.start, j.film) for j in jobs] == [
        (r, k, (5, r, k, 7), None, k == 0) for r, _ in PROGRAMS for k in range(3)]
    assert table2_jobs(PROGRAMS[1:], trials=3, seed=5) == jobs[3:]  # another program's presence changes nothing


def test_trials_are_deterministic_by_seed():
    scene = load_scene("problem1")
    once = transfer(scene, PROGRAMS, Rig(), seed=2, trials=3)
    again = transfer(scene, PROGRAMS, Rig(), seed=2, trials=3)
    assert once == again
    assert [p["trials"] for p in once["per_program"]] == [3, 3]
    assert once["per_program"][0]["film"]["frames"] and "film" not in once["per_program"][0]["first"]


def test_stored_trials_are_reloaded_not_run_again(tmp_path, monkeypatch):
    """A second call on the same database runs no robot; a call with more programs runs only the new ones' trials;
    another setting (the seed, the reach margin) is another trial."""
    calls = []
    real = trials_module.run_trial
    monkeypatch.setattr(trials_module, "run_trial", lambda *a: calls.append(a[-1]) or real(*a))
    scene, db = load_scene("problem1"), Results(tmp_path / "r.sqlite")
    first = transfer(scene, PROGRAMS[:1], Rig(), seed=0, trials=4, results=db)
    assert len(calls) == 4
    assert transfer(scene, PROGRAMS[:1], Rig(), seed=0, trials=4, results=db) == first and len(calls) == 4
    both = transfer(scene, PROGRAMS, Rig(), seed=0, trials=4, results=db)
    assert len(calls) == 8 and {j.run for j in calls[4:]} == {6} and both["per_program"][0] == first["per_program"][0]
    transfer(scene, PROGRAMS[:1], Rig(), seed=1, trials=4, results=db)
    assert len(calls) == 12
    run_trials(db, "table2", scene, Rig(), [TrialJob(3, 0, PROGRAMS[0][1], (0, 3, 0, 7), reach_margin=2.0)])
    assert len(calls) == 13
    assert len(db.trials("table2")) == 13
    db.close()


def test_verdict_on_reliable_programs_with_newcombe_and_inconclusive_where_it_spans_0():
    def problems(table, model, n=20):
        summary = lambda wins: summarise_trials([(i, "s+") for i in range(n)], _rows(wins, 20), 20)
        return {"problem1": {"transfer": {"table": summary(table), "model": summary(model)}}}

    clear = _table2_finding(problems([20] * 20, [0] * 20))[0]
    assert clear["verdict"] == "holds" and "reliable programs (at least 19 of 20 trials succeed) 20 of 20 against 0 of 20" in clear["ours"]
    close = _table2_finding(problems([20] * 11 + [0] * 9, [20] * 9 + [0] * 11))[0]
    assert close["verdict"] == "inconclusive" and "Newcombe" in close["test"]
    # 18 of 20 trials in every table program: 90% of the trials, but no reliable program
    worse = _table2_finding(problems([18] * 20, [20] * 20))[0]
    assert worse["verdict"] == "does not hold" and "360 of 400 trials (90%)" in worse["ours"]


def test_table2_block_reads_the_new_rows():
    from handeye.presentation.markdown import blocks
    from handeye.presentation.report import _table2_row

    summary = lambda wins: summarise_trials([(i, "s+") for i in range(len(wins))], _rows(wins, 20), 20)
    row = _table2_row("problem1", {"table": summary([20, 19, 0]), "model": summary([18, 0])})
    assert (row["table_reliable"], row["table_n"], row["table_trials"], row["table_trial_successes"], row["model_reliable"]) == (2, 3, 60, 39, 0)
    text = blocks({"problems": {"problem1": {}}, "table2": [row]})["table2"]
    assert "20 trials a program" in text and "2 / 3: 67%" in text and "65% of 60" in text and "0 / 2: 0%" in text


def test_table2_trials_0_is_refused(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from handeye.cli import app

    monkeypatch.setattr("handeye.study.rig.table_for", lambda *a, **k: (_ for _ in ()).throw(AssertionError("reached the table")))
    done = CliRunner().invoke(app, ["reproduce", "--out", str(tmp_path / "r"), "--table2-trials", "0"])
    assert done.exit_code == 2 and "--table2-trials" in done.stderr
    assert not (tmp_path / "r").exists()
    from handeye.study.reproduce import ReproduceError, ReproduceSettings

    with pytest.raises(ReproduceError, match="table2_trials"):
        ReproduceSettings(table2_trials=0)
    with pytest.raises(ValueError, match="trials"):
        transfer(load_scene("problem1"), PROGRAMS, trials=0)


def test_a_finished_stage_is_reloaded_and_other_settings_run_again(tmp_path):
    """reproduce's stored stages: computed once, reloaded as JSON (numpy's scalars as plain numbers), keyed by their settings;
    a stored function keys on its arguments but for ``workers``."""
    import numpy as np

    from handeye.study.reproduce import _stage, _stored

    db, calls = Results(tmp_path / "r.sqlite"), []
    compute = lambda: calls.append(1) or {"moves": np.int64(7), "rate": np.float64(0.5), "path": np.arange(3)}
    first = _stage(db, "online", {"scene": "problem1", "seed": 0}, compute)
    assert first == {"moves": 7, "rate": 0.5, "path": [0, 1, 2]} and type(first["moves"]) is int
    assert _stage(db, "online", {"scene": "problem1", "seed": 0}, compute) == first and len(calls) == 1
    _stage(db, "online", {"scene": "problem1", "seed": 1}, compute)
    _stage(db, "planners", {"scene": "problem1", "seed": 0}, compute)
    assert len(calls) == 3
    stored = _stored(db, "robust transfer", lambda scene, programs, *, rig, seed, workers: calls.append(workers) or {"seed": seed, "programs": programs})
    scene = load_scene("problem1")
    assert stored(scene, [(3, "s+")], rig=Rig(), seed=0, workers=1) == {"seed": 0, "programs": [[3, "s+"]]}
    assert stored(scene, [(3, "s+")], rig=Rig(), seed=0, workers=2) == {"seed": 0, "programs": [[3, "s+"]]} and calls[3:] == [1]
    stored(scene, [(3, "s+")], rig=Rig(), seed=1, workers=2)
    stored(load_scene("problem2"), [(3, "s+")], rig=Rig(), seed=0, workers=2)
    assert calls[3:] == [1, 2, 2]
    db.close()


INTERRUPT_SCRIPT = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal's foreground (a background shell starts us with SIGINT ignored)
from handeye.lab.scene import load_scene
from handeye.study.database import Results
from handeye.study.rig import Rig
from handeye.study.transfer import table2_jobs
from handeye.study.trials import TrialsInterrupted, run_trials

if __name__ == "__main__":
    jobs = table2_jobs({programs!r}, trials=200, seed=0)
    try:
        run_trials(Results({db!r}), "table2", load_scene("problem1"), Rig(), jobs, workers=2,
                   progress=lambda d, t: print("progress", d, flush=True) if d else None)
    except TrialsInterrupted as exc:
        print(exc, flush=True)
        sys.exit(130)
"""


def test_ctrl_c_during_robot_trials_stops_the_workers_and_keeps_whole_chunks(tmp_path):
    """SIGINT while trials run on 2 workers: exit 130, no traceback, the message names the trials saved, and those are in
    the database, in whole chunks of 10."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script, db = tmp_path / "interrupt.py", tmp_path / "r.sqlite"
    script.write_text(INTERRUPT_SCRIPT.format(programs=PROGRAMS, db=str(db)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline, line = time.time() + 120, ""
    while time.time() < deadline and not line.startswith("progress"):
        line = proc.stdout.readline()
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    message = [m for m in out.splitlines() if m.startswith("interrupted:")]
    assert message and "robot trials saved; run the same command again to go on" in message[0]
    saved = int(message[0].split()[1])
    assert 10 <= saved < 400 and saved % 10 == 0 and len(Results(db).trials("table2")) == saved
