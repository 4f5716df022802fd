"""Experiments: many seeded runs of one scene (GP, or random search at GP's
cost), and Koza's statistics over them (paper, section 6).

Run ``k`` of an experiment with seed ``S`` is seeded by
``SeedSequence([S, k])``, so a run's result depends on (S, k) alone, never on
how many workers share the experiment, how the runs are chunked, or in which
order they finish.

Runs go to worker processes in chunks (a few dozen runs per task), and a
:class:`RunPool` can serve many experiments (the ablation's, the
reproduction's) without starting its processes again. Each finished chunk is
written to the database at once; Ctrl-C stops the workers and raises
:class:`Interrupted` with what was saved.
"""

from __future__ import annotations

import hashlib
import math
import signal
import threading
import time
from contextlib import contextmanager
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict
from collections.abc import Sequence
from typing import Callable

import numpy as np

from handeye.gp.evolve import GPConfig, check_pool, evolve
from handeye.gp.random_search import random_search
from handeye.processes import spawn_context
from handeye.program import parse, to_sexpr
from handeye.semantics import DEFAULT, Semantics
from handeye.simulator.execute import Simulator
from handeye.simulator.perturb import Perturbation
from handeye.simulator.world import SimWorld
from handeye.study.database import Results
from handeye.grading.statistics import effort_report

METHODS = ("gp", "random")

_WORKER: dict = {"worlds": {}, "simulators": {}}


class Interrupted(Exception):
    """Ctrl-C during an experiment: the workers are stopped; ``saved`` of ``total`` runs are in the database."""

    def __init__(self, saved: int, total: int):
        super().__init__(f"interrupted: {saved} of {total} runs saved; run the same command again to go on")
        self.saved, self.total = saved, total


def _simulator(world: SimWorld, semantics: Semantics) -> Simulator:
    key = (world.source_hash, semantics)
    sims = _WORKER["simulators"]
    if key not in sims:
        sims[key] = Simulator(world, semantics=semantics)
    return sims[key]


def run_one(simulator: Simulator, config: GPConfig, seed: int, run: int, perturbation: Perturbation | None = None, method: str = "gp",
            pool: Sequence = (), pool_draws: int = 0) -> dict:
    """One seeded run as a plain record (what the database stores): GP (with
    a ``perturbation``, robust evolution; with ``pool`` and ``pool_draws``, a
    seeded start, see :func:`handeye.gp.evolve.evolve`) or random search."""
    started = time.perf_counter()
    sequence = np.random.SeedSequence([seed, run])
    if method == "random":
        result = random_search(simulator, config, seed=sequence)
    else:
        result = evolve(simulator, config, seed=sequence, perturbation=perturbation, pool=_parsed(pool), pool_draws=pool_draws)
    return {
        "run": run,
        "seed": [seed, run],
        "solved_generation": result.solved_generation,
        "best_program": to_sexpr(result.best_program),
        "best_cost": result.best_cost,
        "first_solution": to_sexpr(result.first_solution) if result.first_solution is not None else None,
        "best_solution": to_sexpr(result.best_solution) if result.best_solution is not None else None,
        "elite_sizes": result.elite_sizes,
        "generations": [dict(vars(g)) for g in result.generations],  # its fields are numbers and a string: asdict's deep copy is not needed
        "seconds": time.perf_counter() - started,
    }


def _init_worker(worlds: list[SimWorld]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it stops the workers
    for world in worlds:
        _WORKER["worlds"][world.source_hash] = world


def _parsed(pool: Sequence) -> list[np.ndarray]:
    """A pool's programs as arrays (S-expressions parsed)."""
    return [parse(p) if isinstance(p, str) else np.asarray(p, np.int8) for p in pool]


def solution_pool(records: list[dict]) -> list[str]:
    """The distinct best solutions of an experiment's solved runs, in run order (each the first time it appears):
    the pool of a seeded start."""
    seen: dict[str, None] = {}
    for r in sorted(records, key=lambda r: r["run"]):
        if r.get("solved_generation") is not None and r.get("best_solution"):
            seen.setdefault(r["best_solution"], None)
    return list(seen)


def pool_identity(pool: Sequence[str], pool_draws: int) -> dict | None:
    """How a seeded start enters an experiment's identity (None without one): the draws, the pool's size and a
    digest of its programs' text, in order."""
    if not pool_draws or not pool:
        return None
    digest = hashlib.sha256("\n".join(pool).encode()).hexdigest()[:16]
    return {"draws": int(pool_draws), "programs": len(pool), "digest": digest}


def _run_chunk(world_key: str, semantics: Semantics, config: GPConfig, seed: int, runs: list[int], perturbation: Perturbation | None, method: str,
               pool: Sequence[str] = (), pool_draws: int = 0) -> list[dict]:
    simulator = _simulator(_WORKER["worlds"][world_key], semantics)
    programs = _parsed(pool)
    return [run_one(simulator, config, seed, k, perturbation, method, programs, pool_draws) for k in runs]


def _run_with_world(world: SimWorld, semantics: Semantics, config: GPConfig, seed: int, run: int, perturbation: Perturbation | None = None, method: str = "gp",
                    pool: Sequence[str] = (), pool_draws: int = 0) -> dict:
    """A run on a Dask worker: the world comes scattered, the simulator is made here."""
    return run_one(_simulator(world, semantics), config, seed, run, perturbation, method, pool, pool_draws)


class RunPool:
    """Worker processes that hold the given worlds and run chunks of runs in
    them; one pool serves any number of experiments on those worlds."""

    def __init__(self, worlds: list[SimWorld], workers: int):
        self.worlds = {w.source_hash for w in worlds}
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=spawn_context(), initializer=_init_worker, initargs=(list(worlds),))

    def submit(self, world: SimWorld, *args):
        if world.source_hash not in self.worlds:
            raise ValueError("this pool was not started with that world")
        return self._pool.submit(_run_chunk, world.source_hash, *args)

    def call(self, fn, *args):
        """Any picklable function on the pool's processes (robot trials: :mod:`handeye.study.trials`)."""
        return self._pool.submit(fn, *args)

    def stop(self) -> None:
        """Stop at once: pending chunks are dropped, running workers killed.

        The workers are killed first, so that the pool's manager thread sees
        them gone, fails what is pending and ends; only then is the pool shut
        down and waited for. (Shutting down first and killing after leaves the
        manager waiting on workers that will never answer, and the process
        then hangs at exit in concurrent.futures' exit handler.)

        A worker killed while it writes a result leaves half a message in
        the pool's result pipe, and the manager thread, woken by the first
        half, then waits in ``recv`` for the rest for ever (Python 3.11;
        seen once in a loaded test run, the process still waiting 20 minutes
        after its Ctrl-C). So once every
        worker is gone, the parent's own end of that pipe's writer is closed
        too: with no writer left, the manager reads end-of-file, takes the
        pool for broken and ends."""
        processes = list(getattr(self._pool, "_processes", {}).values())
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(5)
            if process.is_alive():
                process.kill()
                process.join()
        writer = getattr(getattr(self._pool, "_result_queue", None), "_writer", None)
        if writer is not None:
            writer.close()
        self._pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self._pool.shutdown(wait=True)

    def __enter__(self) -> "RunPool":
        return self

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            self.close()
        else:
            self.stop()


@contextmanager
def _deferred_interrupt():
    """While waiting on worker processes, Ctrl-C only raises a flag, read at a
    safe point of the loop: a KeyboardInterrupt raised inside
    concurrent.futures' own locking (``wait`` takes every future's lock) can
    leave a lock held, and stopping the pool then deadlocks. Yields a
    function telling whether Ctrl-C came. Where SIGINT is not Python's to
    handle (ignored, another thread), nothing changes."""
    seen = []
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield lambda: False
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))
    try:
        yield lambda: bool(seen)
    finally:
        signal.signal(signal.SIGINT, previous)


def chunk_size(todo: int, workers: int) -> int:
    """Runs per task: about four tasks per worker, at most 25 runs each."""
    return max(1, min(25, math.ceil(todo / max(1, 4 * workers))))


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
    semantics: Semantics = DEFAULT,
    method: str = "gp",
    pool: RunPool | None = None,
    seed_pool: Sequence[str] = (),
    pool_draws: int = 0,
) -> list[dict]:
    """Run the runs not yet in ``results`` and return the first ``runs`` runs, in order.

    Each finished run (or chunk of runs) is written to the database at once,
    so an interrupted experiment started again does only the runs it had not
    finished, and a larger ``runs`` extends it. With ``dask`` (a scheduler
    address or a ``distributed.Client``) the runs go to an existing Dask
    cluster; with ``pool`` to that :class:`RunPool`; else to ``workers``
    local processes (none when 1). ``method``: ``"gp"`` or ``"random"``
    (random search at GP's cost). With a ``perturbation`` the runs are robust
    evolution; with ``seed_pool`` (programs as S-expressions) and
    ``pool_draws`` too, each run a seeded start (:func:`handeye.gp.evolve.evolve`'s
    ``pool``, ``pool_draws``). The method, configuration, semantics,
    perturbation (with the seeded start's :func:`pool_identity`) and seed
    identify the experiment in the database.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "random" and perturbation is not None:
        raise ValueError("random search has no robust variant")
    seed_pool = [str(p) for p in seed_pool]
    if pool_draws and perturbation is None:
        raise ValueError("pool_draws: a seeded start is robust evolution's (give a perturbation)")
    check_pool(_parsed(seed_pool), pool_draws, config)
    identity = pool_identity(seed_pool, pool_draws)
    chunk_pool = tuple(seed_pool) if identity else ()
    experiment = results.experiment(
        name, scene, world.kinematics, asdict(config), seed, world.source_hash,
        method=method, semantics=semantics.to_json(), perturbation=None if perturbation is None else perturbation.to_json() | ({"seed_pool": identity} if identity else {}),
    )
    finished = results.finished_runs(experiment)
    todo = [k for k in range(runs) if k not in finished]
    done = runs - len(todo)
    if progress:
        progress(done, runs)
    try:
        if todo and dask is not None:
            from distributed import Client, as_completed

            client = dask if isinstance(dask, Client) else Client(dask)
            try:
                scattered = client.scatter(world, broadcast=True)
                futures = {client.submit(_run_with_world, scattered, semantics, config, seed, k, perturbation, method, chunk_pool, pool_draws, pure=False): k for k in todo}
                for future in as_completed(futures):
                    results.add_run(experiment, futures[future], future.result())
                    done += 1
                    if progress:
                        progress(done, runs)
            finally:
                if not isinstance(dask, Client):
                    client.close()
        elif todo and pool is None and workers <= 1:
            simulator = Simulator(world, semantics=semantics)
            size = chunk_size(len(todo), 1)
            programs = _parsed(chunk_pool)
            for i in range(0, len(todo), size):
                batch = [run_one(simulator, config, seed, k, perturbation, method, programs, pool_draws) for k in todo[i : i + size]]
                results.add_runs(experiment, batch)
                done += len(batch)
                if progress:
                    progress(done, runs)
        elif todo:
            own = pool is None
            active = RunPool([world], workers) if own else pool
            size = chunk_size(len(todo), active.workers)

            def keep(_, batch) -> None:
                nonlocal done
                results.add_runs(experiment, batch)
                done += len(batch)
                if progress:
                    progress(done, runs)

            drain(active, own, lambda: {active.submit(world, semantics, config, seed, todo[i : i + size], perturbation, method, chunk_pool, pool_draws): None for i in range(0, len(todo), size)}, keep)
    except KeyboardInterrupt:
        raise Interrupted(len(results.finished_runs(experiment) & set(range(runs))), runs) from None
    return results.runs(experiment, limit=runs)


def drain(pool, own: bool, submit: Callable[[], dict], keep: Callable[[object, object], None]) -> None:
    """Wait on the futures ``submit()`` returns ({future: its label}) and hand each result to
    ``keep(label, result)`` as it finishes. Ctrl-C raises KeyboardInterrupt at the next wait (see
    :func:`_deferred_interrupt`); on it or any error a pool of our own (``own``) is stopped, else the
    pending futures are cancelled; a pool of our own is closed when every future is in."""
    pending: dict = {}
    try:
        pending = submit()
        with _deferred_interrupt() as interrupted:
            while pending:
                finished, _ = wait(set(pending), timeout=0.2, return_when=FIRST_COMPLETED)
                for future in finished:
                    keep(pending.pop(future), future.result())
                if interrupted():
                    raise KeyboardInterrupt
    except BaseException:
        if own:
            pool.stop()
        else:
            for future in pending:
                future.cancel()
        raise
    if own:
        pool.close()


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
