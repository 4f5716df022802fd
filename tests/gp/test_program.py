"""The robot program language: S-expressions in and out, and parse errors that say where and why."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from handeye.gp.operators import grow_many
from handeye import program as program_module
from handeye.program import SYMBOLS, ProgramError, depth, is_valid, parse, subtree_end, subtree_ends, to_sexpr


def test_the_paper_style_example():
    """The issue's example reads and prints back unchanged, with the right shape."""
    text = "(if-not see? (if-and inc? hit? s- e+) w+)"
    program = parse(text)
    assert to_sexpr(program) == text
    assert len(program) == 8 and depth(program) == 3
    assert list(subtree_ends(program)) == [8, 2, 7, 4, 5, 6, 7, 8]


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 7), st.floats(0.2, 0.9))
def test_print_then_parse_is_the_identity(seed, max_depth, p):
    """For any grown tree, parse(to_sexpr(tree)) is the same tree, and every subtree end is consistent."""
    program = grow_many(np.random.default_rng(seed), 1, 1, 3000, max_depth, p)[0]
    assert is_valid(program)
    assert np.array_equal(parse(to_sexpr(program)), program)
    ends = subtree_ends(program)
    assert all(ends[i] == subtree_end(program, i) for i in range(len(program)))


def _read(text):
    """What the character-by-character reader makes of a text: the program, or its error's message."""
    try:
        return program_module._parse_read(text, "<program>").tolist()
    except ProgramError as exc:
        return str(exc)


def _parsed(text):
    try:
        return parse(text).tolist()
    except ProgramError as exc:
        return str(exc)


#: the pieces random texts are made of: every symbol, parentheses, white space of several kinds, near misses
_PIECES = list(SYMBOLS) + ["(", ")", " ", "  ", "\n", "\t", "\u00a0", "\x1c", "s", "if", "(if-and", "s+)", "see?see?", "\x07", "é", ";", "; c\n"]


@settings(max_examples=400, deadline=None)
@given(st.lists(st.sampled_from(_PIECES), max_size=40), st.booleans())
def test_the_fast_reader_reads_every_text_as_the_full_reader(pieces, spaced):
    """The regular-expression reader (texts without comments) and the character-by-character one give the same
    program for every text, or the same error: random soups of symbols, parentheses and odd white space."""
    text = (" " if spaced else "").join(pieces)
    assert _parsed(text) == _read(text)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 7), st.floats(0.2, 0.9), st.integers(0, 3))
def test_the_fast_reader_and_printer_on_grown_trees_and_their_damaged_texts(seed, max_depth, p, damage):
    """Grown trees print as the symbol-by-symbol printer prints them, and read back the same by both readers; a
    text with a token dropped, or a parenthesis added, gets the full reader's answer (an error, or the program)."""
    rng = np.random.default_rng(seed)
    program = grow_many(rng, 1, 1, 3000, max_depth, p)[0]
    text = to_sexpr(program)
    assert text == program_module._to_sexpr_walk(program)
    tokens = text.replace("(", "( ").replace(")", " )").split()
    if damage == 1:
        del tokens[int(rng.integers(len(tokens)))]
    elif damage == 2:
        tokens.insert(int(rng.integers(len(tokens) + 1)), "(" if rng.random() < 0.5 else ")")
    elif damage == 3:
        tokens.append(SYMBOLS[int(rng.integers(len(SYMBOLS)))])
    damaged = " ".join(tokens)
    assert _parsed(damaged) == _read(damaged)
    if damage == 0:
        assert _parsed(damaged) == program.tolist()


def test_parts_of_trees_print_symbol_by_symbol():
    """What is not one whole tree (a tree cut short, two trees, a list of codes) prints as the symbol-by-symbol
    printer prints it."""
    for codes in ([13, 0, 1], [13, 0], [0, 1], [12, 13, 6, 0, 1, 2, 3, 4]):
        for program in (np.array(codes, np.int8), codes, np.array(codes, np.int64)):
            assert to_sexpr(program) == program_module._to_sexpr_walk(program)
    assert to_sexpr(np.array([13, 0, 1], np.int8)) == "(if-not s+ s-" and to_sexpr(np.array([0, 1], np.int8)) == "s+ s-"


def test_comments_and_layout_are_ignored():
    """Whitespace, newlines and ';' comments do not matter."""
    assert np.array_equal(parse("(if-not\n  see?   ; look first\n  s-\n  e+)"), parse("(if-not see? s- e+)"))


@pytest.mark.parametrize(
    "text, where, why",
    [
        ("(if-and s+ s-)", "1:14", "takes 4 arguments, got 2"),
        ("(if-not s+ s- w+ e+)", "1:18", "got more"),
        ("(jump s+)", "1:2", "unknown function 'jump'"),
        ("(s+ w+)", "1:2", "is a terminal"),
        ("s+ s-", "1:4", "text after the end"),
        ("(if-not s+ s-", "1:14", "unexpected end"),
        (")", "1:1", "unexpected ')'"),
        ("if-and", "1:1", "is a function"),
        ("s*", "1:1", "unknown symbol 's*'"),
    ],
)
def test_parse_errors_say_where_and_why(text, where, why):
    """Each malformed program raises ProgramError naming line:column and the reason."""
    with pytest.raises(ProgramError) as info:
        parse(text)
    assert where in str(info.value) and why in str(info.value)


def test_empty_program():
    """An empty text is refused."""
    with pytest.raises(ProgramError, match="empty"):
        parse("  ; nothing\n")


def _nested(levels: int) -> str:
    """``(if-not hit? (if-not hit? ... s- s+) s+)``: ``levels`` if-nots, each inside the one before."""
    return "(if-not hit? " * levels + "s-" + " s+)" * levels


def test_a_program_nested_thousands_deep_parses_and_prints():
    """No RecursionError: the parser and the printer walk the text and the tree with explicit stacks."""
    text = _nested(5000)
    program = parse(text)
    assert len(program) == 3 * 5000 + 1 and depth(program) == 5001
    assert to_sexpr(program) == text
    assert is_valid(program) and subtree_end(program, 0) == len(program)


def test_a_deep_program_runs_on_the_robot():
    """The robot controller evaluates the tree with an explicit stack too: a 3,000-deep program runs as its shallow equivalent does."""
    from dataclasses import asdict

    from handeye.act import run_on_robot
    from handeye.lab.robot import LabRobot
    from handeye.lab.scene import load_scene

    scene = load_scene("problem1")
    deep = run_on_robot(LabRobot(scene, seed=1), parse(_nested(3000)))
    shallow = run_on_robot(LabRobot(scene, seed=1), parse("(if-not hit? s- s+)"))
    assert asdict(deep) == asdict(shallow) and deep.moves > 0


@pytest.mark.parametrize(
    "text, where, why",
    [
        ("()", "1:1", "empty list '()'"),
        ("(if-not see? () s+)", "1:14", "empty list '()'"),
        ("((if-not see? s+ s-))", "1:2", "a list inside a list's first place"),
    ],
)
def test_empty_and_headless_lists_are_named(text, where, why):
    """`()` is not "unknown function ')'": the message says it is an empty list, and where."""
    with pytest.raises(ProgramError) as info:
        parse(text)
    assert where in str(info.value) and why in str(info.value)
    assert "unknown function ')'" not in str(info.value)


def test_control_bytes_in_a_symbol_are_shown_escaped():
    """A bell or an escape byte inside a symbol shows as \\x07 / \\x1b in the message, not invisibly."""
    for text, shown in (("(if-not s\x07+ s- e+)", "'s\\x07+'"), ("(ju\x1bmp s+)", "'ju\\x1bmp'"), ("s\u200b+", "'s\\u200b+'")):
        with pytest.raises(ProgramError) as info:
            parse(text)
        message = str(info.value)
        assert shown in message and message.isprintable(), message


def test_run_cli_names_an_empty_list_and_escapes_control_bytes(tmp_path):
    """`handeye run "()" SCENE` exits 2 with the position, before any table is needed; so does a control byte, shown escaped."""
    from typer.testing import CliRunner

    from handeye.cli import app

    runner = CliRunner()
    done = runner.invoke(app, ["run", "()", "problem1"])
    assert done.exit_code == 2 and "<PROGRAM>:1:1: empty list '()'" in done.stderr and done.exception.__class__ is SystemExit
    program = tmp_path / "bell.sexp"
    program.write_bytes(b"(if-not s\x07+ s- e+)")
    done = runner.invoke(app, ["run", str(program), "problem1"])
    assert done.exit_code == 2 and "'s\\x07+'" in done.stderr and "\x07" not in done.stderr


def test_a_deep_program_runs_in_the_simulator():
    """The simulator's compiled walk has a stack as long as the program: a 3,000-deep program runs as its shallow equivalent."""
    from cli_helpers import tiny_world
    from handeye.simulator.execute import Simulator

    simulator = Simulator(tiny_world())
    deep = simulator.run(parse(_nested(3000)))
    assert deep == simulator.run(parse("(if-not hit? s- s+)")) and deep.reached


def test_an_error_names_the_line_of_the_file_the_text_came_from():
    """parse(line, source, first_line=N): the place is the file's, not the line's own (a --pool file's line N)."""
    with pytest.raises(ProgramError, match=r"^pool.txt:7:11: 'if-and' takes 4 arguments"):
        parse("(if-and s+)", source="pool.txt", first_line=7)
    with pytest.raises(ProgramError, match=r"^f:8:5: unknown symbol 'foo'"):
        parse("(if-not\n s+ foo)", source="f", first_line=7)


def test_the_grown_size_distribution_is_what_the_grow_method_grows():
    """operators.grown_sizes, convolved by depth, against 100,000 trees grown by _grow_into: every size's share
    within 4 standard errors, the whole sums to 1, and the largest is the full 4-ary tree of depth 5 (341)."""
    import numpy as np

    from handeye.gp.operators import GROW_DEPTH, GROW_FUNCTIONS, _grown, grown_size_share, grown_sizes

    sizes = grown_sizes()
    assert len(sizes) - 1 == 1 + 4 + 16 + 64 + 256 and sizes.sum() == pytest.approx(1.0)
    _, lengths = _grown(np.random.default_rng(3), 100_000, 1, 400, GROW_DEPTH, GROW_FUNCTIONS)
    seen = np.bincount(lengths, minlength=len(sizes)) / len(lengths)
    error = np.sqrt(sizes * (1 - sizes) / len(lengths))
    assert (np.abs(seen - sizes) <= 4 * error + 1e-5).all()
    assert grown_size_share(40, 100) == pytest.approx(((lengths >= 40) & (lengths <= 100)).mean(), abs=0.01)


def test_initial_sizes_no_grown_tree_has_are_refused_by_the_library_too():
    import numpy as np

    from handeye.gp.operators import initial_flat

    with pytest.raises(ValueError, match="initial sizes 300 to 400: only"):
        initial_flat(np.random.default_rng(0), 10, 300, 400)
    codes, offsets = initial_flat(np.random.default_rng(0), 10, 40, 10**9)  # buffers as large as the largest grown tree, not 10**9
    assert len(offsets) == 11 and np.diff(offsets).max() <= 341


def test_sizes_with_fewer_distinct_programs_than_the_population_are_refused():
    """initial_sizes=4-4: 1,331 distinct programs (an if-not and three of the 11 terminals) are 2.1% of the grown
    trees, so the share passes, but a population of 2,000 distinct programs was never filled (a review found it
    looping). The counts by hand: 11^3 of size 4, 2 x 11^4 of size 5 (if-and or if-or over four terminals), none of 6."""
    import numpy as np

    from handeye.gp.operators import distinct_trees, initial_flat

    counts = distinct_trees()
    assert (counts[4], counts[5], counts[6]) == (11**3, 2 * 11**4, 0)
    with pytest.raises(ValueError, match="only 1,331 distinct programs have that many symbols, fewer than the population of 2,000"):
        initial_flat(np.random.default_rng(0), 2000, 4, 4)
    codes, offsets = initial_flat(np.random.default_rng(0), 1000, 4, 4)
    assert len({codes[offsets[k]:offsets[k + 1]].tobytes() for k in range(1000)}) == 1000
