"""Worker processes that Ctrl-C does not reach, and that never outlive the process that started them: every
process pool of the project is started from :func:`spawn_context`.

Ctrl-C in a terminal sends SIGINT to the whole process group, workers included. A worker's initializer can
ignore it, but a spawned worker runs its imports first (numpy, numba, OpenCV: about a second), and a SIGINT in
that window raised KeyboardInterrupt in the import and printed its traceback (seen in CI, one try in many). So
a worker is started with SIGINT blocked in the thread that starts it: a signal mask is inherited across fork
and exec, and Python does not unblock it, so the worker never takes SIGINT at all. Stopping the workers is the
parent's job (:meth:`handeye.study.experiment.RunPool.stop`).

The mask covers the starting thread only, so the parent still takes a Ctrl-C at once (another of its threads
receives it and Python raises KeyboardInterrupt in the main thread), also while a worker is being started,
which can take a few tenths of a second (the pool's start-up arguments, a world of megabytes, are written to
the new worker). A worker so started may not yet be in the pool's list, and the parent's stop cannot reach it;
so each worker watches its parent, and ends when the parent has ended (:func:`_watch_parent`), as it would
have ended on the SIGINT before."""

from __future__ import annotations

import os
import signal
import threading
from multiprocessing import parent_process
from multiprocessing.context import SpawnContext, SpawnProcess


def _watch_parent() -> None:
    """In a worker: a daemon thread that ends the process when its parent is gone (its sentinel becomes ready)."""
    parent = parent_process()
    if parent is None:
        return

    def watch() -> None:
        parent.join()  # waits on the parent's sentinel: returns when the parent process has ended
        os._exit(1)

    threading.Thread(target=watch, name="handeye-parent-watch", daemon=True).start()


class _QuietProcess(SpawnProcess):
    def start(self) -> None:
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, ())  # read first: an interrupt cannot leave the mask changed
        try:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            super().start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)

    def run(self) -> None:
        _watch_parent()
        super().run()


class _QuietSpawnContext(SpawnContext):
    Process = _QuietProcess


_CONTEXT = _QuietSpawnContext()


def spawn_context() -> SpawnContext:
    """The "spawn" start method, with SIGINT blocked in the started processes and each ending with its parent
    (see the module's text)."""
    return _CONTEXT
