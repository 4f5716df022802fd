"""Worker processes that Ctrl-C does not reach: every process pool of the project is started from :func:`spawn_context`.

Ctrl-C in a terminal sends SIGINT to the whole process group, workers included. A worker's
initializer can ignore it, but a spawned worker runs its imports first (numpy, numba, OpenCV:
about a second), and a SIGINT in that window raised KeyboardInterrupt in the import and printed
its traceback (seen in CI, one try in many). So the worker is started with SIGINT blocked in the
thread that starts it: a signal mask is inherited across fork and exec, and Python does not
unblock it, so the worker never takes SIGINT at all. The parent's own SIGINT, if one comes while
the mask is set (a few milliseconds), stays pending and is taken as soon as the mask is restored:
nothing is lost, and stopping the workers stays the parent's job."""

from __future__ import annotations

import signal
from multiprocessing.context import SpawnContext, SpawnProcess


class _QuietProcess(SpawnProcess):
    def start(self) -> None:
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            super().start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class _QuietSpawnContext(SpawnContext):
    Process = _QuietProcess


_CONTEXT = _QuietSpawnContext()


def spawn_context() -> SpawnContext:
    """The "spawn" start method, with SIGINT blocked in the started processes (see the module's text)."""
    return _CONTEXT
