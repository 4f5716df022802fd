"""The README's vision and look-up-table figures come out of `handeye reproduce` (results.json `accuracy`),
equal to what `handeye eye-test` and `handeye calibrate --json` print for the same table and seed."""

import json
import os
import subprocess
import sys

from handeye.presentation.markdown import blocks


def test_reproduce_records_the_eye_test_and_the_tables_error(lab_table, small_report):
    table, table_path = lab_table
    env = {**os.environ, "HANDEYE_CACHE": str(table_path.parent.parent)}
    out, done = small_report
    assert done.returncode == 0, done.stderr
    data = json.loads((out / "results.json").read_text())
    accuracy = data["accuracy"]
    assert list(accuracy["vision"]) == ["problem1", "problem2", "problem3"]
    eye = subprocess.run([sys.executable, "-m", "handeye.cli", "eye-test", "problem2", "--json"], capture_output=True, text=True, env=env)
    assert eye.returncode == 0, eye.stderr
    assert accuracy["vision"]["problem2"] == json.loads(eye.stdout)
    calibrated = subprocess.run([sys.executable, "-m", "handeye.cli", "calibrate", "problem1", "--json"], capture_output=True, text=True, env=env)
    assert calibrated.returncode == 0, calibrated.stderr
    c = json.loads(calibrated.stdout)
    k = accuracy["kinematics"]
    assert (k["poses"], k["known"], k["moves"], k["repeats"]) == (c["poses"], c["known"], c["moves"], c["repeats"])
    for kind in ("table", "model"):
        assert abs(k[kind]["mean_px"] - c[f"{kind}_error"]["mean_px"]) < 1e-4 and abs(k[kind]["p99_px"] - c[f"{kind}_error"]["p99_px"]) < 1e-4
    printed = blocks(data)
    assert {"vision", "lookup-table", "kinematics"} <= set(printed)
    assert f"{accuracy['vision']['problem3']['median_error_px']:.3f} px" in printed["vision"].splitlines()[2]
    assert printed["kinematics"].splitlines()[2].startswith(f"| look-up table | {k['table']['mean_px']:.2f} px |")


def test_no_accuracy_block_without_ground_truth():
    """A real rig's results (no ground truth, `accuracy` None) print no vision or table-error block."""
    printed = blocks({"problems": {}, "accuracy": None})
    assert not {"vision", "lookup-table", "kinematics"} & set(printed)
