"""The study commands' bad inputs: refused before any work, exit 2, one message naming the option, no traceback."""

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from handeye.cli import app


def cli(*args):
    done = CliRunner().invoke(app, [str(a) for a in args])
    assert done.exception is None or isinstance(done.exception, SystemExit), repr(done.exception)
    return done


@pytest.mark.parametrize("args, option", [
    (("reproduce", "--runs-scale", "inf"), "--runs-scale"),
    (("reproduce", "--runs-scale", "nan"), "--runs-scale"),
    (("reproduce", "--runs-scale", "1e9"), "--runs-scale"),
    (("reproduce", "--scale-runs", "100000000000"), "--scale-runs"),
    (("reproduce", "--trials", "100000000"), "--trials"),
    (("reproduce", "--pool-draws", "361"), "--pool-draws"),
    (("ablate", "--runs", "100000000000"), "--runs"),
    (("experiment", "problem1", "--runs", "100000000000"), "--runs"),
    (("experiment", "problem1", "--generations", "100000000"), "--generations"),
])
def test_unbounded_options_are_refused_naming_the_option(tmp_path, no_table, args, option):
    done = cli(*args, "--out", tmp_path / "out")
    assert done.exit_code == 2, done.output
    assert option in done.output
    assert not (tmp_path / "out").exists()


def test_nan_is_called_not_a_number_not_out_of_range(tmp_path, no_table):
    done = cli("reproduce", "--runs-scale", "nan", "--out", tmp_path / "out")
    assert done.exit_code == 2 and "not a finite number" in done.output and "100" not in done.output.split("--runs-scale")[-1]


def test_a_variant_given_twice_is_refused(tmp_path, no_table):
    done = cli("ablate", "--variant", "default", "--variant", "default", "--out", tmp_path / "ab")
    assert done.exit_code == 2 and "--variant default: is given twice" in done.stderr
    assert not (tmp_path / "ab").exists()


@pytest.mark.parametrize("content, words", [("{", "is not JSON"), ("[1, 2]", "not an ablation"), ('{"variants": 3}', "not an ablation"), (b"\xff\xfe{", "is not JSON")])
def test_an_ablation_file_that_is_not_one_is_refused_before_the_runs(tmp_path, no_table, content, words):
    bad = tmp_path / "ablation.json"
    bad.write_bytes(content if isinstance(content, bytes) else content.encode())
    done = cli("reproduce", "--ablation", bad, "--out", tmp_path / "report")
    assert done.exit_code == 2 and f"--ablation {bad}: " in done.stderr and words in done.stderr, done.stderr
    # the output folder's own ablation.json, shown by default, is checked the same way
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "ablation.json").write_bytes(bad.read_bytes())
    done = cli("reproduce", "--out", tmp_path / "report")
    assert done.exit_code == 2 and str(tmp_path / "report" / "ablation.json") in done.stderr and words in done.stderr


def test_a_real_ablation_file_is_read(tmp_path):
    from handeye.study.reproduce import read_ablation

    good = tmp_path / "ablation.json"
    good.write_text(json.dumps({"variants": [{"name": "default"}]}))
    assert read_ablation(good)["variants"] == [{"name": "default"}]


def test_the_bounds_are_in_the_help():
    done = subprocess.run([sys.executable, "-m", "handeye.cli", "reproduce", "--help"], capture_output=True, text=True)
    text = " ".join(done.stdout.split())  # the help's lines wrapped
    assert "at most 100 times" in text and "at most 360" in text
