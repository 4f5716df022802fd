"""A seeded start of robust evolution (beyond the paper): programs of a pool, drawn by the run's seed, in place of the
last programs of the first generation on episodes.

The world is test_perturb.grid_world's hand-built (9, 9, 9) lattice (see test_robust_evolve).
"""

from dataclasses import replace

import numpy as np
import pytest

from handeye.gp import evolve as evolve_module
from handeye.gp.evolve import GPConfig, check_pool, evolve, pool_draw, seeded_population
from handeye.program import parse, to_sexpr
from handeye.simulator.execute import Simulator, flatten
from handeye.simulator.perturb import Perturbation

from test_perturb import grid_world

CONFIG = GPConfig.scaled(60, generations=5)
PERTURBATION = Perturbation(episodes=4, exact_generations=2)
POOL = [parse(t) for t in ("(if-not see? s- e+)", "(if-and s+ e+ w+ s+)", "(if-not inc? w+ s-)", "(if-or w- (if-not e- s+ e+) s+ e-)", "e-", "(if-not dec? e+ w+)")]


def open_world():
    return grid_world(start=(2, 3, 4), target=(74.0, 60.0), radius=3.0)


def populations(sim, config, seed, perturbation, **kw):
    """The run's result and the populations its generations on episodes were evaluated on (as S-expressions)."""
    seen = []
    real = evolve_module.evaluate_robust_flat

    def spy(simulator, codes, offsets, *args, **kwargs):
        seen.append([to_sexpr(codes[offsets[k] : offsets[k + 1]]) for k in range(len(offsets) - 1)])
        return real(simulator, codes, offsets, *args, **kwargs)

    evolve_module.evaluate_robust_flat = spy
    try:
        result = evolve(sim, config, seed=seed, perturbation=perturbation, **kw)
    finally:
        evolve_module.evaluate_robust_flat = real
    return result, seen


def test_a_pool_draw_is_without_replacement_deterministic_by_seed_and_capped_by_the_pool():
    texts = lambda programs: [to_sexpr(p) for p in programs]
    first = pool_draw(POOL, 4, np.random.SeedSequence([0, 3]))
    assert len(first) == 4 and len(set(texts(first))) == 4 and set(texts(first)) <= set(texts(POOL))
    assert texts(first) == texts(pool_draw(POOL, 4, np.random.SeedSequence([0, 3])))
    assert texts(pool_draw(POOL, 4, 7)) == texts(pool_draw(POOL, 4, np.random.SeedSequence(7)))  # an int seed is its SeedSequence
    draws = {tuple(texts(pool_draw(POOL, 4, np.random.SeedSequence([0, k])))) for k in range(10)}
    assert len(draws) > 1  # other runs draw others
    assert sorted(texts(pool_draw(POOL, 100, 1))) == sorted(texts(POOL))  # more draws than programs: the whole pool
    assert pool_draw(POOL, 0, 1) == [] and pool_draw([], 5, 1) == []


def test_a_seeded_population_replaces_the_last_programs_in_order():
    codes, offsets = flatten([parse("s+"), parse("(if-not see? s+ e+)"), parse("w-"), parse("(if-not see? s- e+)")])
    new_codes, new_offsets = seeded_population(codes, offsets, [parse("e-"), parse("(if-not hit? w- w+)")])
    programs = [to_sexpr(new_codes[new_offsets[k] : new_offsets[k + 1]]) for k in range(len(new_offsets) - 1)]
    assert programs == ["s+", "(if-not see? s+ e+)", "e-", "(if-not hit? w- w+)"]
    assert seeded_population(codes, offsets, []) == (codes, offsets)
    with pytest.raises(ValueError, match="do not fit"):
        seeded_population(codes, offsets, [parse("e-")] * 5)


def test_the_first_generation_on_episodes_holds_the_drawn_programs_and_the_exact_ones_are_the_paper_run():
    """Hand-checked on the populations evaluated: the first generation on episodes (generation 2) is the unseeded run's
    but for its last 5 programs, which are the 5 drawn, in the order drawn; the exact generations are the unseeded
    run's program for program (the draw has a stream of its own)."""
    sim = Simulator(open_world())
    seed = np.random.SeedSequence([0, 4])
    plain, plain_pops = populations(sim, CONFIG, seed, PERTURBATION)
    seeded, seeded_pops = populations(sim, CONFIG, np.random.SeedSequence([0, 4]), PERTURBATION, pool=POOL, pool_draws=5)
    drawn = [to_sexpr(p) for p in pool_draw(POOL, 5, np.random.SeedSequence([0, 4]))]
    assert len(seeded_pops) == CONFIG.generations - PERTURBATION.exact_generations
    assert seeded_pops[0][-5:] == drawn
    assert seeded_pops[0][:-5] == plain_pops[0][:-5]
    for p, s in zip(plain.generations[:2], seeded.generations[:2]):
        assert (p.best_program, p.best_cost, p.mean_cost_top) == (s.best_program, s.best_cost, s.mean_cost_top)


def test_a_paper_run_is_seeded_at_generation_0():
    """Without a perturbation the pool's programs take the last places of the initial population."""
    sim = Simulator(open_world())
    seen = []
    real = sim.run_flat
    sim.run_flat = lambda codes, offsets, *rest: seen.append([to_sexpr(codes[offsets[k] : offsets[k + 1]]) for k in range(len(offsets) - 1)]) or real(codes, offsets, *rest)
    evolve(sim, GPConfig.scaled(40, generations=1), seed=3, pool=POOL, pool_draws=3)
    assert seen[0][-3:] == [to_sexpr(p) for p in pool_draw(POOL, 3, 3)] and len(seen[0]) == 40


def test_no_draws_is_the_unseeded_run_and_a_seeded_run_is_deterministic_by_seed():
    sim = Simulator(open_world())
    plain = evolve(sim, CONFIG, seed=5, perturbation=PERTURBATION).to_json()
    assert evolve(sim, CONFIG, seed=5, perturbation=PERTURBATION, pool=POOL, pool_draws=0).to_json() == plain
    assert evolve(sim, CONFIG, seed=5, perturbation=PERTURBATION, pool=(), pool_draws=5).to_json() == plain
    once = evolve(sim, CONFIG, seed=5, perturbation=PERTURBATION, pool=POOL, pool_draws=5).to_json()
    assert once == evolve(sim, CONFIG, seed=5, perturbation=PERTURBATION, pool=POOL, pool_draws=5).to_json()


def test_bad_pools_and_draws_are_refused_naming_the_parameter():
    sim = Simulator(open_world())
    room = CONFIG.population - CONFIG.elite
    for bad in (-1, True, 1.5, room + 1):
        with pytest.raises(ValueError, match="pool_draws"):
            evolve(sim, CONFIG, seed=0, perturbation=PERTURBATION, pool=POOL, pool_draws=bad)
    check_pool(POOL, room, CONFIG)  # the most that fits
    with pytest.raises(ValueError, match="pool program 1"):
        check_pool([parse("s+"), np.zeros(CONFIG.max_size + 1, np.int8)], 1, CONFIG)


def test_solution_pool_keeps_distinct_best_solutions_of_solved_runs_in_run_order():
    from handeye.study.experiment import pool_identity, solution_pool

    records = [{"run": 2, "solved_generation": 1, "best_solution": "b"}, {"run": 0, "solved_generation": 4, "best_solution": "a"},
               {"run": 1, "solved_generation": None, "best_solution": None}, {"run": 3, "solved_generation": 0, "best_solution": "a"},
               {"run": 4, "solved_generation": 2, "best_solution": "c"}]
    assert solution_pool(records) == ["a", "b", "c"]
    assert pool_identity(["a", "b"], 0) is None and pool_identity([], 3) is None
    one, other = pool_identity(["a", "b"], 3), pool_identity(["b", "a"], 3)
    assert one["draws"] == 3 and one["programs"] == 2 and one["digest"] != other["digest"]


def test_a_seeded_experiment_is_its_own_and_does_not_depend_on_the_workers(tmp_path):
    from handeye.study.database import Results
    from handeye.study.experiment import run_experiment

    world = open_world()
    pool = [to_sexpr(p) for p in POOL]
    config = GPConfig.scaled(40, generations=3)
    perturbation = Perturbation(episodes=4, exact_generations=1)
    results = Results(tmp_path / "r.sqlite")
    kw = dict(runs=3, seed=0, config=config, perturbation=perturbation)
    plain = run_experiment(world, results, "plain", "grid", **kw)
    seeded = run_experiment(world, results, "seeded", "grid", seed_pool=pool, pool_draws=4, **kw)
    infos = {e["name"]: e for e in results.experiments()}
    assert infos["plain"]["id"] != infos["seeded"]["id"] and infos["seeded"]["perturbation"]["seed_pool"]["draws"] == 4
    assert [r["generations"] for r in plain] != [r["generations"] for r in seeded]
    other = Results(tmp_path / "s.sqlite")
    on_two = run_experiment(world, other, "seeded", "grid", seed_pool=pool, pool_draws=4, workers=2, **kw)
    strip = lambda recs: [{k: v for k, v in r.items() if k != "seconds"} for r in recs]
    assert strip(on_two) == strip(seeded)
    with pytest.raises(ValueError, match="pool_draws"):
        run_experiment(world, results, "paper", "grid", runs=1, config=config, seed_pool=pool, pool_draws=2)
    results.close()
    other.close()


def test_beyond_refuses_bad_pool_draws_and_defaults_to_a_seeded_start():
    from handeye.study.reproduce import Beyond

    import inspect

    from handeye.cli.studies import reproduce_command

    assert Beyond().pool_draws == 100 and Beyond(pool_draws=0).pool_draws == 0
    assert inspect.signature(reproduce_command).parameters["pool_draws"].default.default == Beyond().pool_draws  # reproduce --pool-draws
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="pool_draws"):
            Beyond(pool_draws=bad)
