"""The genetic programming run of section 5.

"There are five stages in one cycle of the genetic programming process":
creation of an initial population (400 programs of at least 40 symbols, no
duplicates), verification (each program run in the simulator), evaluation
(the cost of :mod:`handeye.gp.fitness`), selection of the best 10% (40), and
genetic manipulation: the 40 reproduced, 160 by crossover of two distinct
programs among them, 100 by addition and 100 by extension. 10 generations.

Generations are numbered from 0, the initial random population, as Koza
numbers them; the paper's 10 generations are 0 to 9, 4000 programs run
("Consider that we evaluate 4000 programs for each problem"). Every random
choice comes from one ``numpy.random.Generator`` seeded by the run's seed, so a
run is the same bit for bit wherever and alongside whatever it runs.

Robust evolution (beyond the paper; docs/semantics.md): with a
:class:`~handeye.simulator.perturb.Perturbation`, every generation draws K
fresh episodes (perturbed start, collision margin, slips, vision noise) from
the run's generator, after the population is made, and runs every program,
the elite included, on all of them. A program's cost is the mean over the
episodes of the paper's cost of each episode, each with its own start's
distance as initialDistance::

    cost = 1/K sum_k cost(outcome_k, initialDistance_k)

and it counts as reaching the target (``solved``, ``solutions``, the first
and best solutions) only if it solves every one of that generation's
episodes (under the strict reading: reached without contact). Selection
ranks by the number of episodes solved, then by that cost
(``Perturbation.ranking="solved"``; ``"cost"``, the cost ranking, by the cost
alone: :func:`robust_ranking`). With ``Perturbation.exact_generations`` N,
generations 0 to N-1 are the paper's exact run, draw for draw the paper-style
run of the same seed, and count no robust solution (a paper-style start).
With a ``pool`` and ``pool_draws`` (a seeded start), programs drawn from the
pool by the run's seed take the last places of the first generation on
episodes (:func:`pool_draw`, :func:`seeded_population`).
Fresh episodes make the elite's costs change from generation to
generation, so the best cost need not fall monotonically.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from handeye.gp import operators
from handeye.gp.fitness import cost
from handeye.program import to_sexpr
from handeye.semantics import DEFAULT, Semantics
from handeye.simulator.execute import OUTCOME_SIZE, Simulator, flatten, motion_commands_bound_flat
from handeye.simulator.perturb import Episodes, Perturbation, sample_episodes


@dataclass(frozen=True)
class GPConfig:
    population: int = 400
    generations: int = 10
    elite: int = 40  # "the best 10% (40 programs)"
    crossover: int = 160
    addition: int = 100
    extension: int = 100
    max_size: int = 1000  # a cap on crossover's growth; the paper sets none
    # The initial sizes ("at least 40 symbols") and the fitness formula are
    # readings of the paper: they are in handeye.semantics.Semantics.

    def __post_init__(self):
        for name in ("elite", "crossover", "addition", "extension"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must not be negative, got {getattr(self, name)}")
        if self.max_size < 1:
            raise ValueError(f"max_size must be at least 1, got {self.max_size}")
        if self.elite + self.crossover + self.addition + self.extension != self.population:
            raise ValueError(
                f"elite + crossover + addition + extension must equal the population: {self.elite} + {self.crossover} + {self.addition} + {self.extension} != {self.population}"
            )
        if self.elite < 2 and self.crossover:
            raise ValueError("crossover needs at least 2 elite programs")
        if self.generations < 1 or self.population < 1:
            raise ValueError("population and generations must be at least 1")

    @classmethod
    def scaled(cls, population: int, generations: int = 10, **kwargs) -> "GPConfig":
        """The paper's proportions (10% elite, 40% crossover, 25% addition, 25% extension) at another population size (at least 10)."""
        if population < 10:
            raise ValueError(f"a population of the paper's proportions needs at least 10 programs, got {population}")
        elite = max(2, round(population * 0.1))
        crossover = round(population * 0.4)
        addition = round(population * 0.25)
        extension = population - elite - crossover - addition
        return cls(population=population, generations=generations, elite=elite, crossover=crossover, addition=addition, extension=extension, **kwargs)


@dataclass(frozen=True)
class Generation:
    generation: int
    best_cost: float
    mean_cost_top: float  # mean cost of the elite (the paper's "average fitness ... of the best 40")
    best_size: int
    mean_size_top: float
    solved: bool  # some program of this generation reached the target
    solutions: int
    best_program: str = ""  # the generation's lowest-cost program, as an S-expression


@dataclass
class RunResult:
    seed: int
    config: GPConfig
    generations: list[Generation] = field(default_factory=list)
    solved_generation: int | None = None
    best_program: np.ndarray | None = None  # best of the final generation
    best_cost: float = float("inf")
    first_solution: np.ndarray | None = None  # the lowest-cost program that reached the target, in the generation of the first solution
    best_solution: np.ndarray | None = None  # the lowest-cost program that reached the target in the last generation that had one
    elite_sizes: list[int] = field(default_factory=list)  # sizes of the final elite
    perturbation: Perturbation | None = None  # robust evolution's episodes (None: the paper's exact runs)
    semantics: Semantics = DEFAULT

    @property
    def solved(self) -> bool:
        return self.solved_generation is not None

    def to_json(self) -> dict:
        return {
            "seed": self.seed,
            "solved": self.solved,
            "solved_generation": self.solved_generation,
            "generations": [asdict(g) for g in self.generations],
            "best_program": to_sexpr(self.best_program) if self.best_program is not None else None,
            "best_cost": self.best_cost,
            "first_solution": to_sexpr(self.first_solution) if self.first_solution is not None else None,
            "best_solution": to_sexpr(self.best_solution) if self.best_solution is not None else None,
            "elite_sizes": self.elite_sizes,
            "perturbation": self.perturbation.to_json() if self.perturbation is not None else None,
            "semantics": self.semantics.to_json(),
        }


def breed(rng: np.random.Generator, elite: list[np.ndarray], config: GPConfig) -> list[np.ndarray]:
    """Stage 5: the next population from the elite, in a fixed order: the elite
    itself, then crossover, addition and extension children."""
    return operators.breed_population(rng, elite, config.crossover, config.addition, config.extension, config.max_size)


def episode_costs(outcomes: np.ndarray, initial_distances: np.ndarray, formula: str = "text") -> np.ndarray:
    """(N,) robust cost of (N, K, OUTCOME_SIZE) outcomes: the mean over the K
    episodes of the paper's cost, episode k's initialDistance being
    ``initial_distances[k]`` (its start's distance to the target)."""
    count, episodes = outcomes.shape[:2]
    per_episode = cost(outcomes.reshape(-1, OUTCOME_SIZE), np.tile(np.asarray(initial_distances, float), count), formula)
    return per_episode.reshape(count, episodes).mean(axis=1)


def evaluate_episodes(simulator: Simulator, population: list[np.ndarray], episodes: Episodes, formula: str = "text"):
    """Every program run on every episode: (N,) robust costs, (N,) solved in
    every episode (under the simulator's semantics), and the (N, K, OUTCOME_SIZE) outcomes."""
    return evaluate_episodes_flat(simulator, *flatten(population), episodes, formula)


def evaluate_episodes_flat(simulator: Simulator, codes: np.ndarray, offsets: np.ndarray, episodes: Episodes, formula: str = "text"):
    """:func:`evaluate_episodes` of the programs ``codes[offsets[k]:offsets[k + 1]]``."""
    outcomes = simulator.run_episodes_flat(codes, offsets, episodes)
    starts = simulator.world.distance[tuple(episodes.starts.T)]
    return episode_costs(outcomes, starts, formula), simulator.solved(outcomes).all(axis=1), outcomes


def evaluate_robust(simulator: Simulator, population: list[np.ndarray], perturbation: Perturbation, rng: np.random.Generator, formula: str = "text"):
    """Fresh episodes from ``rng`` (streams long enough for every program),
    and :func:`evaluate_episodes` on them: (costs, reached, outcomes, episodes)."""
    return evaluate_robust_flat(simulator, *flatten(population), perturbation, rng, formula)


def evaluate_robust_flat(simulator: Simulator, codes: np.ndarray, offsets: np.ndarray, perturbation: Perturbation, rng: np.random.Generator, formula: str = "text",
                         lineage: operators.Bred | None = None, parents: int = 0):
    """:func:`evaluate_robust` of the programs ``codes[offsets[k]:offsets[k + 1]]``.

    ``lineage``: the population was bred (:func:`operators.breed_lineage`) from
    its first ``parents`` programs. They are run first; a child that
    :meth:`~operators.Bred.inherits` its parent's runs on these episodes has its
    parent's outcomes, unrun (the same numbers a run would give)."""
    episodes = sample_episodes(simulator.world, perturbation, rng, commands=motion_commands_bound_flat(codes, offsets, simulator.limits))
    if lineage is None:
        return (*evaluate_episodes_flat(simulator, codes, offsets, episodes, formula), episodes)
    cover = np.zeros(offsets[parents], np.uint8)
    known = simulator.run_episodes_flat(codes[: offsets[parents]], offsets[: parents + 1], episodes, cover)
    source = lineage.sources(cover, offsets[: parents + 1])
    source[:parents] = np.arange(parents)  # the parents themselves: just run
    outcomes = simulator.run_episodes_flat(codes, offsets, episodes, None, source, known)
    starts = simulator.world.distance[tuple(episodes.starts.T)]
    return episode_costs(outcomes, starts, formula), simulator.solved(outcomes).all(axis=1), outcomes, episodes


def run_inheriting(simulator: Simulator, bred: operators.Bred, parent_cover: np.ndarray, parent_offsets: np.ndarray, known: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The outcomes of a bred population on the exact world and each program's coverage (parallel to its codes):
    a child that :meth:`~operators.Bred.inherits` its parent's run has the parent's outcome (``known``, one row a
    parent) and the coverage breeding gave it, unrun; every other child is run, with coverage of its own run."""
    source = bred.sources(parent_cover, parent_offsets)
    cover = bred.cover.copy()  # the kernel writes over a run child's part with its own run's
    return simulator.run_flat(bred.codes, bred.offsets, cover, source, known), cover


def ranking(costs: np.ndarray, sizes: np.ndarray, semantics: Semantics) -> np.ndarray:
    """Stage 4's order, best first: by cost, ties broken by position (under
    lexicographic size pressure by size, then position)."""
    if semantics.size_pressure == "lexicographic":
        return np.lexsort((np.arange(len(costs)), sizes, costs))
    return np.argsort(costs, kind="stable")


def robust_ranking(costs: np.ndarray, sizes: np.ndarray, episodes_solved: np.ndarray, rule: str, semantics: Semantics) -> np.ndarray:
    """Robust evolution's order, best first. ``"cost"``: :func:`ranking` (by
    the mean cost over the episodes). ``"solved"``: by the number of the
    generation's episodes each program solves (under the semantics: reached,
    and under strict without contact), most first, then as :func:`ranking`."""
    if rule == "cost":
        return ranking(costs, sizes, semantics)
    if rule != "solved":
        raise ValueError(f"unknown robust ranking {rule!r}")
    keys = [np.arange(len(costs))] + ([sizes] if semantics.size_pressure == "lexicographic" else []) + [costs, -np.asarray(episodes_solved)]
    return np.lexsort(keys)


def record_generation(result: RunResult, generation: int, codes, offsets, costs, solved, order, elite: int, on_generation=None) -> Generation:
    """A generation's (or random search's block's) record, appended to ``result``,
    and the run's first and best solutions updated from it."""
    sizes = offsets[1:] - offsets[:-1]  # (np.diff's wrapper costs more than the subtraction)
    top = order[:elite]
    best = int(order[0])
    record = Generation(
        generation=generation,
        best_cost=float(costs[best]),
        mean_cost_top=float(costs[top].mean()),
        best_size=int(sizes[best]),
        mean_size_top=float(sizes[top].mean()),
        solved=bool(solved.any()),
        solutions=int(solved.sum()),
        best_program=to_sexpr(codes[offsets[best] : offsets[best + 1]]),
    )
    result.generations.append(record)
    if on_generation:
        on_generation(record)
    if record.solved:
        k = int(order[np.argmax(solved[order])])  # the best-ranked solution
        program = codes[offsets[k] : offsets[k + 1]].copy()
        if result.solved_generation is None:
            result.solved_generation = generation
            result.first_solution = program
        result.best_solution = program
    return record


POOL_STREAM = 29  # the spawn key of a run's stream for drawing from a pool (SeedSequence(entropy, spawn_key=(29,)))


def check_pool(pool: Sequence[np.ndarray], pool_draws: int, config: GPConfig) -> None:
    """A pool and its draws as :func:`evolve` takes them, else a ValueError naming the parameter."""
    if isinstance(pool_draws, bool) or not isinstance(pool_draws, (int, np.integer)) or pool_draws < 0:
        raise ValueError(f"pool_draws must be an integer of at least 0, got {pool_draws!r}")
    room = config.population - config.elite
    if pool_draws > room:
        raise ValueError(f"pool_draws ({pool_draws}) must not exceed the population less its elite ({config.population} - {config.elite} = {room})")
    for k, program in enumerate(pool):
        if program.ndim != 1 or not 1 <= program.size <= config.max_size:
            raise ValueError(f"pool program {k} must be a flat program of 1 to max_size ({config.max_size}) symbols, got shape {program.shape}")


def pool_draw(pool: Sequence[np.ndarray], draws: int, seed: int | np.random.SeedSequence) -> list[np.ndarray]:
    """The ``min(draws, len(pool))`` programs a run of ``seed`` takes from ``pool``: drawn without replacement, in
    the order drawn, by a generator of the run's seed's own stream (spawn key :data:`POOL_STREAM`), so the draw
    depends on the seed and the pool alone and leaves the run's other draws as they are."""
    sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(np.random.SeedSequence(sequence.entropy, spawn_key=(*sequence.spawn_key, POOL_STREAM)))
    count = min(int(draws), len(pool))
    return [pool[int(k)] for k in rng.choice(len(pool), size=count, replace=False)] if count else []


def seeded_population(codes: np.ndarray, offsets: np.ndarray, programs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """A flat population with its last ``len(programs)`` programs replaced by ``programs``, in their order."""
    if not programs:
        return codes, offsets
    keep = len(offsets) - 1 - len(programs)
    if keep < 0:
        raise ValueError(f"{len(programs)} programs do not fit a population of {len(offsets) - 1}")
    sizes = np.concatenate([np.diff(offsets[: keep + 1]), [len(p) for p in programs]]).astype(np.int64)
    out_offsets = np.zeros(len(sizes) + 1, np.int64)
    np.cumsum(sizes, out=out_offsets[1:])
    out = np.concatenate([codes[: offsets[keep]], *[np.asarray(p, np.int8) for p in programs]])
    return out, out_offsets


def evolve(
    simulator: Simulator,
    config: GPConfig = GPConfig(),
    seed: int | np.random.SeedSequence = 0,
    on_generation=None,
    perturbation: Perturbation | None = None,
    pool: Sequence[np.ndarray] = (),
    pool_draws: int = 0,
) -> RunResult:
    """One GP run in a simulator; ``on_generation(Generation)`` after each generation.

    The readings of the paper (:class:`handeye.semantics.Semantics`) are the
    simulator's: what a solution is, the initial sizes, the size pressure and
    the fitness formula among them. ``perturbation``: evolve under
    uncertainty (see the module's docstring); None, the paper's exact runs,
    bit for bit as without it.

    ``pool`` and ``pool_draws``: a seeded start (beyond the paper;
    docs/semantics.md, "A seeded start"). ``min(pool_draws, len(pool))``
    programs of ``pool`` (in practice the solutions of paper-style runs),
    drawn without replacement by a stream of the run's own seed kept apart
    from its other draws (:func:`pool_draw`), take the place of the last
    programs of the population at the first generation on episodes
    (generation ``perturbation.exact_generations``; generation 0 without a
    perturbation) and are evaluated and selected with it. With
    ``pool_draws=0`` the run is the one without a pool, bit for bit.
    """
    if perturbation is not None and not isinstance(perturbation, Perturbation):
        raise TypeError(f"perturbation must be a Perturbation or None, got {type(perturbation).__name__}")
    if perturbation is not None and perturbation.exact_generations >= config.generations:
        raise ValueError(f"a paper-style start of {perturbation.exact_generations} exact generations leaves none of the {config.generations} under perturbation")
    pool = [np.asarray(p, dtype=np.int8) for p in pool]
    check_pool(pool, pool_draws, config)
    semantics = simulator.semantics
    formula = semantics.fitness
    sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(sequence)
    initial_distance = simulator.world.initial_distance
    result = RunResult(seed=int(sequence.entropy) if isinstance(sequence.entropy, int) else 0, config=config, perturbation=perturbation, semantics=semantics)
    least, most = semantics.initial_sizes
    codes, offsets = operators.initial_flat(rng, config.population, least, most)
    # Runs are deterministic, so outcomes carry over: the elite's from generation to generation, and a parent's to
    # each child that differs from it only inside a subtree its run never entered (operators.Bred.inherits), as
    # long as both run on the same world (every generation without a perturbation) or episodes (robust
    # evolution runs the elite again on each generation's episodes first). The numbers are those of a run.
    bred: operators.Bred | None = None  # this population's lineage (None: the initial or a seeded one, all run)
    cover = elite_cover = None  # each program's coverage in its run on the exact world (parallel to codes)
    known = None  # the elite's outcomes on the exact world
    seeded_at = perturbation.exact_generations if perturbation is not None else 0
    for generation in range(config.generations):
        if generation == seeded_at and pool and pool_draws:
            codes, offsets = seeded_population(codes, offsets, pool_draw(pool, pool_draws, sequence))  # every program evaluated anew here
            bred = None
        sizes = offsets[1:] - offsets[:-1]  # (np.diff's wrapper costs more than the subtraction)
        robust_now = perturbation is not None and generation >= perturbation.exact_generations
        order = None
        if robust_now:
            costs, reached, outcomes, _ = evaluate_robust_flat(simulator, codes, offsets, perturbation, rng, formula, bred, config.elite)
            order = robust_ranking(costs, sizes, simulator.solved(outcomes).sum(axis=1), perturbation.ranking, semantics)
        else:
            if bred is None or known is None:
                cover = np.zeros(len(codes), np.uint8)
                outcomes = simulator.run_flat(codes, offsets, cover)
            else:
                outcomes, cover = run_inheriting(simulator, bred, elite_cover, elite_offsets, known)
            costs = cost(outcomes, initial_distance, formula)
            reached = simulator.solved(outcomes)
        if order is None:
            order = ranking(costs, sizes, semantics)
        top = order[: config.elite]
        if perturbation is not None and not robust_now:
            reached = np.zeros_like(reached)  # a paper-style start: reaching from the exact start is no robust solution
        record_generation(result, generation, codes, offsets, costs, reached, order, config.elite, on_generation)
        where, elite_offsets = operators.positions(offsets, top)
        elite_codes = codes[where]
        known, elite_cover = (None, None) if robust_now else (outcomes[top], cover[where])
        if generation == config.generations - 1:
            result.best_program = elite_codes[: elite_offsets[1]].copy()
            result.best_cost = float(costs[top[0]])
            result.elite_sizes = np.diff(elite_offsets).tolist()
            break
        bred = operators.breed_lineage(rng, elite_codes, elite_offsets, config.crossover, config.addition, config.extension, config.max_size, elite_cover)
        codes, offsets = bred.codes, bred.offsets
    return result
