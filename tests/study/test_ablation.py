"""Random search at GP's cost, the ablation, the results listing, and the database's migration and integrity checks."""

import json
import os
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

from handeye.gp.evolve import GPConfig, evolve
from handeye.gp.random_search import random_search
from handeye.semantics import DEFAULT, PREVIOUS, VARIANTS, Semantics, SemanticsError, parse_semantics
from handeye.simulator.execute import Simulator
from handeye.study.ablation import ablate, random_semantics
from handeye.study.database import DatabaseError, Results
from handeye.study.experiment import run_experiment

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "gp"))
from test_semantics import world  # noqa: E402

CONFIG = GPConfig.scaled(60, generations=4)


def synthetic(**kwargs):
    return world(collide=[(1, 3, 2), (2, 2, 3), (3, 2, 2)], out=[(3, 1, 2)], target=(40.0, 30.0), **kwargs)


def test_random_search_block_0_is_gps_generation_0():
    """With the same seed, random search's first block is GP's initial population: the same best cost and solutions."""
    sim = Simulator(synthetic())
    for seed in range(5):
        gp = evolve(sim, CONFIG, seed=seed)
        rs = random_search(sim, CONFIG, seed=seed)
        assert gp.generations[0] == rs.generations[0]
        assert (gp.solved_generation == 0) == (rs.solved_generation == 0)
        assert len(rs.generations) == CONFIG.generations


def test_random_search_is_deterministic_and_counts_blocks():
    """The same seed gives the same run; solved_generation is the first block with a solution; the best program is the lowest cost seen."""
    sim = Simulator(synthetic())
    a, b = random_search(sim, CONFIG, seed=7), random_search(sim, CONFIG, seed=7)
    assert a.to_json() == b.to_json()
    first = next((g.generation for g in a.generations if g.solved), None)
    assert a.solved_generation == first
    assert a.best_cost == min(g.best_cost for g in a.generations)


def test_random_search_draws_fresh_programs_each_block():
    """No learning: later blocks are new draws, so their best costs do not carry over (not monotone in general) and each block's programs differ."""
    sim = Simulator(synthetic())
    run = random_search(sim, GPConfig.scaled(60, generations=6), seed=3)
    programs = {g.best_program for g in run.generations}
    assert len(programs) > 1


def test_random_semantics_ignores_fitness_and_size_pressure():
    assert random_semantics(Semantics(fitness="printed", size_pressure="lexicographic")) == DEFAULT
    assert random_semantics(PREVIOUS) == PREVIOUS


def test_semantics_parse_and_refuse():
    assert parse_semantics("v0.1") == PREVIOUS
    assert parse_semantics("termination=move,initial_sizes=40-60") == Semantics(termination="move", initial_sizes=(40, 60))
    for bad, word in (("termination=sometimes", "termination"), ("colour=red", "unknown reading"), ("initial_sizes=40", "LEAST-MOST"), ("initial_sizes=1-3", "at least 4"), ("nonsense", "neither a variant"),
                      ("termination=move,termination=command", "given twice"), ("initial-sizes=40-60, initial_sizes = 40-80", "given twice")):
        with pytest.raises(SemanticsError, match=word):
            parse_semantics(bad)
    assert Semantics.from_json(DEFAULT.to_json()) == DEFAULT


def test_ablation_keys_and_shared_random_search(tmp_path):
    """The issue's JSON keys; variants that differ only in fitness share one random-search experiment."""
    results = Results(tmp_path / "a.sqlite")
    variants = {n: VARIANTS[n] for n in ("default", "fitness=printed", "v0.1")}
    worlds = {"problem1": synthetic(), "problem2": synthetic(start=(0, 1, 2)), "problem3": synthetic(start=(0, 3, 3))}
    worlds = {k: type(w)(**{**w.__dict__, "source_hash": k}) for k, w in worlds.items()}
    data = ablate(worlds, results, runs=4, config=CONFIG, workers=1, variants=variants)
    assert [v["name"] for v in data["variants"]] == list(variants)
    for v in data["variants"]:
        assert {"name", "semantics", "problems", "p_order"} <= set(v)
        for p in v["problems"].values():
            assert {"runs", "p0", "effort", "effort_ci", "random_effort", "size"} <= set(p) and p["runs"] == 4
            assert {"wilson", "bootstrap"} == set(p["effort_ci"])
    listing = results.experiments()
    random_experiments = [e for e in listing if e["method"] == "random"]
    assert len(random_experiments) == 2 * 3  # default (shared with fitness=printed) and v0.1, per problem
    again = ablate(worlds, results, runs=4, config=CONFIG, workers=1, variants=variants)
    assert [v["problems"] for v in again["variants"]] == [v["problems"] for v in data["variants"]]  # resumed, nothing redone or changed


def schema3(path):
    """A database as release 0.1 wrote it: one experiment with two runs."""
    with sqlite3.connect(path) as db:
        db.executescript("""
        CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
        CREATE TABLE experiments (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, scene TEXT NOT NULL, kinematics TEXT NOT NULL, config TEXT NOT NULL, seed INTEGER NOT NULL, world TEXT NOT NULL);
        CREATE TABLE runs (experiment INTEGER NOT NULL, run INTEGER NOT NULL, seed TEXT NOT NULL, solved_generation INTEGER, best_program TEXT NOT NULL, best_cost REAL NOT NULL,
            first_solution TEXT, best_solution TEXT, elite_sizes TEXT NOT NULL, seconds REAL NOT NULL, PRIMARY KEY (experiment, run));
        CREATE TABLE generations (experiment INTEGER NOT NULL, run INTEGER NOT NULL, generation INTEGER NOT NULL, best_cost REAL NOT NULL, mean_cost_top REAL NOT NULL,
            best_size INTEGER NOT NULL, mean_size_top REAL NOT NULL, solved INTEGER NOT NULL, solutions INTEGER NOT NULL, best_program TEXT NOT NULL, PRIMARY KEY (experiment, run, generation));
        INSERT INTO meta VALUES ('schema', '3'), ('handeye', '0.1.0');
        """)
        config = {"population": 400, "generations": 10, "elite": 40, "crossover": 160, "addition": 100, "extension": 100, "min_size": 40, "max_initial_size": 100, "max_size": 1000, "fitness": "text"}
        db.execute("INSERT INTO experiments VALUES (1, 'problem1/table', 'problem1', 'table', ?, 0, 'w0')", (json.dumps(config),))
        for run in range(2):
            db.execute("INSERT INTO runs VALUES (1, ?, ?, 0, 's+', 10.0, 's+', 's+', '[1]', 0.1)", (run, json.dumps([0, run])))
            db.execute("INSERT INTO generations VALUES (1, ?, 0, 10.0, 10.0, 1, 1.0, 1, 1, 's+')", (run,))


def test_schema_3_databases_are_migrated_with_their_runs(tmp_path):
    path = tmp_path / "old.sqlite"
    schema3(path)
    results = Results(path)
    [e] = results.experiments()
    assert e["runs"] == 2 and e["method"] == "gp" and e["semantics"] == PREVIOUS.to_json() and e["perturbation"] is None
    assert "fitness" not in e["config"] and "min_size" not in e["config"]
    assert [r["run"] for r in results.runs(1)] == [0, 1] and results.runs(1)[0]["generations"][0]["best_program"] == "s+"
    results.close()
    Results(path).close()  # opens again as schema 4


def test_a_damaged_database_is_refused_at_open(tmp_path):
    path = tmp_path / "r.sqlite"
    results = Results(path)
    run_experiment(synthetic(), results, "x", "synthetic", runs=3, seed=1, config=CONFIG)
    results.db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    results.close()
    data = bytearray(path.read_bytes())
    page = 4096
    for k in range(2 * page + 16, min(len(data), 5 * page)):  # scramble pages past the schema
        data[k] ^= 0x5A
    path.write_bytes(bytes(data))
    with pytest.raises(DatabaseError, match="damaged|not a readable"):
        Results(path)


def test_a_stored_program_that_no_longer_parses_is_refused_when_read(tmp_path):
    path = tmp_path / "r.sqlite"
    results = Results(path)
    run_experiment(synthetic(), results, "x", "synthetic", runs=2, seed=1, config=CONFIG)
    results.db.execute("UPDATE runs SET best_program='(if-and s+' WHERE run=1")
    results.db.commit()
    with pytest.raises(DatabaseError, match="run 1: the stored best_program is not a program"):
        results.runs(1)


def test_results_command_lists_experiments(tmp_path):
    results = Results(tmp_path / "results.sqlite")
    run_experiment(synthetic(), results, "x", "synthetic", runs=2, seed=1, config=CONFIG)
    run_experiment(synthetic(), results, "x", "synthetic", runs=3, seed=2, config=CONFIG, method="random")
    results.close()
    done = subprocess.run([sys.executable, "-m", "handeye.cli", "results", str(tmp_path), "--json"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    listing = json.loads(done.stdout)["experiments"]
    assert [(e["id"], e["method"], e["seed"], e["runs"]) for e in listing] == [(1, "gp", 1, 2), (2, "random", 2, 3)]
    assert all({"scene", "digest", "solved", "effort"} <= set(e) for e in listing)
    one = subprocess.run([sys.executable, "-m", "handeye.cli", "results", str(tmp_path), "--experiment", "2", "--json"], capture_output=True, text=True)
    assert one.returncode == 0 and json.loads(one.stdout)["runs"] == 3 and json.loads(one.stdout)["method"] == "random"
    missing = subprocess.run([sys.executable, "-m", "handeye.cli", "results", str(tmp_path), "--experiment", "9"], capture_output=True, text=True)
    assert missing.returncode == 2 and "no such experiment" in missing.stderr and "Traceback" not in missing.stderr
    empty = subprocess.run([sys.executable, "-m", "handeye.cli", "results", str(tmp_path / "nothing")], capture_output=True, text=True)
    assert empty.returncode == 2 and "no results database" in empty.stderr


INTERRUPT_SCRIPT = r"""
import os, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal's foreground (a background shell starts us with SIGINT ignored)
sys.path.insert(0, {gp!r})
from test_semantics import world
from handeye.gp.evolve import GPConfig
from handeye.study.database import Results
from handeye.study.experiment import Interrupted, run_experiment
if __name__ == "__main__":
    w = world(collide=[(1, 3, 2), (2, 2, 3), (3, 2, 2)], out=[(3, 1, 2)], target=(40.0, 30.0))
    results = Results({db!r})
    try:
        run_experiment(w, results, "x", "synthetic", runs=100000, seed=1, config=GPConfig.scaled(60, generations=4), workers=2,
                       progress=lambda d, t: print("progress", d, flush=True) if d else None)
    except Interrupted as exc:
        print(exc, flush=True)
        sys.exit(130)
"""


def test_ctrl_c_stops_the_workers_and_says_what_was_saved(tmp_path):
    """SIGINT during a run on 2 workers: no worker traceback, the message names the runs saved, exit 130, and the saved runs are there."""
    import signal
    import time

    script = tmp_path / "interrupt.py"
    db = tmp_path / "r.sqlite"
    script.write_text(INTERRUPT_SCRIPT.format(gp=os.path.join(os.path.dirname(__file__), "..", "gp"), db=str(db)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 120
    line = ""
    while time.time() < deadline and not line.startswith("progress"):
        line = proc.stdout.readline()
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    message = [m for m in out.splitlines() if m.startswith("interrupted:")]
    assert message and "runs saved; run the same command again to go on" in message[0]
    saved = int(message[0].split()[1])
    assert saved >= 1 and len(Results(db).finished_runs(1)) == saved
