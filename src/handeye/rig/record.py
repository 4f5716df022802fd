"""Recording a rig session and replaying it without the rig.

A recording holds every command sent to the servo controller, every reply
(an empty one when it timed out), every camera open, frame and release, each
timestamped [s from the start], a lost port where it happened, and the rig
file the session ran on. ``--rig replay:recording.npz`` runs the same
commands against it: each command sent must be the recorded one byte for
byte, or the replay stops with a :class:`handeye.rig.errors.ReplayError`
naming the first difference; replies and frames come from the recording; the
driver's waits take no time.

The file is an ``.npz`` (``np.savez_compressed``): ``meta`` (JSON: format,
handeye version, the rig file's text and path), ``events`` (JSON: a list of
``[t, kind, payload]``: ``tx`` and ``rx`` with the bytes as a latin-1 string,
``lost`` with the error's text, ``open`` with ``[device, opened]``, ``frame``
with the frame's index or null for a failed read, ``release``) and
``frames`` ((N, H, W, 3) uint8).
"""

from __future__ import annotations

import contextlib
import io
import json
import time
import zipfile
from pathlib import Path

import numpy as np

from handeye.rig.errors import ReplayError, RigFileError
from handeye.rig.servo import PortLost

FORMAT = 1
_active: list["Recorder"] = []


class Recorder:
    """Collects one session's events; :meth:`save` writes them."""

    def __init__(self, path: Path, rig_text: str = "", rig_source: str = ""):
        self.path = Path(path)
        self.rig_text, self.rig_source = rig_text, rig_source
        self.events: list[list] = []
        self.frames: list[np.ndarray] = []
        self._start = time.monotonic()

    def add(self, kind: str, payload) -> None:
        self.events.append([round(time.monotonic() - self._start, 6), kind, payload])

    def link(self, inner) -> "RecordingLink":
        return RecordingLink(inner, self)

    def source(self, inner) -> "RecordingSource":
        return RecordingSource(inner, self)

    def save(self) -> Path:
        from handeye import __version__
        from handeye.files import write_atomic

        meta = {"format": FORMAT, "handeye": __version__, "rig_file": self.rig_text, "rig_source": self.rig_source, "events": len(self.events), "frames": len(self.frames)}
        frames = np.stack(self.frames) if self.frames else np.zeros((0, 1, 1, 3), np.uint8)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), events=np.frombuffer(json.dumps(self.events).encode(), np.uint8), frames=frames)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        return write_atomic(self.path, buffer.getvalue())


class RecordingLink:
    """A serial link that records what passes."""

    def __init__(self, inner, recorder: Recorder):
        self.inner, self.recorder = inner, recorder
        self.url = getattr(inner, "url", "?")

    def write(self, data: bytes) -> None:
        self.recorder.add("tx", data.decode("latin-1"))
        try:
            self.inner.write(data)
        except PortLost as exc:
            self.recorder.add("lost", str(exc))
            raise

    def read_reply(self, size: int, until: bytes | None = None, quiet: float | None = None) -> bytes:
        try:
            reply = self.inner.read_reply(size, until=until, quiet=quiet)
        except PortLost as exc:
            self.recorder.add("lost", str(exc))
            raise
        self.recorder.add("rx", reply.decode("latin-1"))
        return reply

    def close(self) -> None:
        self.inner.close()


class RecordingSource:
    """A video source that records every frame it gives."""

    def __init__(self, inner, recorder: Recorder):
        self.inner, self.recorder = inner, recorder

    def open(self, device, width: int, height: int, stream: bool) -> bool:
        ok = self.inner.open(device, width, height, stream)
        self.recorder.add("open", [device, bool(ok)])
        return ok

    def read(self):
        frame = self.inner.read()
        if frame is None:
            self.recorder.add("frame", None)
        else:
            self.recorder.add("frame", len(self.recorder.frames))
            self.recorder.frames.append(frame.copy())
        return frame

    def release(self) -> None:
        self.inner.release()
        self.recorder.add("release", None)


@contextlib.contextmanager
def recording(path: Path):
    """While active, every rig session opened (:class:`handeye.study.rig.RealRig`) is recorded to ``path``
    (written when the block ends, whether it ends well or not; when no session was opened, nothing is written
    and a recording already at ``path`` stays)."""
    recorder = Recorder(Path(path))
    _active.append(recorder)
    try:
        yield recorder
    finally:
        _active.remove(recorder)
        if recorder.rig_text:  # a session was opened: its record, however it ended; else the file is left as it was
            recorder.save()


def active_recorder() -> Recorder | None:
    return _active[-1] if _active else None


# -- replay -----------------------------------------------------------------------
class Recording:
    """A recording read back and checked."""

    def __init__(self, path: str | Path):
        from handeye.files import InputError, check_input_file

        self.path = Path(path)
        where = str(self.path)
        try:
            check_input_file(self.path, missing="no such recording", folder="is a folder, not a recording")
        except InputError as exc:
            raise RigFileError(where, "", exc.problem) from None
        try:
            with open(self.path, "rb") as handle:
                head = handle.read(4)
        except OSError as exc:
            raise RigFileError(where, "", f"cannot be read: {exc.strerror or exc}") from None
        if head != b"PK\x03\x04":  # np.load would take it for a .npy array or a pickle, and say so
            raise RigFileError(where, "", "not a handeye recording (.npz): one is written by `handeye rig record -o FILE.npz`")
        try:
            with np.load(self.path, allow_pickle=False) as data:
                meta = json.loads(bytes(data["meta"]).decode())
                events = json.loads(bytes(data["events"]).decode())
                frames = data["frames"]
        except KeyError:
            raise RigFileError(where, "", "not a rig recording (it lacks the meta, events and frames arrays a recording holds)") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, UnicodeDecodeError) as exc:
            raise RigFileError(where, "", f"not a readable rig recording ({exc.__class__.__name__}: {exc}); corrupt or truncated?") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise RigFileError(where, "meta.format", f"recording format {meta.get('format') if isinstance(meta, dict) else None!r}, this version reads {FORMAT}")
        if not isinstance(meta.get("rig_file"), str) or not meta["rig_file"]:
            raise RigFileError(where, "meta.rig_file", "the recording holds no rig file")
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise RigFileError(where, "frames", f"must be (N, H, W, 3) uint8, got {frames.shape} {frames.dtype}")
        kinds = {"tx", "rx", "lost", "open", "frame", "release"}
        if not isinstance(events, list):
            raise RigFileError(where, "events", "must be a list")
        for i, event in enumerate(events):
            if not (isinstance(event, list) and len(event) == 3 and isinstance(event[0], (int, float)) and event[1] in kinds):
                raise RigFileError(where, f"events[{i}]", f"is not [time, kind, payload] with a known kind: {event!r}"[:200])
            if event[1] == "frame" and event[2] is not None and not (isinstance(event[2], int) and 0 <= event[2] < len(frames)):
                raise RigFileError(where, f"events[{i}]", f"names frame {event[2]!r}, the recording has {len(frames)}")
            if event[1] in ("tx", "rx") and not isinstance(event[2], str):
                raise RigFileError(where, f"events[{i}]", "bytes must be a string")
        self.meta, self.events, self.frames = meta, events, frames
        self.cursor = 0
        self.sent = 0

    def rig(self):
        """The rig file the session ran on."""
        from handeye.rig.config import parse_rig

        return parse_rig(self.meta["rig_file"], source=f"{self.path} (recorded {self.meta.get('rig_source') or 'rig file'})")

    def _describe(self, event) -> str:
        kind, payload = event[1], event[2]
        return {"tx": f"sent {payload.encode('latin-1')!r}", "rx": f"received {payload.encode('latin-1')!r}", "lost": "lost the port",
                "open": f"opened the camera {payload!r}", "frame": "read a frame", "release": "released the camera"}[kind]

    def next(self, want: str, doing: str):
        if self.cursor >= len(self.events):
            raise ReplayError(f"replay of {self.path}: the recording ends after {len(self.events)} events, but the driver {doing}")
        event = self.events[self.cursor]
        if event[1] != want and not (want == "rx" and event[1] == "lost"):
            raise ReplayError(f"replay of {self.path}: event {self.cursor} differs from the recording: the driver {doing}, the recording {self._describe(event)}")
        self.cursor += 1
        return event

    def link(self) -> "ReplayLink":
        return ReplayLink(self)

    def source(self) -> "ReplaySource":
        return ReplaySource(self)


class ReplayLink:
    """A serial link answered from a recording; a command that differs is refused."""

    def __init__(self, recording: Recording):
        self.recording = recording
        self.url = f"replay:{recording.path}"

    def write(self, data: bytes) -> None:
        r = self.recording
        if r.cursor < len(r.events) and r.events[r.cursor][1] == "lost":
            r.cursor += 1
            raise PortLost(r.events[r.cursor - 1][2])
        event = r.next("tx", f"sent {data!r}")
        recorded = event[2].encode("latin-1")
        r.sent += 1
        if recorded != data:
            raise ReplayError(f"replay of {r.path}: command {r.sent} (event {r.cursor - 1}) differs from the recording: sent {data!r}, recorded {recorded!r}")

    def read_reply(self, size: int, until: bytes | None = None, quiet: float | None = None) -> bytes:
        event = self.recording.next("rx", "read a reply")
        if event[1] == "lost":
            raise PortLost(event[2])
        return event[2].encode("latin-1")

    def close(self) -> None:
        pass


class ReplaySource:
    """Camera frames from a recording."""

    def __init__(self, recording: Recording):
        self.recording = recording

    def open(self, device, width: int, height: int, stream: bool) -> bool:
        event = self.recording.next("open", f"opened the camera {device!r}")
        return bool(event[2][1])

    def read(self):
        event = self.recording.next("frame", "read a frame")
        return None if event[2] is None else self.recording.frames[event[2]].copy()

    def release(self) -> None:
        r = self.recording
        if r.cursor < len(r.events) and r.events[r.cursor][1] == "release":
            r.cursor += 1
        # a release the recording does not have (the replay ended sooner) is harmless


class ReplayClock:
    """The time a replay pretends it is: advanced only by the driver's own waits."""

    def __init__(self):
        self.now = 0.0

    def sleep(self, seconds: float) -> None:
        self.now += max(0.0, seconds)

    def __call__(self) -> float:
        return self.now


def open_io(rigfile, recording: "Recording | None" = None):
    """(link, video source, sleep, clock) for a rig session: the real port and camera (recorded when a
    :func:`recording` is active), or a recording's replay."""
    from handeye.rig.camera import VideoSource
    from handeye.rig.servo import SerialLink

    if recording is not None:
        clock = ReplayClock()
        return recording.link(), recording.source(), clock.sleep, clock
    s = rigfile.servo
    link, source = SerialLink(s.port, s.baud, s.timeout_ms / 1000), VideoSource()
    recorder = active_recorder()
    if recorder is not None:
        recorder.rig_text, recorder.rig_source = rigfile.text, rigfile.source
        link, source = recorder.link(link), recorder.source(source)
    return link, source, time.sleep, time.monotonic
