"""Worker processes are started with SIGINT blocked, so Ctrl-C cannot reach them even while they import."""

import os
import signal
from concurrent.futures import ProcessPoolExecutor

from handeye.processes import spawn_context


def _sigint_blocked_here() -> bool:
    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])


def test_a_worker_starts_with_sigint_blocked_and_the_parent_mask_is_restored():
    before = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    with ProcessPoolExecutor(max_workers=1, mp_context=spawn_context()) as pool:
        assert pool.submit(_sigint_blocked_here).result(timeout=120) is True
    assert signal.pthread_sigmask(signal.SIG_BLOCK, []) == before


def test_a_sigint_sent_to_a_starting_worker_is_not_taken():
    """The worker is signalled before its imports can have finished; it still answers, with no KeyboardInterrupt."""
    import os

    context = spawn_context()
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        future = pool.submit(_sigint_blocked_here)
        for process in list(pool._processes.values()):
            os.kill(process.pid, signal.SIGINT)
        assert future.result(timeout=120) is True


ORPHAN_SCRIPT = """
import os, sys, time
from concurrent.futures import ProcessPoolExecutor
from handeye.processes import spawn_context

if __name__ == "__main__":
    pool = ProcessPoolExecutor(max_workers=1, mp_context=spawn_context())
    print(pool.submit(os.getpid).result(timeout=120), flush=True)
    pool.submit(time.sleep, 600)
    os._exit(0)  # the parent dies without stopping its pool, as a parent stopped before it could list a worker
"""


def test_a_worker_ends_when_its_parent_has_ended(tmp_path):
    """A worker its parent never stopped (here the parent simply dies) does not live on: it ends within seconds."""
    import subprocess
    import sys
    import time

    script = tmp_path / "orphan.py"
    script.write_text(ORPHAN_SCRIPT)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180)
    worker = int(done.stdout.split()[0])
    deadline = time.time() + 30
    while time.time() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
    os.kill(worker, signal.SIGKILL)
    raise AssertionError(f"worker {worker} outlived its parent by 30 s")
