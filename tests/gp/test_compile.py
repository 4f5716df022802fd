"""The code a program is compiled to before its run (handeye.simulator.execute._compile): one instruction a
terminal, in prefix order, each with what follows it, hand-worked."""

import numpy as np
import pytest

from handeye.program import OPCODE, parse
from handeye.simulator import execute
from handeye.simulator.execute import _AND, _BRANCH, _GOTO, _OR, _PUSH, _compile, _workspace


def compiled(text, eager=True):
    """[(terminal, kind, then, other)] of each instruction, and where each symbol's subtree starts."""
    prog = parse(text)
    ws = _workspace(len(prog), 100)
    length = _compile(prog, eager, ws[10], ws[11], ws[18], ws[0], ws[1], ws[2], ws[3], ws[17])
    code = [(int(ws[10][i]) & 15, int(ws[10][i]) >> 4, int(ws[11][i]), int(ws[18][i])) for i in range(length)]
    return code, ws[17][: len(prog)].tolist()


def op(name):
    return OPCODE[name]


def test_a_terminal_alone_ends_the_evaluation():
    code, first = compiled("s+")
    assert code == [(op("s+"), _GOTO, 1, 1)] and first == [0]


def test_if_not_branches_to_its_third_argument_when_true():
    """(if-not see? s+ s-): see? goes to s- (instruction 2) if true, else to s+ (1); both end the evaluation (3)."""
    code, first = compiled("(if-not see? s+ s-)")
    assert code == [(op("see?"), _BRANCH, 2, 1), (op("s+"), _GOTO, 3, 3), (op("s-"), _GOTO, 3, 3)]
    assert first == [0, 0, 1, 2]


def test_if_and_short_circuit_and_eager():
    """(if-and hit? out? e+ e-). Short-circuit: hit? to out? or e-, out? to e+ or e-. Eager: hit? pushes its value
    and goes on to out?, which and's the two and goes to e+ or e-."""
    short, _ = compiled("(if-and hit? out? e+ e-)", eager=False)
    assert short == [(op("hit?"), _BRANCH, 1, 3), (op("out?"), _BRANCH, 2, 3), (op("e+"), _GOTO, 4, 4), (op("e-"), _GOTO, 4, 4)]
    eager, _ = compiled("(if-and hit? out? e+ e-)")
    assert [row[:3] for row in eager] == [(op("hit?"), _PUSH, 1), (op("out?"), _AND, 2), (op("e+"), _GOTO, 4), (op("e-"), _GOTO, 4)]
    assert eager[1][3] == 3


def test_if_or_short_circuit_and_eager():
    short, _ = compiled("(if-or hit? out? e+ e-)", eager=False)
    assert short == [(op("hit?"), _BRANCH, 2, 1), (op("out?"), _BRANCH, 2, 3), (op("e+"), _GOTO, 4, 4), (op("e-"), _GOTO, 4, 4)]
    eager, _ = compiled("(if-or hit? out? e+ e-)")
    assert eager[1][:4] == (op("out?"), _OR, 2, 3)


def test_a_nested_if_passes_on_what_follows_it_to_each_of_its_exits():
    """(if-not (if-not see? inc? dec?) s+ s-): the inner if-not is the condition, so both its exits (inc?, dec?)
    branch as the condition does: to s- (3) if true, else s+ (2)."""
    code, first = compiled("(if-not (if-not see? inc? dec?) s+ s-)")
    assert code == [(op("see?"), _BRANCH, 2, 1), (op("inc?"), _BRANCH, 4, 3), (op("dec?"), _BRANCH, 4, 3), (op("s+"), _GOTO, 5, 5), (op("s-"), _GOTO, 5, 5)]
    assert first == [0, 0, 0, 1, 2, 3, 4]


def test_an_eager_condition_nested_in_a_second_condition_keeps_its_own_value_on_the_stack():
    """(if-and hit? (if-or see? out? inc? dec?) e+ e-), eager: hit? pushes; see? pushes; out? or's with see? and
    goes to inc? or dec?; each of those is the outer second condition, so each and's with hit? and goes to e+ or e-."""
    code, _ = compiled("(if-and hit? (if-or see? out? inc? dec?) e+ e-)")
    assert code[0][:3] == (op("hit?"), _PUSH, 1) and code[1][:3] == (op("see?"), _PUSH, 2)
    assert code[2] == (op("out?"), _OR, 3, 4)
    assert code[3] == (op("inc?"), _AND, 5, 6) and code[4] == (op("dec?"), _AND, 5, 6)
    assert code[5][:3] == (op("e+"), _GOTO, 7) and code[6][:3] == (op("e-"), _GOTO, 7)


def test_the_code_runs_as_the_tree_walk_on_every_reading():
    """The compiled kernel against the reference interpreter on programs with deep nesting."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from reference import reference_run
    from test_semantics import world

    from handeye.gp.operators import initial_population
    from handeye.semantics import Semantics

    programs = initial_population(np.random.default_rng(11), 60, 60, 200)
    for semantics in (Semantics(), Semantics(conditions="short-circuit"), Semantics(termination="move")):
        sim = execute.Simulator(world(), semantics=semantics)
        for program in programs:
            outcome = sim.run(program, trace=False)
            ref = reference_run(sim.world, program, semantics)
            assert (outcome.reached, outcome.dead, outcome.evaluations, outcome.moves, outcome.contacts, outcome.pain, outcome.not_see) == (
                ref["reached"], ref["dead"], ref["evaluations"], ref["moves"], ref["contacts"], ref["pain"], ref["not_see"])
            assert outcome.sum_distance == pytest.approx(ref["sum_distance"], rel=1e-12) and outcome.final_distance == ref["final_distance"]
