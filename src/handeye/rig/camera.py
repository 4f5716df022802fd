"""The webcam, through OpenCV's ``cv2.VideoCapture``.

A live camera (an index such as ``0``, ``/dev/video0``, a stream URL) is
opened once: ``warmup_frames`` are read and dropped (auto exposure settling),
and each capture first drops ``flush_frames`` (the frames the driver had
buffered while the arm moved), then reads ``frames_per_capture`` and returns
their per-pixel median (against flicker and sensor noise). A video file (the
emulator's camera, a recording of a bench) is a picture of the present: it
is opened afresh for every capture, ``warmup_frames`` dropped, then the same
median. A frame of the wrong size, no frame at all, or a black frame is a
:class:`handeye.rig.errors.CameraError` saying what was tried.
"""

from __future__ import annotations

import cv2
import numpy as np

from handeye.rig.config import CameraSettings
from handeye.rig.errors import CameraError

BLACK_LEVEL = 24  # a frame whose brightest pixel is below this is black (lens cap, lights off, a dead device)


class VideoSource:
    """The real capture calls: ``cv2.VideoCapture`` open, read, release."""

    def __init__(self):
        self._capture = None

    def open(self, device, width: int, height: int, stream: bool) -> bool:
        capture = cv2.VideoCapture(device)
        if not capture.isOpened():
            capture.release()
            return False
        if stream:
            capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._capture = capture
        return True

    def read(self) -> np.ndarray | None:
        if self._capture is None:
            return None
        ok, frame = self._capture.read()
        return frame if ok and frame is not None else None

    def release(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None


def median_frame(frames: list[np.ndarray]) -> np.ndarray:
    """The per-pixel median of a few frames (uint8; for an even count, the mean of the middle two, rounded half up)."""
    if len(frames) == 1:
        return frames[0]
    stack = np.stack(frames)
    if len(frames) == 3:  # the usual case, exactly and fast: max(min(a, b), min(max(a, b), c))
        a, b, c = stack
        return np.maximum(np.minimum(a, b), np.minimum(np.maximum(a, b), c))
    return np.floor(np.median(stack, axis=0) + 0.5).astype(np.uint8)


class Webcam:
    """A camera by the rig file's ``[camera]``."""

    def __init__(self, settings: CameraSettings, source: VideoSource | None = None):
        self.settings = settings
        self.source = source if source is not None else VideoSource()
        self.file = settings.is_file
        self._open = False

    @property
    def device_text(self) -> str:
        return f"camera {self.settings.device!r}"

    def _start(self) -> None:
        s = self.settings
        if not self.source.open(s.device, s.width, s.height, stream=not self.file):
            kind = "the video file" if self.file else "the device"
            raise CameraError(f"{self.device_text} cannot be opened (tried cv2.VideoCapture({s.device!r}) on {kind})")
        for k in range(s.warmup_frames):
            if self.source.read() is None:
                self.source.release()
                raise CameraError(f"{self.device_text} opened but gave no frame (read {k} of {s.warmup_frames} warm-up frames)")

    def open(self) -> None:
        """Open the camera (a live one stays open; a file is tried once now)."""
        if self._open:
            return
        self._start()
        if self.file:
            self.source.release()
        self._open = True

    def _read(self, count: int, what: str) -> list[np.ndarray]:
        frames = []
        for k in range(count):
            frame = self.source.read()
            if frame is None:
                raise CameraError(f"{self.device_text} gave no frame ({what}: {k} of {count} read)")
            frames.append(frame)
        return frames

    def capture(self) -> np.ndarray:
        """One frame: the median of ``frames_per_capture`` (H, W, 3) uint8 BGR frames."""
        if not self._open:
            self.open()
        s = self.settings
        if self.file:
            self._start()
            try:
                frames = self._read(s.frames_per_capture, "a capture from the video file")
            finally:
                self.source.release()
        else:
            self._read(s.flush_frames, "dropping buffered frames")
            frames = self._read(s.frames_per_capture, "a capture")
        for frame in frames:
            if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
                raise CameraError(f"{self.device_text} gives {frame.shape} {frame.dtype} frames, not BGR colour")
            if frame.shape[:2] != (s.height, s.width):
                raise CameraError(f"{self.device_text} gives {frame.shape[1]}x{frame.shape[0]} frames; the rig file says {s.width}x{s.height} (camera.width, camera.height)")
        frame = median_frame(frames)
        brightest = int(frame.max())
        if brightest < BLACK_LEVEL:
            raise CameraError(f"{self.device_text} gives black frames (brightest pixel {brightest} of 255): the lens cap, the lights, or another device?")
        return np.ascontiguousarray(frame)

    def close(self) -> None:
        self.source.release()
        self._open = False
