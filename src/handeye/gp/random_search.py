"""Random search at GP's cost: the control for "the genetic programming
process *improves* the fitness of the population" (paper, section 6).

A run of random search draws ``population x generations`` programs (4,000 in
the paper's setting) from the generator of GP's generation 0
(:func:`handeye.gp.operators.initial_population`: at least 40 symbols, no
duplicates within a block), in blocks of ``population``, and runs every one in
the simulator. Block ``i`` plays the part of GP's generation ``i``: the run's
``solved_generation`` is the first block holding a solution, so Koza's
P(M, i) and the effort are counted exactly as for GP, on the same number of
programs. Each block is drawn afresh; nothing is learnt from the one before.

With the same seed, block 0 is GP's generation 0 program for program (both
start by drawing the initial population from a generator seeded alike), so
P(M, 0) of random search and of GP are equal by construction, and the effort
ratio isolates what breeding adds.
"""

from __future__ import annotations

import numpy as np

from handeye.gp import operators
from handeye.gp.evolve import GPConfig, RunResult, ranking, record_generation
from handeye.gp.fitness import cost
from handeye.simulator.execute import Simulator


def random_search(simulator: Simulator, config: GPConfig = GPConfig(), seed: int | np.random.SeedSequence = 0, on_generation=None) -> RunResult:
    """One run of random search with GP's budget (``config.population`` x
    ``config.generations`` programs), as a :class:`RunResult` whose
    generations are the blocks. ``best_program`` is the lowest-cost program of
    all blocks; ``elite_sizes`` the sizes of the ``config.elite`` lowest-cost
    programs of the last block."""
    semantics = simulator.semantics
    sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(sequence)
    initial_distance = simulator.world.initial_distance
    least, most = semantics.initial_sizes
    result = RunResult(seed=int(sequence.entropy) if isinstance(sequence.entropy, int) else 0, config=config, semantics=semantics)
    for block in range(config.generations):
        codes, offsets = operators.initial_flat(rng, config.population, least, most)
        outcomes = simulator.run_flat(codes, offsets)
        costs = cost(outcomes, initial_distance, semantics.fitness)
        solved = simulator.solved(outcomes)
        sizes = offsets[1:] - offsets[:-1]  # (np.diff's wrapper costs more than the subtraction)
        order = ranking(costs, sizes, semantics)
        top = order[: config.elite]
        best = int(order[0])
        record_generation(result, block, codes, offsets, costs, solved, order, config.elite, on_generation)
        if costs[best] < result.best_cost:
            result.best_cost = float(costs[best])
            result.best_program = codes[offsets[best] : offsets[best + 1]].copy()
        if block == config.generations - 1:
            result.elite_sizes = sizes[top].tolist()
    return result
