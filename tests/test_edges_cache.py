"""HANDEYE_CACHE where no table can be saved (a file, or a path under a file): refused before any sweep, naming
it, exit 2 through the command line; a cache that already holds the table is only read."""

from __future__ import annotations

import os
import subprocess
from contextlib import contextmanager

import pytest
from typer.testing import CliRunner

from handeye.cli import app
from handeye.kinematics.table import CacheError, TableError, cached_path


def invoke(*args):
    done = CliRunner().invoke(app, [str(a) for a in args])
    assert done.exception is None or isinstance(done.exception, SystemExit), done.exception
    return done


@pytest.fixture
def no_sweep(monkeypatch):
    """Fail the test if a sweep starts (in this process, or in a pool of workers)."""
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep ran")

    monkeypatch.setattr("handeye.kinematics.table._sweep_chunk", refuse)
    monkeypatch.setattr("handeye.kinematics.table.ProcessPoolExecutor", refuse)


@pytest.fixture(params=["the file", "under the file"])
def blocked(request, tmp_path, monkeypatch):
    """(HANDEYE_CACHE set to a regular file or to a path under one, the file)."""
    blocker = tmp_path / "cache-file"
    blocker.write_text("not a folder")
    cache = blocker if request.param == "the file" else blocker / "sub"
    monkeypatch.setenv("HANDEYE_CACHE", str(cache))
    return cache, blocker


def test_the_cache_path_is_checked_before_a_table_is_swept(blocked):
    """Where the table would be cached: a CacheError (a TableError) naming HANDEYE_CACHE and the file in the way."""
    cache, blocker = blocked
    with pytest.raises(CacheError) as info:
        cached_path({"arm": "any"}, ((0, 90), (0, 90), (0, 90)), 5.0, 3)
    assert isinstance(info.value, TableError)
    assert f"HANDEYE_CACHE={cache}" in str(info.value) and f"{blocker}: is a file, not a folder" in str(info.value)
    assert blocker.read_text() == "not a folder"


@pytest.mark.parametrize("workers", ["1", "2"])
def test_calibrate_with_the_cache_a_file_exits_2_before_the_sweep(blocked, no_sweep, workers):
    """`handeye calibrate`: exit 2 naming the cache and the file, no traceback, no sweep, the file untouched."""
    cache, blocker = blocked
    done = invoke("calibrate", "problem1", "--workers", workers)
    assert done.exit_code == 2 and "Traceback" not in done.stderr, done.output
    assert f"HANDEYE_CACHE={cache}" in done.stderr and f"{blocker}: is a file, not a folder" in done.stderr, done.stderr
    assert blocker.read_text() == "not a folder"


def test_experiment_with_the_cache_a_file_exits_2_before_the_sweep(blocked, no_sweep, tmp_path):
    """`handeye experiment`: the same refusal, before the sweep a missing table would need."""
    cache, blocker = blocked
    done = invoke("experiment", "problem1", "--runs", "1", "--out", tmp_path / "res")
    assert done.exit_code == 2 and f"HANDEYE_CACHE={cache}" in done.stderr and "Traceback" not in done.stderr, done.output


@contextmanager
def read_only(folder):
    """``folder`` read-only for this process (for root, whom permissions do not stop, immutable)."""
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode != 0:
            pytest.skip("running as root, and the file system cannot make a folder immutable (chattr +i)")
        undo = ["chattr", "-i", str(folder)]
    else:
        folder.chmod(0o555)
        undo = ["chmod", "755", str(folder)]
    try:
        yield
    finally:
        subprocess.run(undo, check=True)


def test_a_read_only_cache_is_refused_only_where_a_table_is_still_to_be_saved(tmp_path, monkeypatch):
    """A cache folder that cannot be written: refused before a sweep ("cannot write there"); one that already holds
    the table is read as before."""
    monkeypatch.setenv("HANDEYE_CACHE", str(tmp_path / "cache"))
    args = ({"arm": "any"}, ((0, 90), (0, 90), (0, 90)), 5.0, 3)
    path = cached_path(*args)
    with read_only(path.parent):
        with pytest.raises(CacheError, match="cannot write there"):
            cached_path(*args)
    path.write_bytes(b"a table")
    with read_only(path.parent):
        assert cached_path(*args) == path
