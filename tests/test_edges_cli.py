"""The command line's edges: options that contradict or override each other, options without bounds, NaN and
infinities, a pool that would be ignored, a picture given another arm's table, a scene's long words, and the rig
files and folders of emulators running side by side. Each is refused before any work, in one line naming the option
or the file, exit 2; nothing here sweeps a table (the ``no_table`` fixture) or depends on the machine's speed."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner

from cli_helpers import tiny_world
from handeye.cli import app, common


def invoke(*args):
    done = CliRunner().invoke(app, [str(a) for a in args])
    assert done.exception is None or isinstance(done.exception, SystemExit), done.exception
    return done


def refused(done, *words) -> None:
    """Exit 2, no traceback, stderr holding ``words``."""
    assert done.exit_code == 2, (done.exit_code, done.output)
    assert "Traceback" not in done.output
    for word in words:
        assert word in done.stderr, done.stderr


@pytest.fixture
def no_emulator(monkeypatch):
    """Fail the test if `rig emulate` starts its emulator (which films into its folder and serves until stopped)."""

    def refuse(*args, **kwargs):
        pytest.fail("the emulator started")

    monkeypatch.setattr("handeye.study.bench.EmulatedSSC32", refuse)


# -- scene show: the scene's own words --------------------------------------------------------------------------------------
def test_scene_show_prints_a_long_word_whole_and_brackets_as_they_are(tmp_path):
    """A valid scene whose description is one word of 100,000 characters: printed whole on one line (rich's word
    wrapping took time quadratic in its length, a minute and a half), and [bold] in it is text, not markup."""
    from importlib.resources import files

    source = files("handeye.lab").joinpath("scenes/problem1.toml").read_text(encoding="utf-8")
    original = 'description = "One obstacle in front of the target: the arm must fold to move around it."'
    assert original in source
    word = "[bold]" + "w" * 100_000
    scene = tmp_path / "long.toml"
    scene.write_text(source.replace(original, f'description = "{word}"'), encoding="utf-8")
    done = invoke("scene", "show", scene)
    assert done.exit_code == 0, done.output
    assert word in done.stdout.splitlines()


