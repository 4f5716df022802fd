"""``python -m handeye.study.differential check|gap``: the differential or the gap on random programs and stored solutions, as JSON."""

from __future__ import annotations

import numpy as np

from handeye.semantics import DEFAULT
from handeye.study.differential.harness import HarnessError, scene_harness
from handeye.study.differential.analysis import differential, gap_summary, ideal_gap
from handeye.study.differential.store import database_solutions


def main(argv=None) -> int:
    """``python -m handeye.study.differential check|gap [--programs N] [--database PATH] [--problems ...] [--out FILE]``:
    ``check`` runs the differential (harness on the lab's ground truth, or on the cached table with
    ``--table``), ``gap`` the ideal robot's gap (table and model), on N random programs per problem
    (seeded) and, with ``--database``, on every solution stored there; JSON to ``--out`` or stdout."""
    import argparse
    import json
    import sys
    import time

    from handeye.gp.operators import initial_population

    parser = argparse.ArgumentParser(prog="python -m handeye.study.differential")
    parser.add_argument("what", choices=("check", "gap"))
    parser.add_argument("--programs", type=int, default=500)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--database", default=None)
    parser.add_argument("--problems", nargs="+", default=["problem1", "problem2", "problem3"])
    parser.add_argument("--table", action="store_true", help="check: on the cached look-up table (swept if missing) instead of the ground truth")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    try:
        solutions = database_solutions(args.database) if args.database else []
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    report: dict = {"what": args.what, "programs": args.programs, "seed": args.seed, "database": args.database, "problems": {}}
    for problem in args.problems:
        started = time.time()
        randoms = initial_population(np.random.default_rng([args.seed, args.problems.index(problem)]), args.programs, *DEFAULT.initial_sizes) if args.programs else []
        stored = [s for s in solutions if s["scene"] == problem]
        row: dict = {}
        if args.what == "check":
            table = None
            if args.table:
                from handeye.lab.scene import load_scene
                from handeye.study.rig import table_for

                table, _, _ = table_for(load_scene(problem))
            harness = scene_harness(problem, table)
            row["random"] = differential(harness, randoms)
            groups: dict = {}
            for s in stored:
                groups.setdefault(s["semantics"], []).append(s["program"])
            row["solutions"] = [differential(harness, programs, semantics) for semantics, programs in groups.items()]
        else:
            if randoms:
                row["random"] = gap_summary(ideal_gap(problem, randoms))
            if stored:
                groups = {}
                for s in stored:
                    groups.setdefault(s["semantics"], []).append(s["program"])
                row["solutions"] = {semantics.label(): {"programs": len(programs), **gap_summary(ideal_gap(problem, programs, semantics=semantics))} for semantics, programs in groups.items()}
        row["seconds"] = round(time.time() - started, 1)
        report["problems"][problem] = row
        print(f"{problem}: {row['seconds']} s", file=sys.stderr, flush=True)
    text = json.dumps(report, indent=1, default=str)
    if args.out:
        from handeye.files import OutputError, check_output_file, write_atomic

        try:
            write_atomic(check_output_file(args.out, (".json",), "--out"), text.encode())
        except (OutputError, OSError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
