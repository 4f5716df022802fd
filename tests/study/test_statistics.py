"""Koza's performance statistics (handeye.grading.statistics)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handeye.grading.statistics import (
    CONVENTIONS,
    BootstrapInterval,
    Effort,
    EffortReport,
    bootstrap_effort_interval,
    effort_report,
    individuals_to_process,
    minimum_effort,
    runs_required,
    success_probability,
    wilson_effort_interval,
    wilson_interval,
)

INF = math.inf
FAST = settings(max_examples=60, deadline=None)


@st.composite
def experiments(draw, max_generations: int = 12, max_runs: int = 40):
    """(first_solved, population, generations, z)."""
    generations = draw(st.integers(0, max_generations))
    first = draw(st.lists(st.one_of(st.none(), st.integers(0, generations)), min_size=1, max_size=max_runs))
    population = draw(st.integers(1, 1000))
    z = draw(st.floats(0.5, 0.999))
    return first, population, generations, z


# --------------------------------------------------------- hand-worked cases


def test_paper_problem2_effort_2800():
    """M = 400, every run solved at generation 7 (P = 1 from 7 on): E_paper = 400*7 = 2800."""
    rep = effort_report([7] * 20, population=400, generations=10)
    assert rep.p_success == (0.0,) * 7 + (1.0,) * 4
    assert rep.r == (INF,) * 7 + (1,) * 4
    assert rep.i_paper == (INF,) * 7 + (2800, 3200, 3600, 4000)
    assert rep.i_koza == (INF,) * 7 + (3200, 3600, 4000, 4400)
    assert (rep.effort_paper.effort, rep.effort_paper.generation, rep.effort_paper.r) == (2800, 7, 1)
    assert (rep.effort_koza.effort, rep.effort_koza.generation) == (3200, 7)


def test_paper_2800_with_earlier_partial_success():
    """P = 0.2, 0.4, 0.6, 0.8 at generations 3..6 and 1 from 7: hand-computed I, E_paper = 2800."""
    # R(0.2) = ceil(4.6052/0.2231) = 21, R(0.4) = ceil(9.015) = 10,
    # R(0.6) = ceil(5.026) = 6, R(0.8) = ceil(2.861) = 3, R(1) = 1.
    rep = effort_report([3, 4, 5, 6, 7] * 4, population=400, generations=10)
    assert rep.r == (INF,) * 3 + (21, 10, 6, 3) + (1,) * 4
    assert rep.i_paper == (INF,) * 3 + (25200, 16000, 12000, 7200, 2800, 3200, 3600, 4000)
    assert rep.i_koza == (INF,) * 3 + (33600, 20000, 14400, 8400, 3200, 3600, 4000, 4400)
    assert (rep.effort_paper.effort, rep.effort_paper.generation) == (2800, 7)
    assert (rep.effort_koza.effort, rep.effort_koza.generation) == (3200, 7)


def test_half_solved_at_generation_5():
    """20 runs, 10 solved at 5: P(5) = 0.5, R = 7, I_paper(5) = 14000, I_koza(5) = 16800."""
    rep = effort_report([5] * 10 + [None] * 10, population=400, generations=10)
    assert (rep.runs, rep.solved) == (20, 10)
    assert rep.p_success[5] == 0.5
    assert rep.r[5] == 7  # ceil(log 0.01 / log 0.5) = ceil(6.644)
    assert rep.i_paper[5] == 14000 and rep.i_koza[5] == 16800
    assert rep.i_paper[5:] == (14000, 16800, 19600, 22400, 25200, 28000)
    assert rep.effort_paper == Effort("paper", 14000, 5, 0.5, 7, rep.effort_paper.wilson)
    assert (rep.effort_koza.effort, rep.effort_koza.generation) == (16800, 5)


def test_minimum_not_at_first_success():
    """[1, 2, 2, never], M = 100: R = 17, 4, 4 give E_paper = 800 and E_koza = 1200, both at 2."""
    rep = effort_report([1, 2, 2, None], population=100, generations=3)
    assert rep.p_success == (0.0, 0.25, 0.75, 0.75)
    assert rep.r == (INF, 17, 4, 4)
    assert rep.i_paper == (INF, 1700, 800, 1200)
    assert rep.i_koza == (INF, 3400, 1200, 1600)
    assert (rep.effort_paper.effort, rep.effort_paper.generation) == (800, 2)
    assert (rep.effort_koza.effort, rep.effort_koza.generation) == (1200, 2)


@pytest.mark.parametrize(
    ("p", "z", "expected"),
    [(0.5, 0.99, 7), (0.9, 0.99, 2), (0.9, 0.999, 3), (0.5, 0.75, 2), (0.99, 0.99, 1), (1.0, 0.99, 1), (0.0, 0.99, INF)],
)
def test_runs_required_hand_values(p, z, expected):
    """R(z) hand values, including ratios that are exact integers (no float overshoot)."""
    assert runs_required(p, z) == expected


def test_wilson_hand_value():
    """Wilson 95% interval for 10/20 is 0.5 -/+ 0.2007 (scipy's Wilson, no continuity correction)."""
    lo, hi = wilson_interval(10, 20)
    assert lo == pytest.approx(0.29929801, abs=1e-8) and hi == pytest.approx(0.70070199, abs=1e-8)
    w = effort_report([5] * 10 + [None] * 10, 400, 10).effort_paper.wilson
    # R(0.7007) = ceil(3.81) = 4 -> 8000; R(0.2993) = ceil(12.94) = 13 -> 26000.
    assert (w.generation, w.effort_lower, w.effort_upper) == (5, 8000, 26000)


# ---------------------------------------------------------------- edge cases


def test_no_run_solved():
    """No run solved: efforts infinite, generation, R, P and intervals None, JSON None."""
    rep = effort_report([None] * 5, population=400, generations=10)
    assert rep.solved == 0 and rep.p_success == (0.0,) * 11
    for eff in (rep.effort_paper, rep.effort_koza):
        assert eff.effort == INF and eff.generation is None and eff.wilson is None
        assert eff.r is None and eff.p_success is None
    assert rep.to_json()["effort"]["paper"]["effort"] is None
    assert wilson_effort_interval([None] * 5, 400, 10) is None
    boot = bootstrap_effort_interval([None] * 5, 400, 10, seed=0, resamples=50)
    assert (boot.effort, boot.lower, boot.upper, boot.undefined_fraction) == (INF, INF, INF, 1.0)


def test_all_solved_at_generation_zero():
    """All solved at 0: E_koza = M at 0; paper's I(0) is undefined, so E_paper = M at 1."""
    rep = effort_report([0] * 6, population=400, generations=10)
    assert rep.i_paper[0] == INF and rep.i_paper[1] == 400
    assert (rep.effort_koza.effort, rep.effort_koza.generation) == (400, 0)
    assert (rep.effort_paper.effort, rep.effort_paper.generation) == (400, 1)
    assert rep.effort_koza.wilson.p_upper == 1.0 and rep.effort_koza.wilson.effort_lower == 400


def test_zero_generations_paper_undefined():
    """G = 0: only Koza's effort is defined."""
    rep = effort_report([0, None], population=10, generations=0)
    assert rep.effort_paper.effort == INF and rep.effort_paper.wilson is None
    assert (rep.effort_koza.effort, rep.effort_koza.generation) == (70, 0)


@pytest.mark.parametrize("outcome", [None, 0, 3, 10])
def test_single_run(outcome):
    """N = 1: P is 0 or 1, E is M*i (or undefined) and the Wilson interval is wide."""
    rep = effort_report([outcome], population=400, generations=10)
    if outcome is None:
        assert rep.effort_koza.effort == INF
        return
    assert rep.effort_koza.effort == 400 * (outcome + 1)
    assert rep.effort_paper.effort == 400 * max(outcome, 1)
    w = rep.effort_koza.wilson
    assert w.p_upper == 1.0 and w.p_lower < 0.25 and w.effort_upper > w.effort_lower


# ----------------------------------------------------------------- invariants


@FAST
@given(experiments())
def test_p_is_nondecreasing_fraction(exp):
    """P(M, i) is non-decreasing, in [0, 1], equals the brute-force fraction and ends at solved/N."""
    first, _, generations, _ = exp
    p = success_probability(first, generations)
    assert p.shape == (generations + 1,)
    assert np.all(np.diff(p) >= 0) and np.all((p >= 0) & (p <= 1))
    for i in range(generations + 1):
        assert p[i] == sum(g is not None and g <= i for g in first) / len(first)


@FAST
@given(experiments())
def test_koza_at_least_paper(exp):
    """I_koza >= I_paper wherever the paper's I is defined (i >= 1), and E_koza >= E_paper when E_paper exists."""
    rep = effort_report(*exp)
    assert all(k >= p for k, p in zip(rep.i_koza[1:], rep.i_paper[1:]))
    if rep.effort_paper.effort != INF:
        assert rep.effort_koza.effort >= rep.effort_paper.effort
    if rep.generations >= 1:
        assert (rep.effort_paper.effort == INF) == (rep.effort_koza.effort == INF)


@FAST
@given(experiments())
def test_effort_attained_at_argmin(exp):
    """E = I(i*), I(j) >= E for all j and I(j) > E for j < i* (earliest minimiser)."""
    rep = effort_report(*exp)
    for eff, curve in ((rep.effort_paper, rep.i_paper), (rep.effort_koza, rep.i_koza)):
        assert eff.effort == min(curve)
        if eff.generation is None:
            assert eff.effort == INF
            continue
        assert curve[eff.generation] == eff.effort
        assert all(v > eff.effort for v in curve[: eff.generation])
        assert eff.r == rep.r[eff.generation] and eff.p_success == rep.p_success[eff.generation]
        assert minimum_effort(curve) == (eff.effort, eff.generation)


@FAST
@given(experiments())
def test_report_matches_array_functions(exp):
    """effort_report's curves equal success_probability / runs_required / individuals_to_process."""
    first, population, generations, z = exp
    rep = effort_report(first, population, generations, z)
    p = success_probability(first, generations)
    np.testing.assert_array_equal(rep.p_success, p)
    np.testing.assert_array_equal(rep.r, runs_required(p, z))
    for convention, curve in zip(CONVENTIONS, (rep.i_paper, rep.i_koza)):
        np.testing.assert_array_equal(curve, individuals_to_process(p, population, z, convention))


@FAST
@given(st.floats(1e-6, 1.0), st.floats(0.01, 0.999999))
def test_runs_required_is_smallest_sufficient(p, z):
    """R(z) is the smallest R >= 1 with 1 - (1 - P)**R >= z (up to rounding)."""
    r = runs_required(p, z)
    assert isinstance(r, int) and r >= 1
    assert 1 - (1 - p) ** r >= z - 1e-9
    if r > 1:
        assert 1 - (1 - p) ** (r - 1) < z + 1e-9


@FAST
@given(st.integers(1, 200).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))), st.floats(0.5, 0.999))
def test_wilson_contains_point_estimate(kn, confidence):
    """The Wilson interval lies in [0, 1] and contains k/n."""
    k, n = kn
    lo, hi = wilson_interval(k, n, confidence)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


@FAST
@given(st.integers(1, 60).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))), st.integers(2, 5))
def test_wilson_narrows_with_more_runs(kn, factor):
    """The same proportion from factor-times more runs gives a strictly narrower Wilson interval."""
    k, n = kn
    lo, hi = wilson_interval(k, n)
    lo2, hi2 = wilson_interval(k * factor, n * factor)
    assert hi2 - lo2 < hi - lo


@FAST
@given(experiments(max_runs=20), st.integers(2, 4))
def test_effort_interval_contains_effort_and_narrows(exp, factor):
    """The Wilson effort interval contains E, and replicating every run narrows (never widens) it."""
    first, population, generations, z = exp
    rep = effort_report(first, population, generations, z)
    big = effort_report(first * factor, population, generations, z)
    for eff, eff_big in ((rep.effort_paper, big.effort_paper), (rep.effort_koza, big.effort_koza)):
        assert (eff.effort, eff.generation) == (eff_big.effort, eff_big.generation)
        if eff.wilson is None:
            assert eff.effort == INF
            continue
        w, wb = eff.wilson, eff_big.wilson
        assert w.effort_lower <= eff.effort <= w.effort_upper
        assert w.p_lower <= eff.p_success <= w.p_upper
        assert w.effort_lower <= wb.effort_lower and wb.effort_upper <= w.effort_upper
        assert wilson_effort_interval(first, population, generations, convention=eff.convention, z=z) == w


@FAST
@given(experiments(max_runs=15), st.integers(0, 2**32 - 1), st.sampled_from(CONVENTIONS))
def test_bootstrap_deterministic_by_seed(exp, seed, convention):
    """The same int seed gives the same bootstrap interval; lower <= upper; point effort matches the report."""
    first, population, generations, z = exp
    kwargs = dict(seed=seed, convention=convention, z=z, resamples=200)
    a = bootstrap_effort_interval(first, population, generations, **kwargs)
    b = bootstrap_effort_interval(first, population, generations, **kwargs)
    assert a == b and a.seed == seed and a.lower <= a.upper
    rep = effort_report(first, population, generations, z)
    assert a.effort == (rep.effort_paper if convention == "paper" else rep.effort_koza).effort


def test_bootstrap_generator_and_degenerate_case():
    """A Generator seed is reproducible via default_rng; identical runs give a zero-width interval."""
    first = [1, 3, 3, None, 5, 2, None, 4]
    a = bootstrap_effort_interval(first, 400, 10, seed=np.random.default_rng(7), resamples=500)
    b = bootstrap_effort_interval(first, 400, 10, seed=np.random.default_rng(7), resamples=500)
    assert a == b and a.seed is None and isinstance(a, BootstrapInterval)
    c = bootstrap_effort_interval([7] * 20, 400, 10, seed=1, resamples=100)
    assert (c.lower, c.effort, c.upper) == (2800, 2800, 2800)


@FAST
@given(experiments())
def test_to_json_is_plain_and_strict(exp):
    """to_json() survives json.dumps(allow_nan=False) and maps every infinity to None."""
    rep = effort_report(*exp)
    data = json.loads(json.dumps(rep.to_json(), allow_nan=False))
    assert data["i_paper"] == [None if v == INF else v for v in rep.i_paper]
    assert data["r"] == [None if v == INF else v for v in rep.r]
    assert data["first_solved"] == list(exp[0])
    assert data["effort"]["koza"]["effort"] == (None if rep.effort_koza.effort == INF else rep.effort_koza.effort)


def test_results_are_frozen():
    """The result dataclasses are immutable."""
    rep = effort_report([2, None], 400, 10)
    assert isinstance(rep, EffortReport)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rep.runs = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        rep.effort_paper.wilson.p_lower = 0.0


# ------------------------------------------------------------- invalid input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"first_solved": [1, -1]}, "negative"),
        ({"first_solved": [11]}, "exceeds the last generation 10"),
        ({"first_solved": [2.5]}, "int or None"),
        ({"first_solved": [True]}, "int or None"),
        ({"first_solved": ["3"]}, "int or None"),
        ({"first_solved": []}, "empty"),
        ({"first_solved": "12"}, "sequence"),
        ({"population": 0}, "population"),
        ({"population": -5}, "population"),
        ({"population": 2.0}, "population"),
        ({"generations": -1}, "generations"),
        ({"generations": 1.5}, "generations"),
        ({"z": 0.0}, "z must be strictly between 0 and 1"),
        ({"z": 1.0}, "z must be strictly between 0 and 1"),
        ({"z": 1.5}, "z must be strictly between 0 and 1"),
        ({"z": -0.1}, "z must be strictly between 0 and 1"),
        ({"z": float("nan")}, "z must be strictly between 0 and 1"),
        ({"z": "0.99"}, "z must be a number"),
        ({"confidence": 0.0}, "confidence"),
        ({"confidence": 1.0}, "confidence"),
    ],
)
def test_invalid_report_input_raises(kwargs, match):
    """Every invalid effort_report argument raises ValueError with a clear message."""
    args = {"first_solved": [1, None], "population": 400, "generations": 10} | kwargs
    with pytest.raises(ValueError, match=match):
        effort_report(**args)


@pytest.mark.parametrize(
    "call",
    [
        lambda: runs_required(1.2),
        lambda: runs_required(-0.1),
        lambda: runs_required(float("nan")),
        lambda: runs_required(0.5, z=1.0),
        lambda: individuals_to_process([0.5], 400, convention="other"),
        lambda: individuals_to_process([], 400),
        lambda: individuals_to_process([0.5], 0),
        lambda: minimum_effort([]),
        lambda: minimum_effort([1.0, float("nan")]),
        lambda: success_probability([3], 2),
        lambda: wilson_interval(5, 4),
        lambda: wilson_interval(0, 0),
        lambda: wilson_interval(1, 2, confidence=1.5),
        lambda: wilson_effort_interval([1], 400, 10, convention="koza2"),
        lambda: bootstrap_effort_interval([1], 400, 10, seed=0, resamples=0),
        lambda: bootstrap_effort_interval([1], 400, 10, seed=-1),
        lambda: bootstrap_effort_interval([1], 400, 10, seed="x"),
        lambda: bootstrap_effort_interval([1], 400, 10, seed=0, confidence=0.0),
    ],
)
def test_invalid_function_input_raises(call):
    """Every lower-level function rejects invalid input with ValueError."""
    with pytest.raises(ValueError):
        call()


@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_wilson_interval_equals_scipys(confidence):
    """Our closed form (no scipy.stats at start-up) gives scipy's Wilson interval to 1e-12 on every count up to 60."""
    from scipy.stats import binomtest

    for n in (1, 2, 5, 20, 40, 60):
        for x in range(n + 1):
            ci = binomtest(x, n).proportion_ci(confidence_level=confidence, method="wilson")
            low, high = wilson_interval(x, n, confidence)
            assert low == pytest.approx(ci.low, abs=1e-12) and high == pytest.approx(ci.high, abs=1e-12)
