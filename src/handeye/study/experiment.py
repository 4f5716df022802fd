"""Many seeded GP runs of one scene, and Koza's statistics over them (paper,
section 6): steps 2 and 3 of ``handeye reproduce``.

Run ``k`` of an experiment with seed ``S`` is seeded by
``SeedSequence([S, k])``, so a run's result depends on (S, k) alone, never on
how many workers share the experiment or in which order they finish.
"""

from __future__ import annotations

import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict
from multiprocessing import get_context
from typing import Callable

import numpy as np

from handeye.gp.evolve import GPConfig, evolve
from handeye.program import to_sexpr
from handeye.simulator.execute import Simulator
from handeye.simulator.perturb import Perturbation
from handeye.simulator.world import SimWorld
from handeye.study.database import Results
from handeye.study.statistics import effort_report

_WORKER: dict = {}


def _init_worker(world: SimWorld) -> None:
    _WORKER["simulator"] = Simulator(world)


def run_one(simulator: Simulator, config: GPConfig, seed: int, run: int, perturbation: Perturbation | None = None) -> dict:
    """One seeded run as a plain record (what the database stores); with a
    ``perturbation``, robust evolution."""
    started = time.perf_counter()
    result = evolve(simulator, config, seed=np.random.SeedSequence([seed, run]), perturbation=perturbation)
    return {
        "run": run,
        "seed": [seed, run],
        "solved_generation": result.solved_generation,
        "best_program": to_sexpr(result.best_program),
        "best_cost": result.best_cost,
        "first_solution": to_sexpr(result.first_solution) if result.first_solution is not None else None,
        "best_solution": to_sexpr(result.best_solution) if result.best_solution is not None else None,
        "elite_sizes": result.elite_sizes,
        "generations": [asdict(g) for g in result.generations],
        "seconds": time.perf_counter() - started,
    }


def _run_in_worker(config: GPConfig, seed: int, run: int, perturbation: Perturbation | None = None) -> dict:
    return run_one(_WORKER["simulator"], config, seed, run, perturbation)


def _run_with_world(world: SimWorld, config: GPConfig, seed: int, run: int, perturbation: Perturbation | None = None) -> dict:
    """A run on a Dask worker: the world comes scattered, the simulator is made here."""
    key = world.source_hash
    if _WORKER.get("key") != key:
        _WORKER["key"], _WORKER["simulator"] = key, Simulator(world)
    return run_one(_WORKER["simulator"], config, seed, run, perturbation)


def run_experiment(
    world: SimWorld,
    results: Results,
    name: str,
    scene: str,
    *,
    runs: int,
    seed: int = 0,
    config: GPConfig = GPConfig(),
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    dask: str | object | None = None,
    perturbation: Perturbation | None = None,
) -> list[dict]:
    """Run the runs not yet in ``results`` and return every run, in order.

    Each finished run is written to the database at once, so an interrupted
    experiment started again does only the runs it had not finished. With
    ``dask`` (a scheduler address or a ``distributed.Client``) the runs go to
    an existing Dask cluster instead of local worker processes. With a
    ``perturbation`` the runs are robust evolution; it is part of the
    experiment's recorded configuration.
    """
    settings = asdict(config) if perturbation is None else {**asdict(config), "perturbation": perturbation.to_json()}
    experiment = results.experiment(name, scene, world.kinematics, settings, seed, world.source_hash)
    todo = [k for k in range(runs) if k not in results.finished_runs(experiment)]
    done = runs - len(todo)
    if progress:
        progress(done, runs)
    if todo and dask is not None:
        from distributed import Client, as_completed

        client = dask if isinstance(dask, Client) else Client(dask)
        try:
            scattered = client.scatter(world, broadcast=True)
            futures = {client.submit(_run_with_world, scattered, config, seed, k, perturbation, pure=False): k for k in todo}
            for future in as_completed(futures):
                k = futures[future]
                results.add_run(experiment, k, future.result())
                done += 1
                if progress:
                    progress(done, runs)
        finally:
            if not isinstance(dask, Client):
                client.close()
    elif todo and workers <= 1:
        simulator = Simulator(world)
        for k in todo:
            results.add_run(experiment, k, run_one(simulator, config, seed, k, perturbation))
            done += 1
            if progress:
                progress(done, runs)
    elif todo:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_init_worker, initargs=(world,)) as pool:
            pending = {pool.submit(_run_in_worker, config, seed, k, perturbation): k for k in todo}
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    k = pending.pop(future)
                    results.add_run(experiment, k, future.result())
                    done += 1
                    if progress:
                        progress(done, runs)
    return [r for r in results.runs(experiment) if r["run"] < runs]


def summarise(records: list[dict], config: GPConfig) -> dict:
    """Koza's statistics over the runs (the JSON of ``handeye experiment``)."""
    first = [r["solved_generation"] for r in records]
    report = effort_report(first, config.population, config.generations - 1)
    data = report.to_json()
    return {
        "runs": len(records),
        "solved": sum(g is not None for g in first),
        "p_success": data["p_success"],
        "effort": data["effort"],
        "statistics": data,
        "best_programs": [r["best_program"] for r in records],
        "solved_generations": first,
        "mean_size_top_final": [float(np.mean(r["elite_sizes"])) for r in records],
    }
