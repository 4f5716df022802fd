"""Benchmark: one GP run of problem 1 (400 programs, 10 generations) on one
core, once the per-scene cache exists; one robust run (the same, each program
on K = 8 perturbed episodes, issue 7); the per-scene cache build; and the
whole-command start-up.

Targets (issue 4): run median <= 0.1 s; cache <= 5 s; start-up <= 1.5 s.
The robust run has no target; it does K times the runs, without the cycle
shortcut (slips and noise make runs random).

    .venv/bin/python benchmarks/evolve.py [--runs 20] [--robust-runs 5] [--scene problem1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--robust-runs", type=int, default=5)
    parser.add_argument("--scene", default="problem1")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from handeye.gp.evolve import GPConfig, evolve
    from handeye.kinematics.table import cache_dir
    from handeye.simulator.execute import Simulator
    from handeye.simulator.perturb import Perturbation
    from handeye.study.worlds import prepare

    prepare(args.scene)  # the table (built if missing) and the world cache
    for path in (cache_dir() / "worlds").glob("world-*.npz"):
        path.unlink()  # time the world's build from the table and the image
    started = time.perf_counter()
    world = prepare(args.scene).world
    cache_seconds = time.perf_counter() - started
    simulator = Simulator(world)
    evolve(simulator, GPConfig(), seed=10_000)  # compiled code warm
    times, solved = [], 0
    for seed in range(args.runs):
        started = time.perf_counter()
        result = evolve(simulator, GPConfig(), seed=seed)
        times.append(time.perf_counter() - started)
        solved += result.solved
    perturbation = Perturbation()  # K = 8
    evolve(simulator, GPConfig(), seed=10_000, perturbation=perturbation)  # compiled code warm
    robust_times, robust_solved = [], 0
    for seed in range(args.robust_runs):
        started = time.perf_counter()
        result = evolve(simulator, GPConfig(), seed=seed, perturbation=perturbation)
        robust_times.append(time.perf_counter() - started)
        robust_solved += result.solved
    command = [sys.executable, "-m", "handeye.cli", "run", "(if-not see? s- e+)", args.scene]
    subprocess.run(command, capture_output=True)  # caches warm
    startups = []
    for _ in range(5):
        started = time.perf_counter()
        subprocess.run(command, capture_output=True, check=True)
        startups.append(time.perf_counter() - started)
    print(json.dumps({
        "scene": args.scene,
        "runs": args.runs,
        "run_median_s": round(statistics.median(times), 4),
        "run_min_s": round(min(times), 4),
        "run_max_s": round(max(times), 4),
        "solved": solved,
        "robust_episodes": perturbation.episodes,
        "robust_runs": args.robust_runs,
        "robust_run_median_s": round(statistics.median(robust_times), 4),
        "robust_run_min_s": round(min(robust_times), 4),
        "robust_run_max_s": round(max(robust_times), 4),
        "robust_solved": robust_solved,
        "world_cache_s": round(cache_seconds, 2),
        "command_startup_median_s": round(statistics.median(startups), 2),
    }))


if __name__ == "__main__":
    main()
