"""A child that differs from its parent only inside a subtree the parent's run never entered runs exactly as the
parent: the kernel's coverage, the breeding's lineage, and the GP runs that skip such children (issue 15)."""


import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handeye.gp import operators
from handeye.gp.evolve import GPConfig, evolve, run_inheriting
from handeye.program import ARITY, FIRST_FUNCTION, is_valid, parse, subtree_end
from handeye.semantics import DEFAULT, Semantics, name_of
from handeye.simulator.execute import Simulator, flatten
from handeye.simulator.perturb import Perturbation

from test_perturb import grid_world
from test_semantics import world

SHORT = Semantics(conditions="short-circuit")


def coverage(text, semantics=DEFAULT, **kwargs):
    codes, offsets = flatten([parse(text)])
    cover = np.zeros(len(codes), np.uint8)
    Simulator(world(**kwargs), semantics=semantics).run_flat(codes, offsets, cover)
    return cover.tolist()


def test_coverage_marks_the_subtrees_a_run_entered_hand_worked():
    """see? is true everywhere: (if-not see? s+ s-) runs s- and never s+. (if-and hit? s+ s- e-): eager, hit? and s+
    (refused at the range's end) are both run, hit? is false, so e- runs and s- never; short-circuit skips s+ too."""
    assert coverage("(if-not see? s+ s-)") == [1, 1, 0, 1]
    assert coverage("(if-and hit? s+ s- e-)") == [1, 1, 1, 0, 1]
    assert coverage("(if-and hit? s+ s- e-)", SHORT) == [1, 1, 0, 0, 1]
    # a whole subtree never entered: none of its symbols; the root's branch taken: all of it
    assert coverage("(if-not see? (if-or s+ e+ w+ s+) s-)") == [1, 1, 0, 0, 0, 0, 0, 1]
    assert coverage("s+", start=(4, 4, 4), target=(40.0, 40.0)) == [0]  # the start is on the target: nothing runs


def test_coverage_is_each_run_s_own_whatever_the_array_held_and_runs_are_unchanged_by_it():
    """A program run gets its own run's coverage; one given a known outcome keeps what the array holds there."""
    sim = Simulator(world())
    codes, offsets = flatten([parse("(if-not see? s+ s-)"), parse("(if-not see? e+ w-)")])
    cover = np.ones(len(codes), np.uint8)
    with_cover = sim.run_flat(codes, offsets, cover)
    assert cover.tolist() == [1, 1, 0, 1] * 2
    assert np.array_equal(with_cover, sim.run_flat(codes, offsets))
    cover[:] = 1
    sim.run_flat(codes, offsets, cover, np.array([-1, 0]), with_cover[:1])
    assert cover.tolist() == [1, 1, 0, 1] + [1, 1, 1, 1]


def test_bad_coverage_and_inheritance_arrays_are_refused_by_name():
    sim = Simulator(world())
    codes, offsets = flatten([parse("s-"), parse("e+")])
    with pytest.raises(ValueError, match="cover must be a contiguous uint8"):
        sim.run_flat(codes, offsets, np.zeros(len(codes), np.int64))
    with pytest.raises(ValueError, match="cover must"):
        sim.run_flat(codes, offsets, np.zeros(len(codes) + 1, np.uint8))
    with pytest.raises(ValueError, match="together"):
        sim.run_flat(codes, offsets, None, np.array([-1, -1]))
    with pytest.raises(ValueError, match="one entry a program"):
        sim.run_flat(codes, offsets, None, np.array([-1]), np.zeros((1, 9)))
    with pytest.raises(ValueError, match="known must be"):
        sim.run_flat(codes, offsets, None, np.array([0, 1]), np.zeros((1, 9)))
    with pytest.raises(ValueError, match="got list"):
        sim.run_flat(codes, offsets, [0, 0])
    with pytest.raises(ValueError, match="source must hold integers"):
        sim.run_flat(codes, offsets, None, np.array([0.9, -1.0]), np.zeros((1, 9)))


def test_a_program_with_a_known_source_is_not_run_but_given_that_outcome():
    sim = Simulator(world())
    codes, offsets = flatten([parse("s-"), parse("e+")])
    known = np.arange(18, dtype=float).reshape(2, 9)
    out = sim.run_flat(codes, offsets, None, np.array([1, -1]), known)
    assert out[0].tolist() == known[1].tolist()
    assert np.array_equal(out[1], sim.run_many([parse("e+")])[0])


def lineage(point, parent=None):
    point = np.asarray(point, np.int64)
    return operators.Bred(np.zeros(0, np.int8), np.zeros(1, np.int64), np.zeros(len(point), np.int64) if parent is None else np.asarray(parent), point, np.zeros(0, np.uint8))


def test_inherits_hand_worked():
    """A copy inherits; a child made at the root never does; a child changed at a symbol inherits exactly when
    the parent's run never entered that symbol's subtree."""
    cover = np.array([1, 1, 0, 1, 1, 0], np.uint8)  # parent 0: 4 symbols, parent 1: 2 symbols
    offsets = np.array([0, 4, 6])
    bred = lineage([operators.SAME, operators.AT_ROOT, 2, 1, 1, 0], parent=[1, 0, 0, 0, 1, 1])
    assert bred.inherits(cover, offsets).tolist() == [True, False, True, False, True, False]


def random_programs(seed, count=60):
    return operators.initial_population(np.random.default_rng(seed), count, 10, 60)


def open_and_blocked_world():
    """A 9^3 lattice with a few obstacle poses, so that runs meet contacts, bounds and the target."""
    return grid_world(start=(2, 3, 4), target=(74.0, 60.0), radius=3.0, clearance={(3, 3, 4): 0.0, (2, 4, 4): 0.0, (5, 5, 5): 0.0})


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.sampled_from([DEFAULT, SHORT, Semantics(termination="move")]))
def test_a_subtree_never_entered_can_be_anything_the_run_is_the_same(seed, semantics):
    """Property: replace a subtree the run never entered by a random one: the outcome is the parent's, bit for bit."""
    rng = np.random.default_rng(seed)
    sim = Simulator(open_and_blocked_world(), semantics=semantics)
    parents = random_programs(seed, 8)
    codes, offsets = flatten(parents)
    cover = np.zeros(len(codes), np.uint8)
    outcomes = sim.run_flat(codes, offsets, cover)
    tried = 0
    for k, parent in enumerate(parents):
        dead = np.flatnonzero(cover[offsets[k] : offsets[k + 1]] == 0)
        if not len(dead):
            continue
        at = int(rng.choice(dead))
        donor = random_programs(seed + 1, 1)[0]
        child = np.concatenate([parent[:at], donor, parent[subtree_end(parent, at) :]])
        assert is_valid(child)
        assert np.array_equal(sim.run_many([child])[0], outcomes[k])
        tried += 1
    assert tried or cover.all()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6))
def test_bred_children_that_inherit_run_as_their_parent_and_carry_its_coverage(seed):
    """Every child breeding says inherits its parent's run has the parent's outcome and the coverage its own run
    would record; the lineage's children are breed_flat's, draw for draw."""
    sim = Simulator(open_and_blocked_world())
    elite = random_programs(seed, 10)
    codes, offsets = flatten(elite)
    cover = np.zeros(len(codes), np.uint8)
    parent_outcomes = sim.run_flat(codes, offsets, cover)
    bred = operators.breed_lineage(np.random.default_rng(seed), codes, offsets, 40, 25, 25, 1000, cover)
    plain = operators.breed_flat(np.random.default_rng(seed), codes, offsets, 40, 25, 25, 1000)
    assert np.array_equal(bred.codes, plain[0]) and np.array_equal(bred.offsets, plain[1])
    own = np.zeros(len(bred.codes), np.uint8)
    children = sim.run_flat(bred.codes, bred.offsets, own)
    inherit = bred.inherits(cover, offsets)
    assert inherit[:10].all() and not inherit[10 + 40 : 10 + 65].any()  # the elite's copies; additions change the root
    for k in np.flatnonzero(inherit):
        assert np.array_equal(children[k], parent_outcomes[bred.parent[k]])
        assert np.array_equal(bred.cover[bred.offsets[k] : bred.offsets[k + 1]], own[bred.offsets[k] : bred.offsets[k + 1]])


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6))
def test_a_bred_population_run_inheriting_has_every_program_s_own_outcome_and_coverage(seed):
    """run_inheriting, as a GP run's generation calls it: every program's outcome and coverage are those of its own
    run, whether it was run (its parent's marks cleared first) or inherited."""
    sim = Simulator(open_and_blocked_world())
    codes, offsets = flatten(random_programs(seed, 10))
    cover = np.zeros(len(codes), np.uint8)
    known = sim.run_flat(codes, offsets, cover)
    bred = operators.breed_lineage(np.random.default_rng(seed), codes, offsets, 40, 25, 25, 1000, cover)
    outcomes, bred_cover = run_inheriting(sim, bred, cover, offsets, known)
    own = np.zeros(len(bred.codes), np.uint8)
    assert np.array_equal(outcomes, sim.run_flat(bred.codes, bred.offsets, own))
    assert np.array_equal(bred_cover, own)


def run_everything(monkeypatch):
    """The control: only copies inherit (the elite carried over, as before coverage); every other child is run."""
    monkeypatch.setattr(operators.Bred, "inherits", lambda self, cover, offsets: self.point == operators.SAME)


@pytest.mark.parametrize("semantics", [DEFAULT, SHORT, Semantics(termination="move"), Semantics(solution="lenient", size_pressure="lexicographic")], ids=name_of)
def test_a_run_that_skips_inheriting_children_is_the_run_that_runs_them(semantics, monkeypatch):
    """The control for the skip: the same seeds with every program run give the same runs, record for record;
    and the skip did skip (fewer programs reached the kernel)."""
    sim = Simulator(open_and_blocked_world(), semantics=semantics)
    config = GPConfig.scaled(80, generations=6)
    counted = []
    real = sim.run_flat

    def spy(codes, offsets, cover=None, source=None, known=None):
        counted.append(len(offsets) - 1 - (0 if source is None else int(np.sum(source >= 0))))
        return real(codes, offsets, cover, source, known)

    sim.run_flat = spy
    skipping = [evolve(sim, config, seed=s).to_json() for s in range(4)]
    ran_skipping = sum(counted)
    counted.clear()
    run_everything(monkeypatch)
    assert [evolve(sim, config, seed=s).to_json() for s in range(4)] == skipping
    assert ran_skipping < sum(counted) <= 4 * (80 + 5 * (80 - 8))


def test_a_robust_run_that_skips_inheriting_children_is_the_run_that_runs_them(monkeypatch):
    """Robust evolution: children inherit their parent's outcomes on this generation's episodes (the parents run
    first); the same as running them all, with a paper-style start and a seeded one."""
    sim = Simulator(open_and_blocked_world())
    config = GPConfig.scaled(60, generations=5)
    pool = [parse("(if-not see? s- e+)"), parse("(if-or w- (if-not e- s+ e+) s+ e-)")]
    cases = [dict(perturbation=Perturbation(episodes=4)), dict(perturbation=Perturbation(episodes=4, exact_generations=2), pool=pool, pool_draws=2)]
    counted = []
    real = sim.run_episodes_flat

    def spy(codes, offsets, episodes, cover=None, source=None, known=None):
        counted.append(len(offsets) - 1 - (0 if source is None else int(np.sum(source >= 0))))
        return real(codes, offsets, episodes, cover, source, known)

    sim.run_episodes_flat = spy
    skipping = [evolve(sim, config, seed=s, **kw).to_json() for s in range(3) for kw in cases]
    ran_skipping = sum(counted)
    counted.clear()
    run_everything(monkeypatch)
    assert [evolve(sim, config, seed=s, **kw).to_json() for s in range(3) for kw in cases] == skipping
    assert ran_skipping < sum(counted)


def test_the_lineage_of_each_operator():
    """The elite's copies are SAME; crossover children point at the receiver's replaced symbol; additions at the
    root; extensions at the terminal made an argument; a child the size cap turned into a copy is SAME."""
    elite = [parse("(if-not see? s+ s-)"), parse("(if-and hit? s+ e- w+)")]
    codes, offsets = flatten(elite)
    bred = operators.breed_lineage(np.random.default_rng(3), codes, offsets, 30, 20, 20, 1000)
    assert bred.point[:2].tolist() == [operators.SAME] * 2 and bred.parent[:2].tolist() == [0, 1]
    for k in range(2, 2 + 30):
        parent, at = elite[bred.parent[k]], bred.point[k]
        child = bred.codes[bred.offsets[k] : bred.offsets[k + 1]]
        assert np.array_equal(child[:at], parent[:at])  # the same up to the replaced subtree
        tail = parent[subtree_end(parent, at) :]
        assert np.array_equal(child[len(child) - len(tail) :], tail)  # and after it
    assert (bred.point[32:52] == operators.AT_ROOT).all()
    for k in range(52, 72):
        parent, at = elite[bred.parent[k]], bred.point[k]
        child = bred.codes[bred.offsets[k] : bred.offsets[k + 1]]
        assert parent[at] < FIRST_FUNCTION and child[at] >= FIRST_FUNCTION and len(child) == len(parent) + ARITY[child[at]]
    capped = operators.breed_lineage(np.random.default_rng(3), codes, offsets, 0, 5, 5, 5)
    assert capped.point[2:].tolist() == [operators.SAME] * 10
