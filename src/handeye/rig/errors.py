"""The rig's two kinds of error, as the command line reports them.

:class:`RigFileError` is bad input (exit 2): a rig file or a recording that
cannot be used; the message names the file and the key. :class:`RigError` is
the work failing (exit 1): a port that cannot be opened, a controller that
does not answer, a camera that gives no frame; the message says what was
tried.
"""

from __future__ import annotations


class RigFileError(ValueError):
    """A rig file (or a recording) that cannot be used; names the file and the key."""

    def __init__(self, source: str, key: str, problem: str):
        self.source, self.key, self.problem = source, key, problem
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {problem}")


class RigError(RuntimeError):
    """The arm, its controller or its camera failed; the message says what was tried."""


class CameraError(RigError):
    """The camera cannot be opened, gives no frame, or gives black frames."""


class ReplayError(RigError):
    """A replay that departs from its recording (the first difference is named)."""
