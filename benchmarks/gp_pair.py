"""Whole GP runs (``evolve``) against an earlier commit's, paired in one process.

The other commit's ``gp/evolve.py``, ``gp/operators.py`` and ``simulator/execute.py`` are loaded from git as modules
of their own (its ``evolve`` breeding with its own operators and driving its own kernel through its own
``Simulator``; the modules they import besides are this code's), and each side's runs of the same seeds are
alternated, a batch at a time; the figure is the median of the per-pair ratios (this code's time over the
other's; see benchmarks/_paired.py). Both sides' results are asserted equal, run for run (``RunResult.to_json``).
Also counts the programs this code's runs hand to the kernel (a child that inherits its parent's run is not run).

    .venv/bin/python benchmarks/gp_pair.py HEAD~1 [--pairs 15] [--runs 10] [--robust]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from handeye.gp import evolve as gp
from handeye.gp.evolve import GPConfig
from handeye.simulator import execute
from handeye.simulator.perturb import Perturbation
from handeye.study.rig import Rig
from handeye.study.worlds import prepare

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _paired import module_at, paired  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit", help="the commit whose GP run to compare with (e.g. the previous release)")
    parser.add_argument("--pairs", type=int, default=15)
    parser.add_argument("--runs", type=int, default=10, help="GP runs (seeds) in each timed batch")
    parser.add_argument("--problems", default="problem1,problem3")
    parser.add_argument("--robust", action="store_true", help="robust runs (16 episodes, the default perturbation) instead of the paper's exact ones")
    args = parser.parse_args()
    rows = []
    perturbation = Perturbation() if args.robust else None
    with tempfile.TemporaryDirectory() as folder:
        old_execute = module_at(args.commit, "src/handeye/simulator/execute.py", Path(folder))
        old_gp = module_at(args.commit, "src/handeye/gp/evolve.py", Path(folder))
        old_gp.operators = module_at(args.commit, "src/handeye/gp/operators.py", Path(folder))  # its own breeding too
        for name in args.problems.split(","):
            world = prepare(name, kinematics="table", rig=Rig(), log=lambda m: None).world
            new_sim, old_sim = execute.Simulator(world), old_execute.Simulator(world)
            seeds = [np.random.SeedSequence([0, k]) for k in range(args.runs)]

            def batch(module, sim):
                return [module.evolve(sim, GPConfig(), seed=s, perturbation=perturbation).to_json() for s in seeds]

            assert batch(gp, new_sim) == batch(old_gp, old_sim), f"{name}: runs differ from {args.commit}'s"
            handed = _programs_run(new_sim, lambda: batch(gp, new_sim), args.robust)
            rows.append({"problem": name, "robust": args.robust, "programs_run_per_gp_run": handed / args.runs,
                         **paired({"new": lambda: batch(gp, new_sim), "old": lambda: batch(old_gp, old_sim)}, args.pairs)})
            print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"commit": args.commit, "pairs": args.pairs, "runs": args.runs, "rows": rows}))


def _programs_run(sim, call, robust: bool) -> int:
    """The programs ``call`` has ``sim``'s kernel run (those it gives a known outcome are not counted)."""
    name = "run_episodes_flat" if robust else "run_flat"
    real = getattr(sim, name)
    count = [0]

    def spy(codes, offsets, *rest):
        at = 2 if robust else 1  # run_flat(codes, offsets, cover, source, known), run_episodes_flat(codes, offsets, episodes, cover, source, known)
        source = rest[at] if len(rest) > at else None  # a program with a source is not run
        count[0] += len(offsets) - 1 - (0 if source is None else int(np.sum(source >= 0)))
        return real(codes, offsets, *rest)

    setattr(sim, name, spy)
    try:
        call()
    finally:
        delattr(sim, name)
    return count[0]


if __name__ == "__main__":
    sys.exit(main())
