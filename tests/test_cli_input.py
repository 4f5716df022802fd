"""Bad input at the command line's edge: options checked before any work, named in one clear error, exit 2, no traceback."""

from __future__ import annotations

import typing

import pytest
from typer.testing import CliRunner

from handeye import cli
from handeye.cli import app


def invoke(*args):
    done = CliRunner().invoke(app, [str(a) for a in args])
    assert done.exception is None or isinstance(done.exception, SystemExit), done.exception
    return done


@pytest.fixture
def no_table(monkeypatch):
    """Fail the test if a command gets as far as the look-up table (building one takes a minute)."""
    def refuse(*args, **kwargs):
        raise AssertionError("the command reached the look-up table")

    monkeypatch.setattr("handeye.study.worlds.table_for", refuse)
    monkeypatch.setattr("handeye.study.rig.table_for", refuse)


@pytest.mark.parametrize("command", [
    ("evolve", "problem1"),
    ("experiment", "problem1"),
    ("show", "s+", "problem1", "--robot"),
    ("scene", "render", "problem1", "-o", "{tmp}/x.png"),
    ("scene", "render-all", "--out", "{tmp}/all"),
    ("eye-test", "problem1"),
    ("reproduce", "--out", "{tmp}/report"),
])
def test_a_negative_seed_is_refused_naming_the_option_before_anything_is_written(tmp_path, monkeypatch, no_table, command):
    """`--seed -1`: exit 2 naming --seed, not numpy's SeedSequence error; `experiment` leaves no results folder (no empty experiment row)."""
    monkeypatch.chdir(tmp_path)
    done = invoke(*[a.format(tmp=tmp_path) for a in command], "--seed", "-1")
    assert done.exit_code == 2, done.output
    assert "Invalid value for '--seed'" in done.stderr and "SeedSequence" not in done.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command, option, choices", [
    (("evolve", "problem1"), "--kinematics", "'table', 'model'"),
    (("run", "s+", "problem1"), "--kinematics", "'table', 'model'"),
    (("show", "s+", "problem1"), "--kinematics", "'table', 'model'"),
    (("experiment", "problem1"), "--kinematics", "'table', 'model'"),
    (("plan", "problem1"), "--kinematics", "'table', 'model'"),
    (("evolve", "problem1"), "--fitness", "'text', 'printed'"),
    (("plan", "problem1"), "--method", "'bfs', 'rrtconnect', 'prm'"),
])
def test_choices_are_checked_at_once(tmp_path, monkeypatch, no_table, command, option, choices):
    """A wrong --kinematics, --fitness or --method is refused before the table is loaded, listing the choices."""
    monkeypatch.chdir(tmp_path)
    done = invoke(*command, option, "magic")
    assert done.exit_code == 2 and f"Invalid value for '{option}'" in done.stderr and choices in done.stderr, done.stderr


def test_the_choices_are_the_librarys():
    from handeye.gp.fitness import FORMULAS
    from handeye.planning import METHODS
    from handeye.study.worlds import KINEMATICS

    assert typing.get_args(cli.Kinematics) == KINEMATICS
    assert typing.get_args(cli.Fitness) == FORMULAS
    assert typing.get_args(cli.Method) == tuple(METHODS)


def test_help_keeps_bracketed_units_and_lists_the_choices():
    """Rich markup no longer eats "[px]" and "[s]"; the choices show in --help instead of <str>."""
    evolve = " ".join(invoke("evolve", "--help").stdout.split())
    assert "largest collision margin [px], drawn per episode" in evolve
    assert "noise [px]." in evolve and "inside its rim [px]" in evolve
    assert "--kinematics <table|model>" in evolve and "--fitness <text|printed>" in evolve
    plan = " ".join(invoke("plan", "--help").stdout.split())
    assert "budget [s]" in plan and "--method <bfs|rrtconnect|prm>" in plan
    show = " ".join(invoke("show", "--help").stdout.split())
    assert "its rim [px]" in show


def test_scene_show_keeps_its_units():
    assert "wrist -45 [deg]" in invoke("scene", "show", "problem1").stdout


def test_error_messages_show_control_bytes_escaped(tmp_path):
    """Whatever the message (here a scene file's name), a control byte is shown as \\x1b, never sent to the terminal."""
    done = invoke("scene", "show", str(tmp_path / "bad\x1bname.toml"))
    assert done.exit_code == 2 and "bad\\x1bname.toml" in done.stderr and "\x1b" not in done.stderr


@pytest.mark.parametrize("command", [
    ("experiment", "problem1", "--out"),
    ("scene", "render-all", "--out"),
    ("reproduce", "--out"),
])
def test_a_folder_option_given_a_file_says_so(tmp_path, no_table, command):
    """`--out FILE`: "is a file, not a folder" (reproduce's wording) everywhere, not "File exists"; the file is untouched."""
    plain = tmp_path / "plain"
    plain.write_text("mine")
    for target in (plain, plain / "deeper"):
        done = invoke(*command, target)
        assert done.exit_code == 2 and done.stderr == f"error: {plain}: is a file, not a folder\n", done.stderr
    assert plain.read_text() == "mine"


@pytest.mark.parametrize("output, words", [
    ("fig.txt", "the figure must end in .png, .pdf or .svg"),
    ("{tmp}", "is a folder; the figure must be a file"),
    ("/proc/handeye-fig.png", "cannot write in /proc"),
    ("{tmp}/plain/fig.png", "plain: is a file, not a folder"),
])
def test_figure_output_is_checked_before_the_table(tmp_path, monkeypatch, no_table, output, words):
    """`figure distortion -o` that cannot be written is refused before the table (which may need a sweep): no FileNotFoundError,
    no matplotlib format error, and a folder is refused rather than "wrote DIR" over DIR.png."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "plain").write_text("x")
    done = invoke("figure", "distortion", "-o", output.format(tmp=tmp_path))
    assert done.exit_code == 2 and words in done.stderr, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain"]


def test_no_progress_bar_when_the_table_is_cached(monkeypatch):
    """A cached table sweeps nothing: no empty "calibrating 0/?" bar; a sweep that reports progress gets its bar."""
    import io

    from rich.console import Console

    from handeye.lab.scene import load_scene

    for sweeps, bar_shown in ((False, False), (True, True)):
        stream = io.StringIO()
        monkeypatch.setattr(cli, "err", Console(file=stream, force_terminal=False, width=100))

        def table_for(scene, rig, progress=None, log=None, **kwargs):
            log("look-up table from the cache: somewhere")
            if sweeps:
                progress(5, 10)
            return "table", "path", sweeps

        monkeypatch.setattr("handeye.study.rig.table_for", table_for)
        assert cli._table(load_scene("problem1")) == ("table", "path", sweeps)
        text = stream.getvalue()
        assert "look-up table from the cache" in text
        assert ("calibrating" in text) == bar_shown, text
        assert "0/?" not in text


def test_reproduce_stage_bars_appear_when_their_stage_reports():
    """reproduce's bars: one for a stage that reports (its count shown), none for a stage that never does (the
    table loaded from the cache), so no empty "calibrating 0/?" bar."""
    import io

    from rich.console import Console
    from rich.progress import MofNCompleteColumn, Progress, TextColumn

    stream = io.StringIO()
    with Progress(TextColumn("{task.description}"), MofNCompleteColumn(), console=Console(file=stream, force_terminal=False, width=100)) as bar:
        factory = cli._stage_bars(bar)
        factory("calibrating")  # the table came from the cache: its stage never reports
        runs = factory("problem1 (table): GP runs")
        runs(0, 4)
        runs(4, 4)
        assert [t.description for t in bar.tasks] == ["problem1 (table): GP runs"]
    text = stream.getvalue()
    assert "calibrating" not in text and "0/?" not in text and "problem1 (table): GP runs 4/4" in text, text


def test_effort_of_an_experiment_no_run_solved(tmp_path, monkeypatch):
    """No run solved: the table says "none (no run solved)", not "None"; the JSON keeps null."""
    from types import SimpleNamespace

    from cli_helpers import tiny_world

    monkeypatch.setattr("handeye.cli._prepare", lambda *a: SimpleNamespace(name="tiny", world=tiny_world("unsolvable", reachable=False)))
    args = ["experiment", "problem1", "--runs", "2", "--workers", "1", "--population", "20", "--generations", "2"]
    done = invoke(*args, "--out", tmp_path / "a")
    assert done.exit_code == 0, done.output
    assert "None" not in done.stdout and "none (no run" in done.stdout  # (the table may wrap the cell)
    data = __import__("json").loads(invoke(*args, "--out", tmp_path / "b", "--json").stdout)
    assert data["solved"] == 0 and data["effort"]["koza"]["effort"] is None and data["effort"]["paper"]["effort"] is None


@pytest.mark.parametrize("command", [
    ("calibrate", "problem1", "-o", "/proc/handeye-table.npz"),
    ("show", "s+", "problem1", "--robot", "-o", "/proc/handeye-anim.gif"),
    ("see", "frame.png", "--overlay", "/proc/handeye-overlay.png"),
])
def test_other_outputs_are_checked_before_the_work(tmp_path, monkeypatch, no_table, command):
    """calibrate -o (a sweep), show -o (a run on the robot), see --overlay: an unwritable output is refused first."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("handeye.study.playback.robot_film", lambda *a, **k: pytest.fail("the robot ran"))
    done = invoke(*command)
    assert done.exit_code == 2 and "cannot write in /proc" in done.stderr, done.stderr


def test_output_lines_keep_bracketed_paths(tmp_path):
    """A folder named "[old]" is printed as it is, not taken for markup."""
    path = tmp_path / "[old]" / "p1.png"
    done = invoke("scene", "render", "problem1", "-o", path)
    assert done.exit_code == 0 and done.stdout == f"wrote {path}\n"
