"""`handeye evolve`: where the best program goes (checked before the run, named by the run's settings) and Ctrl-C.

The command runs in-process on a small hand-made world (the semantics tests' 5 x 5 x 5 lattice) instead of a
scene's, so no look-up table is needed."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner

from handeye.cli import app
from cli_helpers import tiny_world
from handeye.program import parse


@pytest.fixture
def tiny(monkeypatch, tmp_path):
    """`evolve` sees the tiny world whatever the scene; the working folder is the test's."""
    monkeypatch.chdir(tmp_path)
    prepared = []

    def prepare(scene, kinematics, table, quiet):
        prepared.append(scene)
        return SimpleNamespace(name="tiny", world=tiny_world(f"tiny-{kinematics}"))

    monkeypatch.setattr("handeye.cli.programs.prepare_world", prepare)
    return prepared


def evolve(*args):
    done = CliRunner().invoke(app, ["evolve", "problem1", "--population", "20", "--generations", "2", *map(str, args)])
    assert done.exception is None or isinstance(done.exception, SystemExit), done.exception
    return done


def saved_path(done) -> str:
    return done.stdout.strip().splitlines()[-1].removeprefix("saved to ")


def test_default_files_are_named_by_every_setting(tiny, tmp_path):
    """Runs that differ in population, generations, kinematics, fitness or robustness save to different default files,
    so a small run never overwrites a larger run's solution; the same run saves to the same file."""
    runs = [(), ("--population", "30"), ("--generations", "3"), ("--kinematics", "model"), ("--fitness", "printed"), ("--robust", "--episodes", "2")]
    paths = []
    for extra in runs:
        done = evolve(*extra)
        assert done.exit_code == 0, done.output
        paths.append(saved_path(done))
    assert len(set(paths)) == len(runs), paths
    assert all(p.startswith("evolved/tiny-seed0-") and p.endswith(".sexp") for p in paths)
    assert sorted(str(p.relative_to(tmp_path)) for p in (tmp_path / "evolved").iterdir()) == sorted(paths)
    assert saved_path(evolve()) == paths[0]


@pytest.mark.parametrize("output, words", [
    ("/proc/b.sexp", "cannot write in /proc"),
    ("{tmp}", "is a folder; the program file must be a file"),
    ("{tmp}/plain/b.sexp", "plain: is a file, not a folder"),
])
def test_an_output_that_cannot_be_written_is_refused_before_the_run(tiny, tmp_path, monkeypatch, output, words):
    """`-o /proc/b.sexp` no longer runs the whole evolution first: exit 2 before the scene is even prepared."""
    (tmp_path / "plain").write_text("x")
    monkeypatch.setattr("handeye.gp.evolve.evolve", lambda *a, **k: pytest.fail("the run started"))
    done = evolve("-o", output.format(tmp=tmp_path))
    assert done.exit_code == 2 and words in done.stderr, done.stderr
    assert tiny == []


def interrupt_after(generations: int, monkeypatch):
    """The real GP, interrupted (as by Ctrl-C) once ``generations`` generations have been reported."""
    import handeye.gp.evolve as gp

    real = gp.evolve

    def evolve(simulator, config, seed=0, on_generation=None, perturbation=None):
        def report(g):
            on_generation(g)
            if g.generation + 1 == generations:
                raise KeyboardInterrupt

        return real(simulator, config, seed=seed, on_generation=report, perturbation=perturbation)

    monkeypatch.setattr(gp, "evolve", evolve)


def test_ctrl_c_saves_the_best_so_far_and_exits_130(tiny, tmp_path, monkeypatch):
    """Ctrl-C after some generations: the last finished generation's best program is saved to -o and printed, exit 130."""
    interrupt_after(2, monkeypatch)
    path = tmp_path / "best.sexp"
    done = CliRunner().invoke(app, ["evolve", "problem1", "--population", "20", "--generations", "50", "-o", str(path)])
    assert done.exit_code == 130, done.output
    program = path.read_text().strip()
    parse(program)
    assert program in done.stdout
    assert "interrupted after generation 1: the best program so far" in done.stderr and f"saved to {path}" in done.stderr


def test_ctrl_c_with_json(tiny, tmp_path, monkeypatch):
    interrupt_after(1, monkeypatch)
    done = CliRunner().invoke(app, ["evolve", "problem1", "--population", "20", "--generations", "50", "--json"])
    assert done.exit_code == 130
    data = json.loads(done.stdout)
    assert data["interrupted"] and data["generations_done"] == 1 and data["saved"].startswith("evolved/tiny-seed0-")
    assert (tmp_path / data["saved"]).read_text().strip() == data["best_program"]


def test_ctrl_c_before_any_generation(tiny, tmp_path, monkeypatch):
    def evolve(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("handeye.gp.evolve.evolve", evolve)
    done = CliRunner().invoke(app, ["evolve", "problem1", "--population", "20"])
    assert done.exit_code == 130 and "nothing to save" in done.stderr
    assert not (tmp_path / "evolved").exists() or not any((tmp_path / "evolved").iterdir())
