"""``handeye ablate``: the paper's ambiguous readings measured at scale.

For each problem, N runs (1,000 by default) of GP under each variant of
:data:`handeye.semantics.VARIANTS` (the default reading, each reading flipped
one at a time, and release 0.1's readings by name), and N runs of random
search at GP's cost under the same readings (random search does not depend
on the fitness formula or the size pressure, so variants that differ only
there share one). For each: P(M, 0), the effort with its Wilson and
bootstrap 95% intervals, random search's effort, their ratio, the size of
the best 40 of the final generation (solved runs, as the paper's Table 1),
and the bootstrap probability that the paper's ordering E(P2) < E(P1) <
E(P3) holds, with its verdict.

Every run goes to the results database as it finishes: a killed ablation
started again on the same folder goes on where it stopped.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable

import numpy as np

from handeye.gp.evolve import GPConfig
from handeye.semantics import DEFAULT, VARIANTS, Semantics
from handeye.study.database import Results
from handeye.study.experiment import Interrupted, RunPool, run_experiment
from handeye.grading.statistics import bootstrap_effort_interval, effort_ordering, effort_report

PAPER_ORDER = ("problem2", "problem1", "problem3")  # the paper: "The problem 2 is easiest ... The problem 3 is hardest"


def random_semantics(semantics: Semantics) -> Semantics:
    """The readings random search runs under: the fitness and size pressure
    only rank programs, which random search never uses to choose."""
    return replace(semantics, fitness=DEFAULT.fitness, size_pressure=DEFAULT.size_pressure)


def effort_summary(records: list[dict], config: GPConfig, seed: int = 0) -> dict:
    """P(M, 0), Koza's effort with its Wilson and bootstrap intervals, and the
    size of the best 40 (mean over solved runs) of one set of runs."""
    first = [r["solved_generation"] for r in records]
    generations = config.generations - 1
    report = effort_report(first, config.population, generations)
    koza = report.effort_koza
    boot = bootstrap_effort_interval(first, config.population, generations, seed=seed, convention="koza", resamples=2_000)
    sizes = [float(np.mean(r["elite_sizes"])) for r in records if r["solved_generation"] is not None]
    return {
        "runs": len(records),
        "solved": report.solved,
        "p0": report.p_success[0],
        "p_final": report.p_success[-1],
        "effort": None if math.isinf(koza.effort) else koza.effort,
        "effort_generation": koza.generation,
        "p_star": koza.p_success,
        "effort_ci": {
            "wilson": None if koza.wilson is None else [_finite(koza.wilson.effort_lower), _finite(koza.wilson.effort_upper)],
            "bootstrap": [_finite(boot.lower), _finite(boot.upper)],
        },
        "size": float(np.mean(sizes)) if sizes else None,
        "first_solved": first,
        "sizes": [float(np.mean(r["elite_sizes"])) if r["solved_generation"] is not None else None for r in records],
    }


def _finite(value):
    return None if value is None or (isinstance(value, float) and not math.isfinite(value)) else value


def ablate(
    worlds: dict,
    results: Results,
    *,
    runs: int = 1000,
    seed: int = 0,
    config: GPConfig = GPConfig(),
    workers: int = 2,
    variants: dict[str, Semantics] = VARIANTS,
    progress_factory: Callable[[str], Callable[[int, int], None]] | None = None,
    status: Callable[[str], None] = lambda m: None,
) -> dict:
    """The ablation over ``worlds`` (problem name -> SimWorld); the JSON of ``handeye ablate``.

    Ctrl-C: :class:`Interrupted` counting the runs of the whole ablation (GP and random search, every variant and
    problem), the experiments finished before the one interrupted in full."""
    started = time.perf_counter()
    out_variants = []
    random_cache: dict[tuple, dict] = {}
    experiments = len(variants) * len(worlds) + len({(problem, random_semantics(s)) for s in variants.values() for problem in worlds})
    finished = 0  # experiments of this ablation run to their end
    pool = RunPool(list(worlds.values()), workers) if workers > 1 else None
    try:
        for name, semantics in variants.items():
            problems = {}
            for problem, world in worlds.items():
                bar = progress_factory(f"{name}: {problem} GP") if progress_factory else None
                gp = run_experiment(world, results, f"{problem}/ablate", problem, runs=runs, seed=seed, config=config, workers=workers, progress=bar, semantics=semantics, pool=pool)
                finished += 1
                key = (problem, random_semantics(semantics))
                if key not in random_cache:
                    bar = progress_factory(f"{name}: {problem} random search") if progress_factory else None
                    rs = run_experiment(world, results, f"{problem}/random", problem, runs=runs, seed=seed, config=config, workers=workers, progress=bar, semantics=random_semantics(semantics), method="random", pool=pool)
                    finished += 1
                    random_cache[key] = effort_summary(rs, config, seed)
                gp_summary = effort_summary(gp, config, seed)
                random = random_cache[key]
                ratio = None if gp_summary["effort"] is None or random["effort"] is None else gp_summary["effort"] / random["effort"]
                problems[problem] = {
                    "runs": gp_summary["runs"], "solved": gp_summary["solved"], "p0": gp_summary["p0"], "p_final": gp_summary["p_final"],
                    "effort": gp_summary["effort"], "effort_ci": gp_summary["effort_ci"],
                    "random_effort": random["effort"], "random_effort_ci": random["effort_ci"], "random_solved": random["solved"],
                    "effort_ratio": ratio, "size": gp_summary["size"],
                    "_first": gp_summary["first_solved"],
                }
                effort = lambda e: "none (no run solved)" if e is None else f"{e:,}"  # noqa: E731
                status(f"{name}: {problem}: P(M,0) {gp_summary['p0']:.3f}, effort {effort(gp_summary['effort'])}, random search {effort(random['effort'])}")
            order = [p for p in PAPER_ORDER if p in problems]
            ordering = None
            if len(order) == len(PAPER_ORDER):
                ordering = effort_ordering({p: problems[p]["_first"] for p in order}, order, config.population, config.generations - 1, seed=seed, resamples=2_000)
            for p in problems.values():
                p.pop("_first")
            out_variants.append({
                "name": name, "semantics": semantics.to_json(), "problems": problems,
                "p_order": None if ordering is None else ordering["p_order"], "order": ordering,
            })
    except BaseException as exc:
        if pool is not None:
            pool.stop()
        if isinstance(exc, Interrupted):
            raise Interrupted(finished * runs + exc.saved, experiments * runs) from None
        raise
    if pool is not None:
        pool.close()
    return {"runs": runs, "seed": seed, "config": {"population": config.population, "generations": config.generations}, "variants": out_variants, "seconds": time.perf_counter() - started}


def write(path: Path, data: dict) -> None:
    import json

    from handeye.files import write_atomic

    write_atomic(Path(path), json.dumps(data, indent=2).encode())
