"""Stopping the worker pool (Ctrl-C) returns even when a worker dies halfway through sending a result.

The failure this guards against: a worker killed while it writes a result leaves half a message in the pool's
result pipe; concurrent.futures' manager thread, woken by the first half, then waits for the rest for ever, and
``shutdown`` (and the interpreter's exit) with it. Seen as a Ctrl-C of ``experiment`` that hung until a second
Ctrl-C (about once in 15 tries). Here the half message is written on purpose, so the case is met every time.
"""

from __future__ import annotations

import os
import struct
import sys
import threading
import time

import pytest

from handeye.study.experiment import RunPool
from handeye.study.trials import _TrialPool


def _half_a_result() -> None:
    """In a worker: the header of a 1,000-byte message and 3 bytes of it on the pool's result pipe, then death."""
    frame = sys._getframe()
    while frame is not None and "result_queue" not in frame.f_locals:
        frame = frame.f_back
    assert frame is not None, "not in a concurrent.futures worker"
    writer = frame.f_locals["result_queue"]._writer
    os.write(writer.fileno(), struct.pack("!i", 1000) + b"abc")
    time.sleep(1.0)  # the manager thread reads the header and waits in recv for the rest
    os._exit(1)


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def _stop_within(pool, seconds: float) -> bool:
    done = threading.Event()
    thread = threading.Thread(target=lambda: (pool.stop(), done.set()), daemon=True)
    thread.start()
    return done.wait(seconds)


@pytest.mark.parametrize("make", [lambda: RunPool([], 2), lambda: _TrialPool(2)], ids=["RunPool", "TrialPool"])
def test_stop_returns_after_a_worker_died_halfway_through_a_result(make):
    pool = make()
    assert pool.call(_sleep, 0.0).result(timeout=60) == 0.0  # the workers are up
    pool.call(_half_a_result)
    busy = pool.call(_sleep, 30.0)  # the other worker, mid-task
    time.sleep(0.5)  # the half message is in the pipe
    assert _stop_within(pool, 30.0), "stop() hung on the half-written result"
    assert busy.done()


def test_stop_of_a_healthy_pool_mid_task_returns_at_once_and_ends_every_task():
    pool = RunPool([], 2)
    futures = [pool.call(_sleep, 30.0) for _ in range(6)]
    time.sleep(1.0)
    started = time.perf_counter()
    assert _stop_within(pool, 25.0)
    assert time.perf_counter() - started < 25.0  # not the 30 s tasks' end
    assert all(f.done() and (f.cancelled() or f.exception() is not None) for f in futures)  # none ran to its end
