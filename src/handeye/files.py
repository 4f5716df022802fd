"""Writing files so that a crash leaves the old file or the new one, never half of one,
and checking where a command will write (or what it will read) before it does any work.

Only regular files are read or written. A device node, a FIFO or a socket is refused by
name (writing over one would replace it with a regular file; reading one could block
forever). A symbolic link is followed: the link stays, its target is read or written."""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path

#: [bytes] the longest name of one file or folder where the system cannot say (Linux's NAME_MAX)
NAME_MAX = 255
#: [bytes] the longest path, where the system cannot say (Linux's PATH_MAX, its terminating zero included)
PATH_MAX = 4096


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


def _kind(mode: int) -> str:
    """What a file that is neither a regular file nor a folder is, by its ``st_mode``."""
    for test, name in ((stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"), (stat.S_ISFIFO, "FIFO"),
                       (stat.S_ISSOCK, "socket"), (stat.S_ISDOOR, "door"), (stat.S_ISPORT, "event port")):
        if test(mode):
            return name
    return "special file"


def _name_max(path: Path) -> int:
    """[bytes] the longest file name the file system holding ``path`` (or its nearest existing folder) takes."""
    for place in (path.parent, *path.parent.parents):
        try:
            return os.pathconf(place, "PC_NAME_MAX")
        except (OSError, ValueError):
            continue
    return NAME_MAX


def _long_name(path: Path) -> str | None:
    """Why ``path`` cannot be a file name on this system (one of its names, or the whole, too long), or None."""
    longest = max(path.parts, key=lambda part: len(os.fsencode(part)), default="")
    size, limit = len(os.fsencode(longest)), _name_max(path)
    if size > limit:
        return f"file name too long: a name in it is {size} bytes, at most {limit} may be"
    try:
        path_max = os.pathconf("/", "PC_PATH_MAX")
    except (OSError, ValueError, AttributeError):
        path_max = PATH_MAX
    if len(os.fsencode(str(path))) >= path_max:
        return f"path too long: {len(os.fsencode(str(path)))} bytes, under {path_max} must be"
    return None


class InputError(ValueError):
    """An input path that is not a regular file a command can read; the message names it and why
    (``problem`` alone, without the path, for callers that name the file their own way)."""

    def __init__(self, path: str | Path, problem: str):
        self.path, self.problem = str(path), problem
        super().__init__(f"{path}: {problem}")


def check_input_file(path: str | Path, missing: str = "no such file", folder: str = "is a folder, not a file") -> Path:
    """``path`` if it is a regular file (or a link to one); :class:`InputError` naming it otherwise: ``missing``,
    ``folder``, a device node, FIFO or socket ("is a FIFO, not a regular file"), a dangling link or a link loop,
    a name too long, a folder that cannot be entered."""
    path = Path(path)
    too_long = _long_name(path)
    if too_long:
        raise InputError(path, too_long)
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        if os.path.islink(path):
            raise InputError(path, f"is a symbolic link to {os.readlink(path)}, which does not exist") from None
        raise InputError(path, missing) from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError(path, "is a loop of symbolic links") from None
        if exc.errno == errno.ENAMETOOLONG:
            raise InputError(path, "file name too long") from None
        raise InputError(path, f"cannot be read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        raise InputError(path, folder)
    if not stat.S_ISREG(mode):
        raise InputError(path, f"is a {_kind(mode)}, not a regular file")
    return path


def utf8_problem(exc: UnicodeDecodeError, kind: str = "") -> str:
    """What a file's bytes are, said plainly, when they are not UTF-8 text: UTF-16 or UTF-32 (by a byte-order
    mark, or by the zero bytes of mostly-ASCII text), or the first byte that is not UTF-8 and its line."""
    data = bytes(exc.object)
    what = f"not UTF-8 {kind} text" if kind else "not UTF-8 text"
    for mark, name in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"), (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16")):
        if data.startswith(mark):
            return f"{what}: it is {name}, by its byte-order mark; save it as UTF-8"
    head = data[:200]
    if len(head) >= 4 and (head[1::2].count(0) > len(head) // 4 or head[0::2].count(0) > len(head) // 4):
        return f"{what}: it looks like UTF-16 (every other byte zero); save it as UTF-8"
    line = data[: exc.start].count(b"\n") + 1
    column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
    return f"{what}: byte 0x{data[exc.start]:02x} at line {line}, column {column} is not UTF-8"


def _output_target(path: Path) -> Path:
    """Where writing ``path`` puts the bytes: ``path`` itself, or, when it is a symbolic link, the file the link
    leads to (which may not exist yet, in a folder that does). OSError (its ``strerror`` the reason) otherwise:
    a loop of links, or a link into a folder that does not exist."""
    if not os.path.islink(path):
        return path
    target = Path(os.path.realpath(path))
    try:
        os.stat(path)
    except FileNotFoundError:
        if not target.parent.is_dir():
            raise OSError(errno.ENOENT, f"is a symbolic link to {os.readlink(path)}, whose folder does not exist", str(path)) from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OSError(errno.ELOOP, "is a loop of symbolic links", str(path)) from None
        raise
    return target


def _not_regular(path: Path, target: Path) -> str | None:
    """Why the existing file at ``target`` (``path``, or where its link leads) cannot be written over, or None."""
    try:
        mode = os.stat(target).st_mode
    except (FileNotFoundError, NotADirectoryError):  # a new file (or one under a file, which the folder check names)
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    kind = _kind(mode)
    return f"is a {kind}, not a regular file" if target == path else f"is a link to {target}, a {kind}, not a regular file"


def _temp_prefix(name: str) -> str:
    """The temporary file's name before its random part: the file's own name, cut short enough for the
    random part and ``.part`` to fit in a file name."""
    while len(os.fsencode(name)) > NAME_MAX - 24:
        name = name[:-1]
    return name + "."


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path``, flush it to disk, then rename it over ``path``.

    The file gets the mode an ordinary ``open(path, "w")`` would give it
    (0o666 less the umask: 644 under umask 022), not the temporary file's 600.
    A symbolic link is written through (its target gets the content, the
    link stays); a device node, FIFO or socket is not written over: OSError
    whose ``strerror`` says what it is."""
    path = Path(path)
    target = _output_target(path)
    problem = _not_regular(path, target)
    if problem:
        raise OSError(errno.EINVAL, problem, str(path))
    if target is path:
        path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(target.name), suffix=".part", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), 0o666 & ~_umask())
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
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


def _check_name(path: Path) -> None:
    too_long = _long_name(path)
    if too_long:
        raise OutputError(f"{path}: {too_long}")


def check_output_folder(path: str | Path) -> Path:
    """Make sure ``path`` is a folder that can be written, creating it (and its
    parents) if need be; :class:`OutputError` naming it otherwise."""
    path = Path(path)
    _check_name(path)
    for place in (path, *path.parents):
        if os.path.islink(place) and not place.exists():
            try:
                os.stat(place)
            except OSError as exc:
                why = "is a loop of symbolic links" if exc.errno == errno.ELOOP else f"is a symbolic link to {os.readlink(place)}, which does not exist"
                raise OutputError(f"{place}: {why}") from None
        if place.exists():
            if not place.is_dir():
                mode = os.stat(place).st_mode
                raise OutputError(f"{place}: is a {'file' if stat.S_ISREG(mode) else _kind(mode)}, not a folder")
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
    given, its folder creatable and writable. Creates the folder. :class:`OutputError` otherwise.

    A regular file or a new path only: a device node, FIFO or socket is refused
    by name; a symbolic link is checked where it leads (a file, or a new path in a
    folder that exists), a dangling one into no folder or a loop refused."""
    path = Path(path)
    endings = suffixes[0] if len(suffixes) == 1 else ", ".join(suffixes[:-1]) + " or " + suffixes[-1] if suffixes else ""
    _check_name(path)
    try:
        target = _output_target(path)
    except OSError as exc:
        raise OutputError(f"{path}: {exc.strerror}") from None
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; {what} must be a file{' ending in ' + endings if suffixes else ''}")
    problem = _not_regular(path, target)
    if problem:
        raise OutputError(f"{path}: {problem}")
    if suffixes and path.suffix.lower() not in suffixes:
        raise OutputError(f"{path}: {what} must end in {endings}")
    if target is not path:
        _probe(target.parent, path)
        return path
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
