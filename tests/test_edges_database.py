"""The results database at its edges, through the real commands: text that is not UTF-8, a read-only file or
folder, another program's SQLite file. Each is reported naming the file, exit 2, no traceback, and the file is
left as it was (a read-only database is still listed by `handeye results`)."""

from __future__ import annotations

import hashlib
import os
import shutil
import sqlite3
import subprocess
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from handeye.cli import app


def invoke(*args):
    done = CliRunner().invoke(app, [str(a) for a in args])
    assert done.exception is None or isinstance(done.exception, SystemExit), done.exception
    return done


def experiment_args(table: Path, out: Path) -> list:
    """A small `handeye experiment` on problem1 (two runs of a 20-program population, two generations)."""
    return ["experiment", "problem1", "--table", table, "--runs", 2, "--population", 20, "--generations", 2, "--workers", 1, "--out", out]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """(a results folder written by `handeye experiment`, the table it ran on). The table is the lab's ground
    truth (what a perfect sweep records), so that no sweep runs; the world cache is the module's own."""
    from handeye.grading.groundtruth import lattice_truth
    from handeye.kinematics.table import LookupTable
    from handeye.lab.camera import Camera
    from handeye.lab.scene import load_scene
    from handeye.study.rig import Rig

    root = tmp_path_factory.mktemp("edges-database")
    scene, rig = load_scene("problem1"), Rig()
    truth = lattice_truth(scene, Camera(rig.camera), rig.servo)
    table = LookupTable(
        points=truth[..., 1:, :].astype(np.float32), readable=np.ones(truth.shape[:3], np.uint8),
        shoulder=truth[..., 0, :].reshape(-1, 2).mean(axis=0), ranges=tuple(tuple(float(v) for v in r) for r in scene.arm.ranges),
        step=5.0, repeats=1, rig={"ground truth": True},
    ).save(root / "truth-table.npz")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HANDEYE_CACHE", str(root / "cache"))
        done = invoke(*experiment_args(table, root / "good"))
    assert done.exit_code == 0, done.output
    assert sorted(p.name for p in (root / "good").iterdir()) == ["results.sqlite"]
    return root / "good", table


@pytest.fixture
def copy(made, tmp_path):
    """A fresh copy of the made folder."""
    shutil.copytree(made[0], tmp_path / "res")
    return tmp_path / "res"


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def refused(done, *words) -> None:
    assert done.exit_code == 2 and "Traceback" not in done.stderr, (done.exit_code, done.output)
    for w in words:
        assert w in done.stderr, (w, done.stderr)


LISTING, ONE, JSON = (), ("--experiment", "1"), ("--json",)


@pytest.mark.parametrize("sql, words, readers", [
    ("UPDATE runs SET best_program=CAST(x'28ff29' AS TEXT) WHERE run=0", "table runs, experiment 1, run 0: its best_program is not UTF-8 text",
     (LISTING, ONE, JSON, "experiment")),
    ("UPDATE generations SET best_program=CAST(x'28ff29' AS TEXT) WHERE run=1 AND generation=1",
     "table generations, experiment 1, run 1, generation 1: its best_program is not UTF-8 text", (ONE, "experiment")),
    ("UPDATE experiments SET name=CAST(x'ff' AS TEXT)", "table experiments, experiment 1: its name is not UTF-8 text", (LISTING, ONE, JSON)),
])
def test_text_that_is_not_utf8_is_damage_named_by_its_row(made, copy, sql, words, readers):
    """Invalid UTF-8 in a stored row passes SQLite's quick_check; each command that reads the row (`results`:
    the listing, one experiment, JSON; the same `experiment` started again) reports it as damage naming the table
    and the row, and changes nothing."""
    path = copy / "results.sqlite"
    with sqlite3.connect(path) as con:
        con.execute(sql)
        assert con.execute("PRAGMA quick_check").fetchall() == [("ok",)]
    con.close()
    before = digest(path)
    for reader in readers:
        args = experiment_args(made[1], copy) if reader == "experiment" else ["results", copy, *reader]
        refused(invoke(*args), f"{path}: the database is damaged: {words}")
    assert digest(path) == before


@contextmanager
def read_only(*paths: Path):
    """The paths read-only for this process: their write permission taken away, or for root (whom permissions do
    not stop) the immutable attribute set; given back after."""
    if os.geteuid() != 0:
        modes = [p.stat().st_mode for p in paths]
        for p in paths:
            p.chmod(p.stat().st_mode & ~0o222)
        try:
            yield
        finally:
            for p, mode in zip(reversed(paths), reversed(modes)):
                p.chmod(mode)
        return
    done = []
    try:
        for p in paths:
            if subprocess.run(["chattr", "+i", str(p)], capture_output=True).returncode != 0:
                pytest.skip("running as root, and the file system cannot make a file immutable (chattr +i)")
            done.append(p)
        yield
    finally:
        for p in reversed(done):
            subprocess.run(["chattr", "-i", str(p)], check=True)


def test_a_read_only_database_is_listed_and_refused_for_new_runs_by_name(made, copy):
    """results.sqlite read-only in a writable folder: `experiment` says plainly that it is read-only (not SQLite's
    "attempt to write a readonly database"); `results` lists it. The file is unchanged."""
    path = copy / "results.sqlite"
    before = digest(path)
    with read_only(path):
        refused(invoke(*experiment_args(made[1], copy)), f"{path} is read-only")
        listed = invoke("results", copy, "--json")
        assert listed.exit_code == 0, listed.output
        assert '"runs": 2' in listed.stdout
    assert digest(path) == before


def test_a_read_only_database_in_a_read_only_folder_is_still_listed(made, copy):
    """The folder read-only too: `results` reads the database (SQLite cannot make its shared-memory file there, and
    the file alone holds every commit), where it said the file was unreadable; `experiment` is refused at the folder."""
    path = copy / "results.sqlite"
    before = digest(path)
    with read_only(path, copy):
        listed = invoke("results", copy, "--json")
        assert listed.exit_code == 0, listed.output
        assert '"runs": 2' in listed.stdout
        assert invoke("results", copy, "--experiment", "1").exit_code == 0
        refused(invoke(*experiment_args(made[1], copy)), str(copy))
    assert digest(path) == before and sorted(p.name for p in copy.iterdir()) == ["results.sqlite"]


def test_another_programs_database_is_refused_and_left_byte_identical(made, tmp_path):
    """An SQLite file without handeye's tables at DIR/results.sqlite: `experiment` and `results` refuse it, and its
    bytes and its journal mode are what they were (the schema is read before anything is switched)."""
    folder = tmp_path / "other"
    folder.mkdir()
    path = folder / "results.sqlite"
    with sqlite3.connect(path) as con:
        con.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
        con.execute("INSERT INTO notes (text) VALUES ('mine')")
    con.close()
    before = digest(path)

    def journal_mode() -> str:
        con = sqlite3.connect(f"{path.as_uri()}?mode=ro", uri=True)
        try:
            return con.execute("PRAGMA journal_mode").fetchone()[0]
        finally:
            con.close()

    assert journal_mode() == "delete"
    refused(invoke(*experiment_args(made[1], folder)), f"{path}: a SQLite database, but not a handeye results database (tables: notes)")
    refused(invoke("results", folder), f"{path}: a SQLite database, but not a handeye results database")
    assert digest(path) == before and journal_mode() == "delete"
    assert sorted(p.name for p in folder.iterdir()) == ["results.sqlite"]
