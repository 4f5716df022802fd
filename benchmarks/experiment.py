"""Benchmark (issue 15): one GP run inside ``experiment``, everything
included; the whole ``experiment`` command; the compiled kernel against the
pure-Python reference interpreter (tests/reference.py) on the same programs.

- per run inside ``experiment``: ``run_experiment`` on one core (workers=1)
  with the world loaded from the cache, breeding, evaluation, statistics and
  the database writes, at 20 and at 20 + N runs: (T(20 + N) - T(20)) / N.
  Target <= 15 ms.
- ``handeye experiment problem1 --runs 20 --workers 1``, whole command,
  caches warm, median of 3. Target <= 2 s.
- kernel against reference: the same 400 random programs of generation 0 on
  problem 1, run by the compiled kernel and by the reference interpreter.

    .venv/bin/python benchmarks/experiment.py [--extra 200] [--scene problem1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--extra", type=int, default=200, help="runs beyond the first 20")
    parser.add_argument("--scene", default="problem1")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import numpy as np

    from handeye.gp.evolve import GPConfig
    from handeye.gp.operators import initial_population
    from handeye.simulator.execute import Simulator
    from handeye.study.database import Results
    from handeye.study.experiment import run_experiment
    from handeye.study.worlds import prepare

    world = prepare(args.scene).world
    with tempfile.TemporaryDirectory() as tmp:
        warm = Results(Path(tmp) / "warm.sqlite")
        run_experiment(world, warm, "warm", args.scene, runs=2, seed=99, workers=1)  # compiled code loaded
        warm.close()
        timings = {}
        for runs in (20, 20 + args.extra):
            db = Results(Path(tmp) / f"r{runs}.sqlite")
            started = time.perf_counter()
            cpu = time.process_time()
            run_experiment(prepare(args.scene).world, db, "bench", args.scene, runs=runs, seed=0, workers=1)
            timings[runs] = (time.perf_counter() - started, time.process_time() - cpu)
            db.close()
    per_run = (timings[20 + args.extra][0] - timings[20][0]) / args.extra
    per_run_cpu = (timings[20 + args.extra][1] - timings[20][1]) / args.extra

    commands = []
    with tempfile.TemporaryDirectory() as tmp:
        handeye = str(Path(sys.executable).with_name("handeye"))
        for k in range(3):
            started = time.perf_counter()
            done = subprocess.run([handeye, "experiment", args.scene, "--runs", "20", "--workers", "1", "--out", str(Path(tmp) / f"c{k}")], capture_output=True, text=True)
            commands.append(time.perf_counter() - started)
            if done.returncode:
                raise SystemExit(done.stderr)

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from reference import reference_run

    programs = initial_population(np.random.default_rng(5), 400, 40, 100)
    simulator = Simulator(world)
    simulator.run_many(programs[:4])
    started = time.perf_counter()
    simulator.run_many(programs)
    compiled = time.perf_counter() - started
    started = time.perf_counter()
    for p in programs:
        reference_run(world, p)
    reference = time.perf_counter() - started

    print(json.dumps({
        "scene": args.scene,
        "per_run_in_experiment_ms": round(1000 * per_run, 1),
        "per_run_in_experiment_cpu_ms": round(1000 * per_run_cpu, 1),
        "experiment_20_runs_seconds": {"first": round(timings[20][0], 2), "with_extra": round(timings[20 + args.extra][0], 2)},
        "command_runs20_workers1_seconds_median": round(statistics.median(commands), 2),
        "command_seconds": [round(c, 2) for c in commands],
        "kernel_400_programs_seconds": round(compiled, 4),
        "reference_400_programs_seconds": round(reference, 2),
        "kernel_speedup": round(reference / compiled, 0),
        "load_average": os.getloadavg(),
    }, indent=2))


if __name__ == "__main__":
    main()
