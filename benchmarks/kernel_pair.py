"""The simulator's kernel against an earlier commit's, paired in one process.

This machine's speed swings between two levels (about 1.6 times apart) every few seconds, and from day to day, so
two kernels timed in separate processes differ by the machine more than by the code. Here both kernels run in one
process on the same arrays, alternated call by call, and the figure is the median of the per-pair ratios
(this code's time over the other's). The other commit's ``simulator/execute.py`` is loaded from git as a module of
its own. Both kernels' outcomes are asserted equal.

    .venv/bin/python benchmarks/kernel_pair.py ad5a655 --pairs 40

``exact``: the paper's runs (``_run_many``) of 4,000 generation-0 programs; ``episodes``: robust evolution's
(``_run_episodes``) of 400 programs bred from solutions, on 16 episodes. Uses the cached table and worlds (made
when missing: the table sweep takes about a minute).
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from handeye.gp.evolve import GPConfig, evolve
from handeye.gp.operators import breed_population, initial_flat
from handeye.simulator import execute
from handeye.simulator.execute import Simulator, flatten, motion_commands_bound_flat
from handeye.simulator.perturb import Perturbation, sample_episodes
from handeye.study.rig import Rig
from handeye.study.worlds import prepare

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _paired import module_at, paired  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit", help="the commit whose kernel to compare with (e.g. the previous release)")
    parser.add_argument("--pairs", type=int, default=40)
    parser.add_argument("--problems", default="problem1,problem3")
    parser.add_argument("--cover", action="store_true", help="also time this kernel recording coverage against it without")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        old = module_at(args.commit, "src/handeye/simulator/execute.py", Path(folder))
        for name in args.problems.split(","):
            sim = Simulator(prepare(name, kinematics="table", rig=Rig(), log=lambda m: None).world)
            codes, offsets = initial_flat(np.random.default_rng(5), 4000, 40, 60)
            exact = (codes, offsets, *sim._arrays, sim._start, sim._limits)
            # robust evolution's programs: bred from the solutions of 30 paper-style runs
            solutions = [r.best_solution for r in (evolve(sim, GPConfig(), seed=np.random.SeedSequence([0, k])) for k in range(30)) if r.best_solution is not None]
            rng = np.random.default_rng(5)
            elite = [solutions[i] for i in rng.integers(0, len(solutions), 40)]
            bred, bred_offsets = flatten(breed_population(rng, elite, 160, 100, 100, 1000))
            episodes = sample_episodes(sim.world, Perturbation(), np.random.default_rng(3), commands=motion_commands_bound_flat(bred, bred_offsets, sim.limits))
            flags = np.stack([sim.flags_for_margin(float(m), episodes.reach_margin) for m in episodes.margins])
            robust = (bred, bred_offsets, flags, sim._arrays[1], episodes.starts, sim._limits, episodes.slips, episodes.noise)
            for kind, fn, arguments in (("exact", "_run_many", exact), ("episodes", "_run_episodes", robust)):
                new_fn, old_fn = _without_cover(getattr(execute, fn), kind), _without_cover(getattr(old, fn), kind)
                assert np.array_equal(new_fn(*arguments), old_fn(*arguments)), f"{name} {kind}: outcomes differ from {args.commit}'s"
                rows.append({"problem": name, "runs": kind, **paired({"new": lambda: new_fn(*arguments), "old": lambda: old_fn(*arguments)}, args.pairs)})
                print(json.dumps(rows[-1]), flush=True)
                if args.cover and _takes_cover(getattr(execute, fn)):  # the same kernel recording each program's coverage, against it without
                    covering = getattr(execute, fn)
                    cover = np.zeros(arguments[0].shape[0], np.uint8)
                    none = _no_source(kind)
                    assert np.array_equal(covering(*arguments, cover, *none), new_fn(*arguments))
                    rows.append({"problem": name, "runs": kind + "+cover", **paired({"new": lambda: covering(*arguments, cover, *none), "old": lambda: new_fn(*arguments)}, args.pairs)})
                    print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"commit": args.commit, "pairs": args.pairs, "rows": rows}))


def _takes_cover(fn) -> bool:
    return "cover" in inspect.signature(fn.py_func).parameters


def _no_source(kind: str):
    """No known outcomes: an empty ``source`` and ``known`` (2-D for exact runs, 3-D for episodes)."""
    return np.zeros(0, np.int64), np.zeros((0, 9) if kind == "exact" else (0, 1, 9))


def _without_cover(fn, kind: str):
    """A kernel called as before coverage came (kernels since then take ``cover, source, known`` last: None, none)."""
    if _takes_cover(fn):
        none = _no_source(kind)
        return lambda *a: fn(*a, None, *none)
    return fn


if __name__ == "__main__":
    sys.exit(main())
