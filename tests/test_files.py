"""Files the project writes: atomic, with the user's umask; output paths checked before the work."""

import os
import stat

import pytest

from handeye.files import OutputError, check_output_file, check_output_folder, write_atomic


@pytest.fixture
def umask():
    """Set the process's umask for one test, and restore it."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda mask: os.umask(mask)
    os.umask(old)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_write_atomic_gives_the_umask_mode(tmp_path, umask, mask, mode):
    """Not the temporary file's 600: what open(path, "w") would give, and no temporary file left behind."""
    umask(mask)
    path = write_atomic(tmp_path / "results.json", b"{}")
    assert stat.S_IMODE(path.stat().st_mode) == mode
    assert path.read_bytes() == b"{}"
    assert os.listdir(tmp_path) == ["results.json"]


def test_cli_png_is_644_under_umask_022(tmp_path, umask):
    """A PNG a command writes is 644 under umask 022."""
    from typer.testing import CliRunner

    from handeye.cli import app

    umask(0o022)
    png = tmp_path / "p1.png"
    done = CliRunner().invoke(app, ["scene", "render", "problem1", "-o", str(png)])
    assert done.exit_code == 0, done.output
    assert stat.S_IMODE(png.stat().st_mode) == 0o644


def test_check_output_file_refuses_before_any_work(tmp_path):
    (tmp_path / "plain").write_text("x")
    cases = [
        (tmp_path, "is a folder"),
        (tmp_path / "fig.txt", "must end in .png"),
        (tmp_path / "plain" / "fig.png", "plain: is a file, not a folder"),
        ("/proc/handeye-test.png", "cannot write in /proc"),
    ]
    for path, words in cases:
        with pytest.raises(OutputError, match=words):
            check_output_file(path, (".png",))
    assert check_output_file(tmp_path / "new" / "fig.png", (".png",)).parent.is_dir()
    assert os.listdir(tmp_path / "new") == []  # the write test leaves nothing behind


def test_check_output_folder(tmp_path):
    (tmp_path / "plain").write_text("x")
    with pytest.raises(OutputError, match="plain: is a file, not a folder"):
        check_output_folder(tmp_path / "plain")
    with pytest.raises(OutputError, match="plain: is a file, not a folder"):
        check_output_folder(tmp_path / "plain" / "deeper")
    assert check_output_folder(tmp_path / "a" / "b").is_dir()
