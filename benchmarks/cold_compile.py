"""numba's cold start: the first GP run, random search run and robust run of a process whose compiled-code cache
is empty, each timed in a fresh process (``NUMBA_CACHE_DIR`` a new empty folder), for this code and, with
``--against COMMIT``, for that commit's (its ``src`` checked out in a temporary git worktree, put first on the
path), alternated ``--repeats`` times. The world comes from the table and world caches (made when missing).

This is the compile a new user's first command pays once per process (every worker of a pool compiles too, so
a cold ``reproduce`` pays it on each of its workers); with the cache warm it is gone.

    .venv/bin/python benchmarks/cold_compile.py [--against 7abb914] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# run in the child: prints {"gp": s, "random": s, "robust": s}
_CHILD = """
import json, time
from handeye.study.worlds import prepare
from handeye.study.rig import Rig
from handeye.simulator.execute import Simulator
from handeye.simulator.perturb import Perturbation
from handeye.gp.evolve import evolve, GPConfig
from handeye.gp.random_search import random_search
if __name__ == "__main__":
    sim = Simulator(prepare("problem1", kinematics="table", rig=Rig(), log=lambda m: None).world)
    out = {}
    for name, run in (("gp", lambda: evolve(sim, GPConfig(), seed=1)), ("random", lambda: random_search(sim, GPConfig(), seed=1)),
                      ("robust", lambda: evolve(sim, GPConfig(), seed=1, perturbation=Perturbation()))):
        started = time.perf_counter()
        run()
        out[name] = round(time.perf_counter() - started, 2)
    print(json.dumps(out))
"""


def first_runs(src: Path) -> dict:
    """The three first runs' seconds in a fresh process with an empty numba cache, importing handeye from ``src``."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as here:
        script = Path(here) / "first_runs.py"
        script.write_text(_CHILD)
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(src))
        done = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, check=True)
        return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", help="a commit to time the same way, alternated with this code")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    rows = {"this": []}
    with tempfile.TemporaryDirectory() as folder:
        other = None
        if args.against:
            other = Path(folder) / "other"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(other), args.against], check=True)
            rows[args.against] = []
        try:
            for _ in range(args.repeats):
                rows["this"].append(first_runs(ROOT / "src"))
                if other is not None:
                    rows[args.against].append(first_runs(other / "src"))
        finally:
            if other is not None:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)], check=False)
    print(json.dumps({"first_runs_seconds": rows}, indent=1))


if __name__ == "__main__":
    main()
