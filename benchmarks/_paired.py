"""What the paired benchmarks share: another commit's module loaded from git, and two calls timed alternately.

This machine's speed swings between two levels (about 1.6 times apart) every few seconds, and from day to day, so
two versions timed in separate processes differ by the machine more than by the code. The paired benchmarks run
both versions in one process on the same inputs, alternated call by call, and report the median of the per-pair
ratios (this code's time over the other's)."""

from __future__ import annotations

import importlib.util
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def module_at(commit: str, path: str, folder: Path):
    """The module in file ``path`` (from the repository's root) as it was at ``commit``, loaded as a module of its own."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:{path}"], capture_output=True, text=True, check=True).stdout
    file = folder / f"{Path(path).stem}_{commit.replace('/', '_')}.py"
    file.write_text(text)
    spec = importlib.util.spec_from_file_location(file.stem, file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[file.stem] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def paired(calls: dict, pairs: int) -> dict:
    """``calls`` {"new": f, "old": g} run alternately ``pairs`` times: the median per-pair ratio and each one's median [ms]."""
    times = {k: [] for k in calls}
    for _ in range(pairs):
        for k, call in calls.items():
            started = time.perf_counter()
            call()
            times[k].append(time.perf_counter() - started)
    new, old = times["new"], times["old"]
    return {"ratio": statistics.median(n / o for n, o in zip(new, old)), "new_ms": 1e3 * statistics.median(new), "old_ms": 1e3 * statistics.median(old)}
