"""Worker processes are started with SIGINT blocked, so Ctrl-C cannot reach them even while they import."""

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
