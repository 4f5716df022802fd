"""Issue 13's measurements of robust evolution and the robust study (seed 0, runs seeded [0, k]).

``sweep``: P(solved) by generation for robust evolution's selection rules and starts on the paper's 20, 20 and 40
runs per problem; each run's best program (its best solution if it has one) run on 200 fresh episodes (reach,
contact, reached without contact). One line of JSON per run; a summary at the end.

    .venv/bin/python benchmarks/robust.py sweep --variants cost/0,solved/0,solved/10,cost/10 --generations 30 --out sweep.jsonl

A variant ranking/exact/N has a seeded start of N pool draws (the pool: the distinct best solutions of ``--pool-runs``
paper-style runs, 1000 as Table 1 at scale's), e.g. ``--variants solved/10/40,solved/10/100,solved/10/200``.

``table``: reproduce's robust stage called directly: paper-style runs (10 generations) and robust runs, then
paper, control and robust programs (5 each) on the lab's robot from 50 perturbed starts; prints the README's
robust block, the gains and the seconds of each part.

    .venv/bin/python benchmarks/robust.py table --generations 30 --ranking solved --exact 10 --out table.json

With ``--pool-draws N`` the robust runs have a seeded start: N programs each, drawn by the run's seed from the distinct best
solutions of ``--pool-runs`` (1000) paper-style runs (Table 1 at scale's; the paper's runs are their first), and the
paper-style seconds are those of all of them.

Both use 2 worker processes; their seconds grow when other jobs share the cores.
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from handeye.gp.evolve import GPConfig, evolve
from handeye.simulator.execute import CONTACTS, REACHED, Simulator, motion_commands_bound
from handeye.simulator.perturb import Perturbation, sample_episodes
from handeye.study.rig import Rig
from handeye.study.worlds import prepare

RUNS = {"problem1": 20, "problem2": 20, "problem3": 40}
_SIMULATORS: dict = {}
_POOLS: dict = {}  # a seeded start's pool, parsed once per worker


def _simulator(name: str) -> Simulator:
    if name not in _SIMULATORS:
        _SIMULATORS[name] = Simulator(prepare(name, kinematics="table", rig=Rig(), log=lambda m: None).world)
    return _SIMULATORS[name]


def _sweep_run(name: str, ranking: str, exact: int, generations: int, run: int, pool: tuple = (), draws: int = 0) -> dict:
    from handeye.program import parse

    sim = _simulator(name)
    if pool and pool not in _POOLS:
        _POOLS.clear()
        _POOLS[pool] = [parse(p) for p in pool]
    started = time.perf_counter()
    result = evolve(sim, GPConfig(generations=generations), seed=np.random.SeedSequence([0, run]), perturbation=replace(Perturbation(), ranking=ranking, exact_generations=exact),
                    pool=_POOLS.get(pool, ()) if draws else (), pool_draws=draws)
    program = result.best_solution if result.best_solution is not None else result.best_program
    episodes = sample_episodes(sim.world, Perturbation(episodes=200), np.random.default_rng([7, run]), commands=motion_commands_bound([program]))
    out = sim.run_episodes([program], episodes)[0]
    reach, contact = out[:, REACHED] > 0, out[:, CONTACTS] > 0
    return {"problem": name, "variant": f"{ranking}/exact{exact}" + (f"/draws{draws}" if draws else ""), "run": run, "solved_generation": result.solved_generation, "generations": generations,
            "fresh_reach": float(reach.mean()), "fresh_contact": float(contact.mean()), "fresh_strict": float((reach & ~contact).mean()),
            "seconds": time.perf_counter() - started}


def sweep(args) -> None:
    from handeye.study.experiment import solution_pool

    variants = [(v.split("/")[0], int(v.split("/")[1]), int(v.split("/")[2]) if v.count("/") == 2 else 0) for v in args.variants.split(",")]
    rows = []
    with ProcessPoolExecutor(args.workers) as pool, open(args.out, "w") as f:
        pools = {}
        for n in args.problems.split(","):
            if any(d for _, _, d in variants):  # a seeded start's pool: the distinct solutions of the paper-style runs at scale
                m = args.pool_runs
                pools[n] = tuple(solution_pool(list(pool.map(_gp_run, [n] * m, [10] * m, [None] * m, range(m), chunksize=max(1, m // 40)))))
        jobs = [(n, r, e, args.generations, k, pools.get(n, ()) if d else (), d) for n in args.problems.split(",") for r, e, d in variants for k in range(RUNS[n])]
        for row in pool.map(_sweep_run, *zip(*jobs)):
            rows.append(row)
            f.write(json.dumps(row) + "\n")
            f.flush()
    groups = collections.defaultdict(list)
    for row in rows:
        groups[(row["problem"], row["variant"])].append(row)
    for (name, variant), group in groups.items():
        marks = [g for g in (9, 19, 24, 29, 39, 49, 59) if g < args.generations]
        solved = [sum(r["solved_generation"] is not None and r["solved_generation"] <= g for r in group) for g in marks]
        print(name, variant, " ".join(f"gen {g}: {s}/{len(group)}" for g, s in zip(marks, solved)),
              f"best programs on fresh episodes: reach {np.mean([r['fresh_reach'] for r in group]):.2f} contact {np.mean([r['fresh_contact'] for r in group]):.2f} "
              f"solved {np.mean([r['fresh_strict'] for r in group]):.2f}; {np.mean([r['seconds'] for r in group]):.1f} s per run")


def _gp_run(name: str, generations: int, perturbation, run: int, pool: tuple = (), pool_draws: int = 0) -> dict:
    from handeye.program import parse
    from handeye.study.experiment import run_one

    if pool and pool not in _POOLS:
        _POOLS.clear()
        _POOLS[pool] = [parse(p) for p in pool]
    return run_one(_simulator(name), GPConfig(generations=generations), 0, run, perturbation, pool=_POOLS.get(pool, ()), pool_draws=pool_draws)


def table(args) -> None:
    from handeye.lab.scene import load_scene
    from handeye.study.experiment import summarise
    from handeye.presentation.markdown import blocks
    from handeye.grading.verdicts import gains
    from handeye.study.robust import style_margin, trial_programs
    from handeye.study.transfer import select_programs

    from handeye.study.experiment import solution_pool

    perturbation = replace(Perturbation(), ranking=args.ranking, exact_generations=args.exact)
    results = {"robust_generations": args.generations, "perturbation": perturbation.to_json(), "pool_draws": args.pool_draws, "pool_runs": args.pool_runs, "problems": {}}
    rows, gain_rows = [], []
    with ProcessPoolExecutor(args.workers) as pool:
        for name in args.problems.split(","):
            n = RUNS[name]
            t0 = time.perf_counter()
            scale = max(n, args.pool_runs) if args.pool_draws else n  # Table 1 at scale's runs: the paper's n are the first
            at_scale = list(pool.map(_gp_run, [name] * scale, [10] * scale, [None] * scale, range(scale), chunksize=max(1, scale // 40)))
            paper = at_scale[:n]
            seed_pool = tuple(solution_pool(at_scale)) if args.pool_draws else ()
            t1 = time.perf_counter()
            robust = list(pool.map(_gp_run, [name] * n, [args.generations] * n, [perturbation] * n, range(n), [seed_pool] * n, [args.pool_draws] * n))
            t2 = time.perf_counter()
            styles = {}
            for style, records, generations in (("paper", paper, 10), ("control", paper, 10), ("robust", robust, args.generations)):
                transfer = trial_programs(load_scene(name), select_programs(records, 5), rig=Rig(), trials=50, seed=0, workers=args.workers,
                                          reach_margin=style_margin(style, perturbation.reach_margin))
                styles[style] = {"statistics": summarise(records, GPConfig(generations=generations))["statistics"], "transfer": transfer}
                st = styles[style]["statistics"]
                rows.append({"problem": name, "style": style, "solved": st["solved"], "runs": st["runs"], "effort_koza": st["effort"]["koza"]["effort"],
                             **{k: transfer[k] for k in ("programs", "starts", "trials", "successes", "rate", "interval", "reach_margin")}})
            t3 = time.perf_counter()
            gain_rows.append({"problem": name, **gains(styles)})
            results["problems"][name] = {"styles": styles, "gains": gain_rows[-1], "seconds": {"paper_gp": t1 - t0, "robust_gp": t2 - t1, "transfer": t3 - t2}, "pool": len(seed_pool),
                                         "robust_solved_generations": [r["solved_generation"] for r in robust],
                                         "robust_programs": [text for _, text in select_programs(robust, 5)],
                                         "robust_programs_in_pool": sum(text in seed_pool for _, text in select_programs(robust, 5))}
            print(name, "seconds", {k: round(v, 1) for k, v in results["problems"][name]["seconds"].items()}, flush=True)
            with open(args.out, "w") as f:
                json.dump(results, f, indent=1)
    print(blocks({"problems": {}, "beyond": {"perturbation": perturbation.to_json()}, "beyond_tables": {"robust": rows, "robust_gains": gain_rows}})["robust"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("sweep")
    s.add_argument("--variants", default="cost/0,solved/0,solved/10,cost/10", help="ranking/exact_generations[/pool draws], comma-separated")
    s.add_argument("--generations", type=int, default=30)
    s.add_argument("--pool-runs", type=int, default=1000, help="for variants ranking/exact/draws: paper-style runs whose distinct best solutions are the pool")
    s.add_argument("--out", default="robust-sweep.jsonl")
    t = sub.add_parser("table")
    t.add_argument("--generations", type=int, default=30)
    t.add_argument("--ranking", default="solved")
    t.add_argument("--exact", type=int, default=10)
    t.add_argument("--pool-draws", type=int, default=0, help="a seeded start: programs each robust run draws from the pool (0: none)")
    t.add_argument("--pool-runs", type=int, default=1000, help="with --pool-draws: paper-style runs whose distinct best solutions are the pool (Table 1 at scale's)")
    t.add_argument("--out", default="robust-table.json")
    for p in (s, t):
        p.add_argument("--problems", default="problem1,problem2,problem3")
        p.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    sweep(args) if args.command == "sweep" else table(args)


if __name__ == "__main__":
    main()
