"""A real look-up table of the lab's arm and camera (the default three sweeps, about 80 s), shared by
the tests that run the whole chain: lab, vision, table, simulator, GP; and a small reproduce on it.

Under pytest-xdist each worker process has its own session, so these two are made once for the whole
run: the first worker to ask makes it in a folder all the workers share (under a file lock), and the
others wait for it and read it back (the table from its cache file, the command's result from JSON)."""

import json
import subprocess
from contextlib import nullcontext
from pathlib import Path

import pytest
from filelock import FileLock

from handeye.lab.scene import load_scene
from handeye.study.rig import Rig, table_for
from small_report_options import SMALL_OPTIONS


def _shared_dir(tmp_path_factory, worker_id: str, name: str):
    """A folder for ``name`` shared by every xdist worker of this run, and the lock that guards its making
    (without xdist a folder of the session's, which is the run, and no lock)."""
    if worker_id == "master":
        return tmp_path_factory.mktemp(name), nullcontext()
    root = tmp_path_factory.getbasetemp().parent / f"shared-{name}"
    return root, FileLock(str(root) + ".lock")


@pytest.fixture(scope="session")
def lab_table(tmp_path_factory, worker_id):
    cache, lock = _shared_dir(tmp_path_factory, worker_id, "lab-cache")
    with lock:  # the first worker sweeps; the others load the table it cached
        cache.mkdir(exist_ok=True)
        return _lab_table(cache)


def _lab_table(cache: Path):
    import os

    old = os.environ.get("HANDEYE_CACHE")
    os.environ["HANDEYE_CACHE"] = str(cache)
    try:
        table, path, _ = table_for(load_scene("problem1"), Rig(), repeats=3, workers=2)
    finally:
        if old is None:
            del os.environ["HANDEYE_CACHE"]
        else:
            os.environ["HANDEYE_CACHE"] = old
    return table, path


@pytest.fixture(scope="session")
def small_report(lab_table, tmp_path_factory, worker_id):
    """`handeye reproduce --runs-scale 0.5 --scale-runs 24` (and the studies beyond the paper, small: :data:`SMALL_OPTIONS`) on the session's table: (the output folder, the command's result).
    The tests that change the folder work on a copy of it."""
    folder, lock = _shared_dir(tmp_path_factory, worker_id, "small-report")
    with lock:  # the first worker runs it; the others read its result back
        result = folder / "done.json"
        if result.is_file():
            done = json.loads(result.read_text())
            return folder / "report", subprocess.CompletedProcess(done["args"], done["returncode"], done["stdout"], done["stderr"])
        folder.mkdir(exist_ok=True)
        out, done = _small_report(lab_table, folder / "report")
        result.write_text(json.dumps({"args": done.args, "returncode": done.returncode, "stdout": done.stdout, "stderr": done.stderr}))
        return out, done


def _small_report(lab_table, out: Path):
    import os
    import sys

    _, table_path = lab_table
    env = {**os.environ, "HANDEYE_CACHE": str(table_path.parent.parent)}
    done = subprocess.run([sys.executable, "-m", "handeye.cli", "reproduce", "--out", str(out), "--runs-scale", "0.5", "--scale-runs", "24",
                           *SMALL_OPTIONS], capture_output=True, text=True, env=env)
    return out, done
