"""Benchmark: the full default look-up table sweep (every lattice pose, 3
repeats) on the simulated lab: render, capture and vision per pose.

Target (issue 15): <= 45 s on this 2-core machine (issue 3's was 90 s).

Prints the wall-clock seconds; the CPU seconds the workers spent (user +
system, from ``getrusage`` of the finished worker processes: unlike the wall
clock, it does not grow when other jobs share the cores); both per frame;
and the load average before and after, to say how busy the machine was.
``--workers 1`` sweeps in this process instead (its own CPU time is
reported).

    .venv/bin/python benchmarks/calibrate.py [--repeats 3] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time

from handeye.lab.scene import load_scene
from handeye.study.rig import Rig, table_for


def _cpu_seconds(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as cache:
        os.environ["HANDEYE_CACHE"] = cache
        scene = load_scene("problem1")
        who = resource.RUSAGE_CHILDREN if args.workers > 1 else resource.RUSAGE_SELF
        cpu_started = _cpu_seconds(who)
        started = time.perf_counter()
        table, _, _ = table_for(scene, Rig(), repeats=args.repeats, workers=args.workers, rebuild=True)
        seconds = time.perf_counter() - started
        cpu = _cpu_seconds(who) - cpu_started
        frames = table.repeats * table.points.shape[0] * table.points.shape[1] * table.points.shape[2]
        print(json.dumps({
            "seconds": round(seconds, 1),
            "cpu_seconds": round(cpu, 1),
            "frames": frames,
            "us_per_frame_per_worker": round(seconds / frames * args.workers * 1e6, 1),
            "cpu_us_per_frame": round(cpu / frames * 1e6, 1),
            "known": int(table.known.sum()),
            "moves": table.moves,
            "workers": args.workers,
            "repeats": args.repeats,
            "load_average_before": [round(v, 2) for v in load_before],
            "load_average_after": [round(v, 2) for v in os.getloadavg()],
        }))


if __name__ == "__main__":
    main()
