"""Writing files so that a crash leaves the old file or the new one, never half of one,
and checking where a command will write before it does any work."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _umask() -> int:
    """The process's umask, read without changing it where the system allows
    (``/proc/self/status``, Linux 4.7+); otherwise set and restored at once."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path``, flush it to disk, then rename it over ``path``.

    The file gets the mode an ordinary ``open(path, "w")`` would give it
    (0o666 less the umask: 644 under umask 022), not the temporary file's 600."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), 0o666 & ~_umask())
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


class OutputError(ValueError):
    """An output path a command cannot write; the message names it and why."""


def _existing_ancestor(path: Path) -> Path:
    for parent in path.parents:
        if parent.exists():
            return parent
    return Path(".")


def _probe(folder: Path, path: Path) -> None:
    """Create (and remove) a file in ``folder``, the only sure test that it can be written."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".handeye-write-test.", dir=folder)
    except OSError as exc:
        where = "there" if folder == path else f"in {folder}"
        raise OutputError(f"{path}: cannot write {where}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_folder(path: str | Path) -> Path:
    """Make sure ``path`` is a folder that can be written, creating it (and its
    parents) if need be; :class:`OutputError` naming it otherwise."""
    path = Path(path)
    for place in (path, *path.parents):
        if place.exists():
            if not place.is_dir():
                raise OutputError(f"{place}: is a file, not a folder")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{path}: cannot create the folder: {exc.strerror or exc}") from None
    _probe(path, path)
    return path


def check_output_file(path: str | Path, suffixes: tuple[str, ...] = (), what: str = "the output") -> Path:
    """Make sure a file can be written at ``path`` before the work that makes it:
    not a folder, one of ``suffixes`` (lower case, with the dot) if any are
    given, its folder creatable and writable. Creates the folder. :class:`OutputError` otherwise."""
    path = Path(path)
    endings = suffixes[0] if len(suffixes) == 1 else ", ".join(suffixes[:-1]) + " or " + suffixes[-1] if suffixes else ""
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; {what} must be a file{' ending in ' + endings if suffixes else ''}")
    if suffixes and path.suffix.lower() not in suffixes:
        raise OutputError(f"{path}: {what} must end in {endings}")
    ancestor = _existing_ancestor(path)
    if not ancestor.is_dir():
        raise OutputError(f"{ancestor}: is a file, not a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{path}: cannot create its folder: {exc.strerror or exc}") from None
    _probe(path.parent, path)
    return path


def code_digest(*modules) -> str:
    """A short hash of the source of some modules: part of a cache key, so that a
    table or world made by other code is rebuilt rather than used."""
    import hashlib

    digest = hashlib.sha256()
    for module in modules:
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()[:16]
