"""Experiments: many seeded runs, the results database, resuming after a kill."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from handeye.gp.evolve import GPConfig
from handeye.study.database import DatabaseError, Results
from handeye.study.experiment import run_experiment, summarise

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "gp"))
from test_semantics import world  # noqa: E402

CONFIG = GPConfig.scaled(60, generations=4)


def synthetic():
    return world(collide=[(1, 3, 2), (2, 2, 3), (3, 2, 2)], out=[(3, 1, 2)], target=(40.0, 30.0))


def test_results_do_not_depend_on_the_number_of_workers(tmp_path):
    """Run k is seeded by (seed, k): 1 and 2 workers give the same records, run for run."""
    one = run_experiment(synthetic(), Results(tmp_path / "a.sqlite"), "x", "synthetic", runs=6, seed=3, config=CONFIG, workers=1)
    two = run_experiment(synthetic(), Results(tmp_path / "b.sqlite"), "x", "synthetic", runs=6, seed=3, config=CONFIG, workers=2)
    strip = lambda records: [{k: v for k, v in r.items() if k != "seconds"} for r in records]
    assert strip(one) == strip(two)
    assert [r["run"] for r in one] == list(range(6))


def test_robot_trials_do_not_depend_on_the_number_of_workers_or_chunks(tmp_path):
    """Trial k of run r is seeded by (seed, r, k) alone: 1 worker, 2 workers in chunks of 2 and 2 workers in chunks of 5 give
    the same rows, trial for trial, and store the same records."""
    from handeye.lab.scene import load_scene
    from handeye.study.rig import Rig
    from handeye.study.transfer import table2_jobs
    from handeye.study.trials import run_trials

    programs = [(3, "(if-not hit? (if-and see? e+ s- w-) (if-or inc? s+ w+ e-))"), (6, "(if-and see? (if-not dec? s- e+) w- (if-not out? w+ e-))"), (7, "(if-or see? s- w+ e-)")]
    jobs = table2_jobs(programs, trials=4, seed=3)
    scene = load_scene("problem1")
    one = run_trials(Results(tmp_path / "a.sqlite"), "table2", scene, Rig(), jobs, workers=1)
    two = run_trials(Results(tmp_path / "b.sqlite"), "table2", scene, Rig(), jobs, workers=2, chunk=2)
    five = run_trials(None, "table2", scene, Rig(), jobs, workers=2, chunk=5)
    assert one == two == five
    assert [(r["run"], r["index"]) for r in one] == [(j.run, j.index) for j in jobs]
    assert Results(tmp_path / "a.sqlite").trials("table2") == Results(tmp_path / "b.sqlite").trials("table2")


def test_robust_trials_do_not_depend_on_the_number_of_workers_or_chunks(tmp_path):
    """The robust study's trials (perturbed starts, issue 15): 1 worker, 2 workers of their own in chunks of 3, and a
    RunPool's 2 workers in chunks of 7 (as reproduce runs them) give the same result and store the same trials."""
    from handeye.lab.scene import load_scene
    from handeye.study.experiment import RunPool
    from handeye.study.robust import STUDY, trial_programs

    from test_robust_trials import EVOLVED  # evolved programs of problem1 that succeed from some starts

    programs = [EVOLVED[0], (7, "(if-or see? s- w+ e-)"), EVOLVED[2]]
    scene = load_scene("problem1")
    run = lambda db, **kwargs: trial_programs(scene, programs, trials=5, seed=3, reach_margin=1.0, results_db=db, **kwargs)
    one = run(Results(tmp_path / "a.sqlite"), workers=1)
    two = run(Results(tmp_path / "b.sqlite"), workers=2, chunk=3)
    with RunPool([], 2) as pool:
        seven = run(Results(tmp_path / "c.sqlite"), pool=pool, chunk=7)
    assert one == two == seven
    assert one["trials"] + sum(p["skipped"] for p in one["per_program"]) == 15 and 0 < one["successes"] < one["trials"]
    stored = [Results(tmp_path / f"{k}.sqlite").trials(STUDY) for k in "abc"]
    assert len(stored[0]) == 15 and stored[0] == stored[1] == stored[2]


def test_shared_robust_trials_do_not_depend_on_the_number_of_workers_or_chunks(tmp_path):
    """The paper and control trials read off one run each (robust.trial_margins): 1 worker and 2 workers of their own
    in chunks of 3 give the same results and store the same rows, the rows of the two margins run apart."""
    from handeye.lab.scene import load_scene
    from handeye.study.robust import STUDY, trial_margins, trial_programs

    from test_robust_trials import EVOLVED

    programs = [EVOLVED[0], (7, "(if-or see? s- w+ e-)")]
    scene = load_scene("problem1")
    run = lambda db, **kwargs: trial_margins(scene, programs, reach_margins=(0.0, 1.0), trials=4, seed=3, results_db=db, **kwargs)
    one = run(Results(tmp_path / "a.sqlite"), workers=1)
    two = run(Results(tmp_path / "b.sqlite"), workers=2, chunk=3)
    assert one == two
    apart = Results(tmp_path / "c.sqlite")
    assert [trial_programs(scene, programs, trials=4, seed=3, reach_margin=m, results_db=apart) for m in (0.0, 1.0)] == one
    stored = [Results(tmp_path / f"{k}.sqlite").trials(STUDY) for k in "abc"]
    assert len(stored[0]) == 16 and stored[0] == stored[1] == stored[2]


def test_finished_runs_are_not_redone(tmp_path):
    """A second experiment on the same database runs only the missing runs and returns all of them."""
    results = Results(tmp_path / "r.sqlite")
    first = run_experiment(synthetic(), results, "x", "synthetic", runs=3, seed=1, config=CONFIG)
    seen = []
    more = run_experiment(synthetic(), results, "x", "synthetic", runs=5, seed=1, config=CONFIG, progress=lambda d, t: seen.append(d))
    assert seen[0] == 3 and seen[-1] == 5
    assert more[:3] == first


def test_summary_counts_and_effort(tmp_path):
    """The summary has the issue's keys and agrees with the runs."""
    records = run_experiment(synthetic(), Results(tmp_path / "r.sqlite"), "x", "synthetic", runs=5, seed=2, config=CONFIG)
    summary = summarise(records, CONFIG)
    assert {"runs", "solved", "p_success", "effort", "best_programs"} <= set(summary)
    assert summary["runs"] == 5 and len(summary["p_success"]) == CONFIG.generations
    assert summary["solved"] == sum(r["solved_generation"] is not None for r in records)
    assert {"paper", "koza"} == set(summary["effort"])


def test_a_second_seed_or_setting_is_a_second_experiment(tmp_path):
    """One database holds many experiments: another seed, configuration, semantics or method under the same name
    is an experiment of its own; the first keeps its runs, and the same settings again find the first."""
    from handeye.semantics import PREVIOUS

    results = Results(tmp_path / "r.sqlite")
    first = run_experiment(synthetic(), results, "x", "synthetic", runs=2, seed=1, config=CONFIG)
    second = run_experiment(synthetic(), results, "x", "synthetic", runs=3, seed=2, config=CONFIG)
    run_experiment(synthetic(), results, "x", "synthetic", runs=2, seed=1, config=CONFIG, semantics=PREVIOUS)
    run_experiment(synthetic(), results, "x", "synthetic", runs=2, seed=1, config=CONFIG, method="random")
    listing = results.experiments()
    assert [(e["id"], e["seed"], e["runs"], e["method"]) for e in listing] == [(1, 1, 2, "gp"), (2, 2, 3, "gp"), (3, 1, 2, "gp"), (4, 1, 2, "random")]
    assert listing[2]["semantics"] == PREVIOUS.to_json()
    assert len({e["digest"] for e in listing}) == 4
    again = run_experiment(synthetic(), results, "x", "synthetic", runs=2, seed=1, config=CONFIG)
    assert again == first and len(second) == 3


def test_extending_an_experiment_keeps_its_runs_and_equals_a_fresh_one(tmp_path):
    """--runs 6 after --runs 3 runs only 3..5; the 6 equal those of an experiment run at 6 from the start."""
    results = Results(tmp_path / "r.sqlite")
    run_experiment(synthetic(), results, "x", "synthetic", runs=3, seed=4, config=CONFIG)
    seen = []
    extended = run_experiment(synthetic(), results, "x", "synthetic", runs=6, seed=4, config=CONFIG, progress=lambda d, t: seen.append(d))
    fresh = run_experiment(synthetic(), Results(tmp_path / "fresh.sqlite"), "x", "synthetic", runs=6, seed=4, config=CONFIG, workers=2)
    strip = lambda records: [{k: v for k, v in r.items() if k != "seconds"} for r in records]
    assert seen[0] == 3 and strip(extended) == strip(fresh)
    assert len(results.experiments()) == 1


def test_foreign_corrupt_and_future_databases_are_refused(tmp_path):
    """An unrelated SQLite file, a corrupt file and a database of another schema version are refused with their names."""
    foreign = tmp_path / "foreign.sqlite"
    with sqlite3.connect(foreign) as db:
        db.execute("CREATE TABLE customers (name TEXT)")
    with pytest.raises(DatabaseError, match="not a handeye results database"):
        Results(foreign)
    corrupt = tmp_path / "corrupt.sqlite"
    corrupt.write_bytes(b"this is not sqlite at all" * 100)
    with pytest.raises(DatabaseError, match="corrupt.sqlite"):
        Results(corrupt)
    future = tmp_path / "future.sqlite"
    Results(future).close()
    with sqlite3.connect(future) as db:
        db.execute("UPDATE meta SET value='99' WHERE key='schema'")
    with pytest.raises(DatabaseError, match="schema 99"):
        Results(future)


def cli(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "handeye.cli", *map(str, args)], capture_output=True, text=True, **kwargs)


def test_resume_after_kill_gives_the_uninterrupted_results(lab_table, tmp_path):
    """kill -9 of a running `handeye experiment`, then the same command again: the finished runs stay, the rest are done,
    and the results equal those of an uninterrupted experiment with the same seed."""
    _, table = lab_table
    args = ["experiment", "problem2", "--table", table, "--runs", 16, "--seed", 5, "--population", 200, "--workers", 2, "--json"]
    clean = cli(*args, "--out", tmp_path / "clean")
    assert clean.returncode == 0, clean.stderr
    killed_dir = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "handeye.cli", *map(str, args), "--out", killed_dir], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    database = killed_dir / "results.sqlite"
    deadline = time.time() + 120
    finished = 0
    while time.time() < deadline and process.poll() is None:
        time.sleep(0.2)
        if database.exists():
            try:
                with sqlite3.connect(database, timeout=1) as db:
                    finished = db.execute("SELECT count(*) FROM runs").fetchone()[0]
            except sqlite3.OperationalError:
                continue
            if finished >= 3:
                break
    assert process.poll() is None, "the experiment finished before it could be killed"
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    with sqlite3.connect(database) as db:
        kept = db.execute("SELECT count(*) FROM runs").fetchone()[0]
    assert 3 <= kept < 16
    again = cli(*args, "--out", killed_dir)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout) == json.loads(clean.stdout)


def test_experiment_cli_bad_folder(lab_table, tmp_path):
    """An output folder that cannot be written, or that holds another program's database: exit 2, a message, nothing lost."""
    _, table = lab_table
    blocker = tmp_path / "file"
    blocker.write_text("keep me")
    done = cli("experiment", "problem1", "--table", table, "--runs", 1, "--out", blocker / "sub")
    assert done.returncode == 2 and f"{blocker}: is a file, not a folder" in done.stderr and "Traceback" not in done.stderr
    assert blocker.read_text() == "keep me"
    other = tmp_path / "other"
    other.mkdir()
    with sqlite3.connect(other / "results.sqlite") as db:
        db.execute("CREATE TABLE mine (x)")
    done = cli("experiment", "problem1", "--table", table, "--runs", 1, "--out", other)
    assert done.returncode == 2 and "not a handeye results database" in done.stderr
    with sqlite3.connect(other / "results.sqlite") as db:
        assert db.execute("SELECT name FROM sqlite_master").fetchall() == [("mine",)]
    assert blocker.read_text() == "keep me"


def test_dask_gives_the_same_results_as_local_workers(tmp_path):
    """Runs sent to a Dask LocalCluster equal those of local worker processes, run for run."""
    from distributed import Client, LocalCluster

    local = run_experiment(synthetic(), Results(tmp_path / "local.sqlite"), "x", "synthetic", runs=5, seed=9, config=CONFIG, workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
        remote = run_experiment(synthetic(), Results(tmp_path / "dask.sqlite"), "x", "synthetic", runs=5, seed=9, config=CONFIG, dask=client)
    strip = lambda records: [{k: v for k, v in r.items() if k != "seconds"} for r in records]
    assert strip(local) == strip(remote)


def test_experiment_cli_on_dask_equals_local(lab_table, tmp_path):
    """`handeye experiment --dask ADDRESS` against a LocalCluster prints the same JSON as the local run with the same seed."""
    from distributed import LocalCluster

    _, table = lab_table
    args = ["experiment", "problem2", "--table", table, "--runs", 4, "--seed", 2, "--population", 100, "--json"]
    local = cli(*args, "--out", tmp_path / "local")
    assert local.returncode == 0, local.stderr
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = cli(*args, "--out", tmp_path / "dask", "--dask", cluster.scheduler_address)
    assert remote.returncode == 0, remote.stderr
    assert json.loads(remote.stdout) == json.loads(local.stdout)


def test_runs_from_another_world_are_not_mixed_in(tmp_path):
    """Resuming an experiment on a database made in another simulated world (another table or image) is refused."""
    from dataclasses import replace

    results = Results(tmp_path / "r.sqlite")
    run_experiment(synthetic(), results, "x", "synthetic", runs=2, seed=1, config=CONFIG)
    other = replace(synthetic(), source_hash="another-world")
    with pytest.raises(DatabaseError, match="another simulated world"):
        run_experiment(other, results, "x", "synthetic", runs=3, seed=1, config=CONFIG)
    assert results.experiments()[0]["runs"] == 2
