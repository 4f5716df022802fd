"""Robust evolution (beyond the paper): programs evolved on perturbed episodes against the paper's exact runs.

The world is a hand-built (9, 9, 9) lattice (test_perturb.grid_world): the fingertip of pose (s, e, w) at
(10 s + w, 10 e) px, no obstacles, the target 3 px in radius at (74, 60) px, the start at (2, 3, 4).
"""

import json
from dataclasses import replace

import numpy as np
import pytest

from handeye.gp.evolve import GPConfig, episode_costs, evaluate_episodes, evaluate_robust, evolve
from handeye.gp.fitness import cost
from handeye.program import parse
from handeye.simulator.execute import DEAD, FINAL_DISTANCE, NOT_SEE, OUTCOME_SIZE, REACHED, SUM_DISTANCE, Simulator, motion_commands_bound
from handeye.simulator.perturb import Episodes, Perturbation, sample_episodes

from test_perturb import grid_world

CONFIG = GPConfig.scaled(100, generations=6)
SEEDS = (0, 1, 2, 3)
# Starts, margins, slips and noise as by default; the target's full radius (this world's tips are exact: the reach
# margin, which covers vision's error on the robot, is tested in test_perturb).
ROBUST = replace(Perturbation(), reach_margin=0.0)


def open_world():
    return grid_world(start=(2, 3, 4), target=(74.0, 60.0), radius=3.0)


def success_rate(sim: Simulator, program: np.ndarray, seed: int, episodes: int = 50) -> float:
    """How often a program reaches the target from fresh perturbed episodes (the default perturbation)."""
    perturbation = replace(ROBUST, episodes=episodes)
    drawn = sample_episodes(sim.world, perturbation, np.random.default_rng([99, seed]), commands=motion_commands_bound([program]))
    return float(sim.run_episodes([program], drawn)[0, :, REACHED].mean())


def test_robust_programs_reach_from_fresh_perturbed_starts_more_often_than_paper_style_ones():
    """On every seed the robust run's solution reaches from at least 80% of 50 fresh perturbed episodes and beats the
    paper-style run's (which was only ever tried from the exact start); on average by far (measured: 0.27 against 0.93)."""
    sim = Simulator(open_world())
    paper, robust = [], []
    for seed in SEEDS:
        exact_run = evolve(sim, CONFIG, seed=seed)
        robust_run = evolve(sim, CONFIG, seed=seed, perturbation=ROBUST)
        assert exact_run.solved and robust_run.solved
        assert sim.run(exact_run.best_solution).reached
        paper.append(success_rate(sim, exact_run.best_solution, seed))
        robust.append(success_rate(sim, robust_run.best_solution, seed))
    assert all(r >= 0.8 for r in robust), robust
    assert all(r > p for r, p in zip(robust, paper)), (robust, paper)
    assert np.mean(robust) > np.mean(paper) + 0.4, (robust, paper)


def test_robust_evolution_is_deterministic_by_seed_and_recorded():
    """The same seed gives the same robust run bit for bit; another seed another; the perturbation is in the JSON."""
    sim = Simulator(open_world())
    perturbation = Perturbation(episodes=4)
    first = evolve(sim, GPConfig.scaled(60, generations=4), seed=7, perturbation=perturbation)
    again = evolve(sim, GPConfig.scaled(60, generations=4), seed=7, perturbation=perturbation)
    other = evolve(sim, GPConfig.scaled(60, generations=4), seed=8, perturbation=perturbation)
    assert first.to_json() == again.to_json()
    assert first.to_json() != other.to_json()
    data = json.loads(json.dumps(first.to_json()))
    assert data["perturbation"] == {"episodes": 4, "start_steps": [1, 2], "slip": 0.05, "margin": 2.0, "distance_noise": 0.3, "reach_margin": 1.0, "ranking": "solved"}


def test_no_perturbation_is_the_paper_run():
    """perturbation=None is the paper's run: the same result as a call without the argument, no perturbation recorded."""
    sim = Simulator(open_world())
    plain = evolve(sim, CONFIG, seed=3)
    none = evolve(sim, CONFIG, seed=3, perturbation=None)
    assert plain.to_json() == none.to_json()
    assert plain.to_json()["perturbation"] is None


def test_robust_cost_is_the_mean_of_the_episodes_paper_costs():
    """cost = 1/K sum_k cost(outcome_k, initialDistance_k), each episode's own start distance as initialDistance."""
    outcomes = np.zeros((2, 3, OUTCOME_SIZE))
    outcomes[..., FINAL_DISTANCE] = [[10.0, 20.0, 0.0], [5.0, 5.0, 5.0]]
    outcomes[..., SUM_DISTANCE] = [[50.0, 40.0, 30.0], [0.0, 0.0, 0.0]]
    outcomes[0, 1, DEAD] = 1.0
    outcomes[1, 2, NOT_SEE] = 1.0
    starts = np.array([100.0, 50.0, 80.0])
    expected0 = np.mean([2000 * 10 / 100 + 100 * 50 / 100, 2000 * 20 / 50 + 100 * 40 / 50 + 4000, 2000 * 0 / 80 + 100 * 30 / 80])
    expected1 = np.mean([2000 * 5 / 100, 2000 * 5 / 50, 2000 * 5 / 80 + 1000])
    assert episode_costs(outcomes, starts) == pytest.approx([expected0, expected1])
    assert episode_costs(outcomes[:, :1], starts[:1]) == pytest.approx(cost(outcomes[:, 0], 100.0))


def test_a_program_counts_as_reaching_only_if_it_reaches_in_every_episode():
    """Two episodes start in the target's column (s = 7), a third at the exact start (2, 3, 4): `e-` walks up the column
    onto the target from the first two but not from the third; a fixed walk that reaches from the exact start overshoots
    from the others. Neither reaches in all three, so neither counts; on the first two alone `e-` counts, and it costs less."""
    world = open_world()
    sim = Simulator(world)
    walk = parse("(if-and s- s- (if-and s- s- (if-and s- e- (if-and e- e- w+ w-) w-) w-) w-)")  # 5 s-, 3 e-, then w+ or w-
    assert sim.run(walk).reached
    line = parse("e-")
    episodes = Episodes([[7, 1, 4], [7, 2, 3], [2, 3, 4]], [0.0, 0.0, 0.0], np.zeros((3, 0), bool), np.zeros((3, 0)))
    costs, reached, outcomes = evaluate_episodes(sim, [walk, line], episodes)
    assert outcomes.shape == (2, 3, OUTCOME_SIZE)
    assert outcomes[0, :, REACHED].tolist() == [0.0, 0.0, 1.0]
    assert outcomes[1, :, REACHED].tolist() == [1.0, 1.0, 0.0]
    assert reached.tolist() == [False, False]
    costs, reached, _ = evaluate_episodes(sim, [walk, line], Episodes(episodes.starts[:2], [0.0, 0.0], np.zeros((2, 0), bool), np.zeros((2, 0))))
    assert reached.tolist() == [False, True]
    assert costs[0] > costs[1]


def test_evaluate_robust_draws_fresh_episodes_long_enough_for_the_population():
    """Each call draws new episodes from the generator, with streams covering the population's longest possible run."""
    sim = Simulator(open_world())
    population = [parse("s-"), parse("(if-and s- e- w- s+)")]
    rng = np.random.default_rng(0)
    *_, first = evaluate_robust(sim, population, Perturbation(), rng)
    *_, second = evaluate_robust(sim, population, Perturbation(), rng)
    assert first.commands == 400 and len(first) == Perturbation().episodes == 16
    assert not np.array_equal(first.noise, second.noise)


# -- selection and the paper-style start (issue 13) ------------------------------------


def test_solved_ranking_puts_episodes_solved_before_cost():
    """Hand-worked: costs (5, 1, 3, 2), episodes solved (2, 0, 2, 3): by episodes solved first, 3 (solved 3), then the two
    that solve 2 by cost (2 at 3.0 before 0 at 5.0), then 1; the cost rule is the plain order by cost."""
    from handeye.gp.evolve import ranking, robust_ranking
    from handeye.semantics import DEFAULT

    costs, sizes, solved = np.array([5.0, 1.0, 3.0, 2.0]), np.array([10, 10, 10, 10]), np.array([2, 0, 2, 3])
    assert robust_ranking(costs, sizes, solved, "solved", DEFAULT).tolist() == [3, 2, 0, 1]
    assert robust_ranking(costs, sizes, solved, "cost", DEFAULT).tolist() == ranking(costs, sizes, DEFAULT).tolist() == [1, 3, 2, 0]
    lexicographic = replace(DEFAULT, size_pressure="lexicographic")
    tied = robust_ranking(np.array([1.0, 1.0, 1.0]), np.array([30, 20, 40]), np.array([1, 1, 2]), "solved", lexicographic)
    assert tied.tolist() == [2, 1, 0]  # most solved, then (equal cost) the smaller program
    with pytest.raises(ValueError, match="ranking"):
        robust_ranking(costs, sizes, solved, "luck", DEFAULT)


def test_the_old_rule_is_reachable_and_keeps_its_identity():
    """ranking='cost' with no exact generations is the first rule: its JSON (the experiment's identity in the database)
    is the old one, without the new keys; the new default's JSON names its ranking."""
    old = Perturbation(ranking="cost")
    assert old.to_json() == {"episodes": 16, "start_steps": [1, 2], "slip": 0.05, "margin": 2.0, "distance_noise": 0.3, "reach_margin": 1.0}
    assert Perturbation().ranking == "solved" and Perturbation().to_json()["ranking"] == "solved"
    assert Perturbation.from_json(Perturbation(exact_generations=3).to_json()) == Perturbation(exact_generations=3)
    assert Perturbation.from_json(old.to_json()) == old
    for bad in ({"ranking": "best"}, {"exact_generations": -1}, {"exact_generations": 1.5}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            Perturbation(**bad)


def test_a_paper_style_start_repeats_the_paper_run_then_turns_robust():
    """exact_generations=3: generations 0 to 2 are the paper's run of the same seed program for program (same best
    programs and costs; no robust solution counted there), then episodes; it is deterministic by seed."""
    sim = Simulator(open_world())
    config = GPConfig.scaled(60, generations=5)
    paper = evolve(sim, replace(config, generations=3), seed=4)
    started = evolve(sim, config, seed=4, perturbation=Perturbation(episodes=4, exact_generations=3))
    for p, s in zip(paper.generations, started.generations[:3]):
        assert (p.best_program, p.best_cost, p.mean_cost_top) == (s.best_program, s.best_cost, s.mean_cost_top)
        assert not s.solved and s.solutions == 0
    assert started.solved_generation is None or started.solved_generation >= 3
    assert started.to_json() == evolve(sim, config, seed=4, perturbation=Perturbation(episodes=4, exact_generations=3)).to_json()
    with pytest.raises(ValueError, match="exact generations"):
        evolve(sim, config, seed=4, perturbation=Perturbation(exact_generations=5))


def test_robust_evolution_under_either_ranking_is_deterministic_by_seed():
    sim = Simulator(open_world())
    config = GPConfig.scaled(40, generations=3)
    for rule in ("solved", "cost"):
        p = Perturbation(episodes=4, ranking=rule)
        assert evolve(sim, config, seed=2, perturbation=p).to_json() == evolve(sim, config, seed=2, perturbation=p).to_json()
