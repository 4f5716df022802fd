"""A real look-up table of the lab's arm and camera (the default three sweeps, about 80 s), shared by
the tests that run the whole chain: lab, vision, table, simulator, GP."""

import pytest

from handeye.lab.scene import load_scene
from handeye.study.rig import Rig, table_for


@pytest.fixture(scope="session")
def lab_table(tmp_path_factory):
    cache = tmp_path_factory.mktemp("lab-cache")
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
def small_report(lab_table, tmp_path_factory):
    """`handeye reproduce --runs-scale 0.5 --scale-runs 24` (and the studies beyond the paper, small) on the session's table: (the output folder, the command's result)."""
    import os
    import subprocess
    import sys

    _, table_path = lab_table
    env = {**os.environ, "HANDEYE_CACHE": str(table_path.parent.parent)}
    out = tmp_path_factory.mktemp("small-report") / "report"
    done = subprocess.run([sys.executable, "-m", "handeye.cli", "reproduce", "--out", str(out), "--runs-scale", "0.5", "--scale-runs", "24",
                           "--trials", "5", "--robust-programs", "2", "--online-seeds", "1"], capture_output=True, text=True, env=env)
    return out, done
