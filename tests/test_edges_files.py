"""Output paths at their edges: device nodes, FIFOs and sockets refused by name and left as they were; symbolic
links written through; file names too long for the file system refused before any work, in one clear line."""

from __future__ import annotations

import os
import socket
import stat
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from handeye.cli import app
from handeye.files import OutputError, check_output_file, check_output_folder, write_atomic

#: the name length a file system takes on Linux (ext4, tmpfs, xfs, btrfs): the tests' tmp_path is on one
NAME_MAX = 255


def invoke(*args):
    done = CliRunner().invoke(app, [str(a) for a in args])
    assert done.exception is None or isinstance(done.exception, SystemExit), done.exception
    return done


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _socket(path: Path) -> Path:
    """A listening Unix socket at ``path`` (bound by a relative name: a socket's path is limited to 107 bytes)."""
    sock = socket.socket(socket.AF_UNIX)
    here = os.getcwd()
    os.chdir(path.parent)
    try:
        sock.bind(path.name)
    finally:
        os.chdir(here)
    sock.close()  # the socket file stays
    return path


def _device(path: Path) -> Path:
    """A character device with /dev/null's numbers, or skip where this process may not make one."""
    try:
        os.mknod(path, 0o600 | stat.S_IFCHR, os.makedev(1, 3))
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot make a device node here: {exc}")
    return path


NODES = {"FIFO": (_fifo, stat.S_ISFIFO), "socket": (_socket, stat.S_ISSOCK), "character device": (_device, stat.S_ISCHR)}


@pytest.mark.parametrize("kind", NODES)
def test_check_output_file_refuses_a_special_file_by_name_and_leaves_it(tmp_path, kind):
    make, test = NODES[kind]
    node = make(tmp_path / "out.png")
    with pytest.raises(OutputError, match=f"^{node}: is a {kind}, not a regular file$"):
        check_output_file(node, (".png",))
    with pytest.raises(OSError) as info:
        write_atomic(node, b"data")
    assert info.value.strerror == f"is a {kind}, not a regular file"
    assert test(os.lstat(node).st_mode), "the node was replaced"
    assert sorted(os.listdir(tmp_path)) == ["out.png"]  # no temporary file left beside it


def test_a_link_to_a_special_file_is_refused_naming_both(tmp_path):
    fifo = _fifo(tmp_path / "pipe")
    link = tmp_path / "out.png"
    link.symlink_to(fifo)
    with pytest.raises(OutputError, match=f"^{link}: is a link to {fifo}, a FIFO, not a regular file$"):
        check_output_file(link, (".png",))
    assert link.is_symlink() and stat.S_ISFIFO(os.stat(fifo).st_mode)


@pytest.mark.parametrize("kind", NODES)
def test_check_output_folder_refuses_a_special_file_by_name(tmp_path, kind):
    make, test = NODES[kind]
    node = make(tmp_path / "results")
    with pytest.raises(OutputError, match=f"^{node}: is a {kind}, not a folder$"):
        check_output_folder(node)
    with pytest.raises(OutputError, match=f"^{node}: is a {kind}, not a folder$"):
        check_output_folder(node / "deeper")
    assert test(os.lstat(node).st_mode)


# every output the command line takes, each refused before any work (the look-up table is never reached)
FILE_OUTPUTS = [
    (("scene", "render", "problem1", "-o", "{out}.png"), "out.png"),
    (("evolve", "problem1", "-o", "{out}.sexp"), "out.sexp"),
    (("see", "{tmp}/frame.png", "--overlay", "{out}.png"), "out.png"),
    (("show", "s+", "problem1", "-o", "{out}.gif"), "out.gif"),
    (("calibrate", "problem1", "-o", "{out}.npz"), "out.npz"),
    (("figure", "distortion", "-o", "{out}.png"), "out.png"),
]
FOLDER_OUTPUTS = [
    (("scene", "render-all", "--out", "{out}"), "out"),
    (("experiment", "problem1", "--out", "{out}"), "out"),
]


@pytest.mark.parametrize("command, name", FILE_OUTPUTS + FOLDER_OUTPUTS)
@pytest.mark.parametrize("kind", ["FIFO", "socket"])
def test_the_command_line_refuses_a_special_file_as_output(tmp_path, monkeypatch, no_table, command, name, kind):
    """`-o /dev/full` was "saved to /dev/full", the device replaced by a regular file: now exit 2, its kind named,
    the node left as it was (a FIFO and a socket here, which any user can make)."""
    monkeypatch.chdir(tmp_path)
    make, test = NODES[kind]
    node = make(tmp_path / name)
    args = [a.format(out=tmp_path / "out", tmp=tmp_path) for a in command]
    done = invoke(*args)
    folder = (command, name) in FOLDER_OUTPUTS
    assert done.exit_code == 2, done.output
    assert done.stderr.startswith(f"error: {node}: is a {kind}, not a {'folder' if folder else 'regular file'}"), done.stderr
    assert test(os.lstat(node).st_mode), "the node was replaced"
    assert os.listdir(tmp_path) == [name]


def test_the_command_line_refuses_a_device_as_output(tmp_path, no_table):
    device = _device(tmp_path / "full.png")
    done = invoke("scene", "render", "problem1", "-o", device)
    assert done.exit_code == 2 and done.stderr.startswith(f"error: {device}: is a character device, not a regular file"), done.stderr
    assert stat.S_ISCHR(os.lstat(device).st_mode)


# -- symbolic links ------------------------------------------------------------------
def test_a_link_to_a_file_is_written_through(tmp_path):
    """The link stays a link; its target, in another folder, gets the content atomically (nothing left beside either)."""
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "latest.png"
    target.write_bytes(b"old")
    link = tmp_path / "out.png"
    link.symlink_to(target)
    assert check_output_file(link, (".png",)) == link
    write_atomic(link, b"new")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_bytes() == b"new"
    assert sorted(os.listdir(tmp_path)) == ["out.png", "real"] and os.listdir(tmp_path / "real") == ["latest.png"]


def test_a_relative_link_and_a_chain_of_links_are_written_through(tmp_path):
    target = tmp_path / "target.json"
    target.write_bytes(b"{}")
    (tmp_path / "one.json").symlink_to("target.json")
    (tmp_path / "two.json").symlink_to("one.json")
    write_atomic(tmp_path / "two.json", b"[1]")
    assert target.read_bytes() == b"[1]" and (tmp_path / "one.json").is_symlink() and (tmp_path / "two.json").is_symlink()


def test_a_link_to_a_new_file_in_a_folder_that_exists_creates_the_file(tmp_path):
    (tmp_path / "real").mkdir()
    link = tmp_path / "out.png"
    link.symlink_to(tmp_path / "real" / "new.png")
    check_output_file(link, (".png",))
    write_atomic(link, b"png")
    assert link.is_symlink() and (tmp_path / "real" / "new.png").read_bytes() == b"png"


def test_the_command_line_writes_through_a_link(tmp_path):
    target = tmp_path / "render-1.png"
    link = tmp_path / "latest.png"
    link.symlink_to(target.name)
    done = invoke("scene", "render", "problem1", "-o", link)
    assert done.exit_code == 0, done.output
    assert link.is_symlink() and target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_dangling_link_and_a_loop_are_refused_by_name(tmp_path):
    dangling = tmp_path / "out.png"
    dangling.symlink_to(tmp_path / "nowhere" / "x.png")
    loop_a, loop_b = tmp_path / "a.png", tmp_path / "b.png"
    loop_a.symlink_to(loop_b)
    loop_b.symlink_to(loop_a)
    with pytest.raises(OutputError, match=f"^{dangling}: is a symbolic link to {tmp_path}/nowhere/x.png, whose folder does not exist$"):
        check_output_file(dangling, (".png",))
    with pytest.raises(OutputError, match=f"^{loop_a}: is a loop of symbolic links$"):
        check_output_file(loop_a, (".png",))
    for path in (dangling, loop_a):
        with pytest.raises(OSError):
            write_atomic(path, b"x")
        assert path.is_symlink()
    assert not (tmp_path / "nowhere").exists()
    with pytest.raises(OutputError, match="is a loop of symbolic links"):
        check_output_folder(loop_a)
    with pytest.raises(OutputError, match="which does not exist"):
        check_output_folder(dangling)
    done = invoke("scene", "render", "problem1", "-o", loop_a)
    assert done.exit_code == 2 and done.stderr.startswith(f"error: {loop_a}: is a loop of symbolic links"), done.stderr


# -- names too long ----------------------------------------------------------------------
NAME_CHARS = st.sampled_from("abcxyz019-_.é日")  # one, two and three bytes in UTF-8




@st.composite
def names(draw):
    """A file name of a drawn length in bytes (1 to 400, the 255 and 256 on either side of the limit drawn as often
    as the rest): some drawn characters, padded with "x" to that length."""
    size = draw(st.one_of(st.integers(1, 400), st.sampled_from([254, 255, 256, 257])))
    name = ""
    for char in draw(st.lists(NAME_CHARS, max_size=60)):
        if len((name + char).encode()) <= size:
            name += char
    name += "x" * (size - len(name.encode()))
    return name if name not in (".", "..") else "x" * size


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=names())
def test_a_name_is_written_or_refused_as_too_long_by_its_bytes(tmp_path, name):
    """A name of at most 255 bytes is written (its temporary file's name cut to fit); a longer one is refused by
    check_output_file and check_output_folder naming the length, not OSError "File name too long"."""
    path = tmp_path / name
    size = len(name.encode())
    if size <= NAME_MAX:
        assert check_output_file(path) == path
        write_atomic(path, b"x")
        assert path.read_bytes() == b"x"
        path.unlink()
    else:
        for check in (check_output_file, check_output_folder):
            with pytest.raises(OutputError, match=f"file name too long: a name in it is {size} bytes, at most {NAME_MAX} may be"):
                check(path)
        with pytest.raises(OutputError, match="file name too long"):
            check_output_file(path / "inner.png")
    assert not [p for p in os.listdir(tmp_path) if p != name]  # no temporary file left


@pytest.mark.parametrize("command", [
    ("scene", "render", "problem1", "-o", "{long}.png"),
    ("evolve", "problem1", "-o", "{long}.sexp"),
    ("experiment", "problem1", "--out", "{long}"),
    ("calibrate", "problem1", "-o", "{long}.npz"),
])
def test_the_command_line_refuses_a_name_too_long(tmp_path, monkeypatch, no_table, command):
    monkeypatch.chdir(tmp_path)
    long = "n" * 300
    done = invoke(*[a.format(long=long) for a in command])
    assert done.exit_code == 2, done.output
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {long}") and "file name too long" in lines[0], done.stderr
    assert os.listdir(tmp_path) == []
