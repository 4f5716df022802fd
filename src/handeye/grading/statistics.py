"""Koza's performance statistics: P(M,i), R(z), I(M,i,z) and the effort E.

The paper (Chongstitvatana and Polvichai, section 6, "Results and
discussion") reports its results as Koza's *performance curves* (Koza,
*Genetic Programming II*, MIT Press, 1994, pp. 99-105, the paper's
reference [13]):

* ``P(M, i)``, the cumulative probability that a single run with population
  ``M`` has found a solution by generation ``i``, estimated from ``N``
  independent runs as the fraction of runs solved at or before ``i``;
* ``R(z) = ceil(log(1 - z) / log(1 - P(M, i)))``, the number of independent
  runs needed to find a solution with probability ``z`` (the paper uses
  ``z = 0.99``);
* ``I(M, i, z)``, the number of individuals that must be processed, and
* the *effort* ``E = min_i I(M, i, z)``, the paper's measure of difficulty
  (Table 1: 16000, 2800 and 72000 individuals for problems 1, 2 and 3).

Generation numbering
--------------------
This module numbers the **initial random population generation 0**.  A run
with ``generations = G`` evaluates generations ``0, 1, ..., G``, i.e.
``G + 1`` populations; the paper's 10 generations are ``G = 9``
(:data:`PAPER_GENERATIONS`, 10 populations, the paper's "4000 programs for
each problem") with ``M = 400`` (:data:`PAPER_POPULATION`).  A run's outcome is the
generation at which it *first* found a solution, an int in ``0..G``, or
``None`` if it never did.  Every per-generation sequence below has
``G + 1`` entries, index ``i`` being generation ``i``.

Two conventions for I(M, i, z)
------------------------------
Both are computed and always reported under their own names:

``"paper"``
    ``I = R(z) * M * i``, the formula printed in the paper's section 6,
    applied to the zero-based generation index ``i``.  At ``i = 0`` the
    formula would claim that *no* individuals need processing, so any run
    solved in the initial population would make ``E = 0``.  That value is
    meaningless, so ``I_paper(0)`` is reported as undefined (``math.inf``
    in arrays and dataclasses, ``None`` in JSON) and the paper's effort is
    minimised over ``i = 1..G`` only.  With ``G = 0`` it is therefore never
    defined.
``"koza"``
    ``I = R(z) * M * (i + 1)``, Koza's own definition: generation 0 is a
    population that has to be processed, so by generation ``i`` a run has
    processed ``i + 1`` populations.

Because ``R`` is non-increasing in ``i``, ``E_koza >= E_paper`` whenever both
are defined.  If the paper numbered its initial population generation 1
(its text speaks of "the final (10th) generation"), then the paper's formula
on *its* labels equals the Koza convention on *our* labels; which one
reproduces Table 1 depends on that, so neither is privileged here.

Confidence intervals
--------------------
:func:`wilson_effort_interval` follows Walker, Edwards and Messom
("Confidence intervals for computational effort comparisons", EuroGP 2007):
the Wilson score interval (without continuity correction, computed by
:meth:`scipy.stats.binomtest` ``.proportion_ci(method="wilson")``) for
``P(M, i*)`` at the minimising generation ``i*`` is mapped through ``R`` and
``I`` at that fixed ``i*``.  A higher ``P`` gives a lower effort, so the
upper end of the ``P`` interval gives the lower end of the effort interval.
It ignores the uncertainty in the choice of ``i*`` itself.
:func:`bootstrap_effort_interval` is the alternative: resample the runs with
replacement, recompute ``E`` (re-minimising over ``i``) and take the
percentile interval.

All functions are pure: they take plain Python numbers, sequences or numpy
arrays and never touch global state (the bootstrap takes an explicit seed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from statistics import NormalDist

__all__ = [
    "CONVENTIONS",
    "PAPER_GENERATIONS",
    "PAPER_POPULATION",
    "PAPER_Z",
    "BootstrapInterval",
    "Effort",
    "EffortReport",
    "WilsonInterval",
    "bootstrap_effort_interval",
    "effort_report",
    "individuals_to_process",
    "minimum_effort",
    "runs_required",
    "success_probability",
    "wilson_effort_interval",
    "wilson_interval",
]

Convention = Literal["paper", "koza"]
#: The two conventions for I(M, i, z), see the module docstring.
CONVENTIONS: tuple[Convention, ...] = ("paper", "koza")
#: Last generation index of the paper's runs (initial population = generation 0).
PAPER_GENERATIONS = 9  # the last generation index: 10 populations, 0 to 9
#: The paper's population size M.
PAPER_POPULATION = 400
#: The paper's confidence factor z.
PAPER_Z = 0.99

# Relative slack on the ceiling in R(z): log(1-z)/log(1-P) is often an
# integer in exact arithmetic (z = 0.99, P = 0.9 gives 2) but lands a few ulp
# either side of it in floating point.
_CEIL_SLACK = 1e-10


# ----------------------------------------------------------------- validation


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _check_generations(generations: object) -> int:
    if not _is_int(generations) or generations < 0:
        raise ValueError(f"generations must be an integer >= 0 (the last generation index), got {generations!r}")
    return int(generations)


def _check_population(population: object) -> int:
    if not _is_int(population) or population < 1:
        raise ValueError(f"population must be an integer >= 1, got {population!r}")
    return int(population)


def _check_open_unit(name: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number strictly between 0 and 1, got {value!r}")
    if not 0.0 < float(value) < 1.0:
        raise ValueError(f"{name} must be strictly between 0 and 1, got {value!r}")
    return float(value)


def _check_convention(convention: object) -> Convention:
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {CONVENTIONS}, got {convention!r}")
    return convention  # type: ignore[return-value]


def _checked(population: object, generations: object, z: object, confidence: object, convention: object) -> tuple[int, int, float, float, Convention]:
    """The settings every effort interval takes, checked once at the public function a caller reached."""
    return _check_population(population), _check_generations(generations), _check_open_unit("z", z), _check_open_unit("confidence", confidence), _check_convention(convention)


def _first_solved_array(first_solved: Sequence[int | None], generations: int) -> np.ndarray:
    """Validate run outcomes; return them as int64 with ``generations + 1`` for "never"."""
    if isinstance(first_solved, (str, bytes)) or not isinstance(first_solved, (Sequence, np.ndarray)):
        raise ValueError(f"first_solved must be a sequence of generation numbers or None, got {first_solved!r}")
    if len(first_solved) == 0:
        raise ValueError("first_solved is empty: at least one run is needed")
    out = np.empty(len(first_solved), dtype=np.int64)
    for run, gen in enumerate(first_solved):
        if gen is None:
            out[run] = generations + 1
        elif not _is_int(gen):
            raise ValueError(f"run {run}: first-solved generation must be an int or None, got {gen!r}")
        elif gen < 0:
            raise ValueError(f"run {run}: first-solved generation {gen} is negative (the initial population is generation 0)")
        elif gen > generations:
            raise ValueError(f"run {run}: first-solved generation {gen} exceeds the last generation {generations}")
        else:
            out[run] = gen
    return out


def _probability_array(p_success: object) -> np.ndarray:
    p = np.asarray(p_success, dtype=np.float64)
    if np.any(np.isnan(p)) or np.any(p < 0.0) or np.any(p > 1.0):
        raise ValueError(f"success probabilities must lie in [0, 1], got {p_success!r}")
    return p


# ------------------------------------------------------------ core statistics


def success_probability(first_solved: Sequence[int | None], generations: int) -> np.ndarray:
    """Koza's cumulative probability of success ``P(M, i)`` for ``i = 0..G``.

    Parameters
    ----------
    first_solved : sequence of int or None
        For each of ``N >= 1`` independent runs, the generation (``0..G``,
        initial population = 0) at which it first found a solution, or
        ``None`` if it never did.
    generations : int
        ``G``, the last generation index of every run (the paper: 10).

    Returns
    -------
    numpy.ndarray
        Float array of length ``G + 1``; entry ``i`` is the fraction of runs
        solved at or before generation ``i``.  It is non-decreasing.

    Raises
    ------
    ValueError
        If ``generations < 0``, ``first_solved`` is empty, or an entry is
        not ``None`` nor an int in ``0..G``.
    """
    generations = _check_generations(generations)
    return _p_curve(_first_solved_array(first_solved, generations), generations)


def _p_curve(solved: np.ndarray, generations: int) -> np.ndarray:
    """P(M, i), i = 0..G, from validated outcomes (``G + 1`` meaning "never")."""
    counts = np.bincount(solved, minlength=generations + 2)[: generations + 1]
    return np.cumsum(counts) / solved.size


def _runs_required_array(p: np.ndarray, z: float) -> np.ndarray:
    """R(z) for an array of probabilities (float, ``inf`` where ``P = 0``)."""
    out = np.full(p.shape, np.inf)
    out[p >= 1.0] = 1.0
    partial = (p > 0.0) & (p < 1.0)
    ratio = math.log1p(-z) / np.log1p(-p[partial])
    out[partial] = np.maximum(1.0, np.ceil(ratio * (1.0 - _CEIL_SLACK)))
    return out


def runs_required(p_success, z: float = PAPER_Z):
    """Number of independent runs ``R(z)`` needed to succeed with probability ``z``.

    ``R(z) = ceil(log(1 - z) / log(1 - P))``, i.e. the smallest ``R >= 1``
    with ``1 - (1 - P)**R >= z``; ``R = 1`` when ``P = 1`` and ``R = inf``
    when ``P = 0``.  The ceiling is taken with a relative slack of 1e-10 so
    that ratios which are integers in exact arithmetic (``z = 0.99``,
    ``P = 0.9`` gives 2) are not pushed up by rounding error.

    Parameters
    ----------
    p_success : float or array_like of float
        Probability (or probabilities) of success of one run, in ``[0, 1]``.
    z : float, default 0.99
        Required probability of at least one success, in ``(0, 1)``.

    Returns
    -------
    int, float or numpy.ndarray
        For a scalar ``p_success``: an ``int``, or ``math.inf`` if
        ``P = 0``.  For an array: a float array of the same shape (whole
        numbers, ``inf`` where ``P = 0``).

    Raises
    ------
    ValueError
        If ``z`` is not in ``(0, 1)`` or a probability is outside ``[0, 1]``.
    """
    z = _check_open_unit("z", z)
    p = _probability_array(p_success)
    r = _runs_required_array(p, z)
    if r.ndim == 0:
        return _count(float(r))
    return r


def individuals_to_process(
    p_success,
    population: int,
    z: float = PAPER_Z,
    convention: Convention = "paper",
) -> np.ndarray:
    """Koza's ``I(M, i, z)`` for every generation ``i = 0..G``.

    Parameters
    ----------
    p_success : array_like of float
        ``P(M, i)`` for ``i = 0..G`` (as from :func:`success_probability`).
    population : int
        ``M``, the population size (the paper: 400).
    z : float, default 0.99
        Confidence factor, in ``(0, 1)``.
    convention : {"paper", "koza"}, default "paper"
        ``"paper"``: ``I = R(z) * M * i`` (the paper's section 6), undefined
        (``inf``) at ``i = 0``; ``"koza"``: ``I = R(z) * M * (i + 1)``
        (Koza counts generation 0 as a processed population).

    Returns
    -------
    numpy.ndarray
        Float array of length ``G + 1``, whole numbers, ``inf`` where
        ``P = 0`` (and at ``i = 0`` under the paper's convention).

    Raises
    ------
    ValueError
        For ``population < 1``, ``z`` outside ``(0, 1)``, a probability
        outside ``[0, 1]``, an empty or non-1-D ``p_success``, or an unknown
        convention.
    """
    population = _check_population(population)
    z = _check_open_unit("z", z)
    convention = _check_convention(convention)
    p = _probability_array(p_success)
    if p.ndim != 1 or p.size == 0:
        raise ValueError("p_success must be a non-empty 1-D sequence, one entry per generation 0..G")
    r = _runs_required_array(p, z)
    return _individuals(r[np.newaxis, :], population, convention)[0]


def _individuals(r: np.ndarray, population: int, convention: Convention) -> np.ndarray:
    """I from R (shape ``(..., G + 1)``), avoiding ``inf * 0``."""
    gens = np.arange(r.shape[-1], dtype=np.float64)
    processed = gens if convention == "paper" else gens + 1.0
    with np.errstate(invalid="ignore"):
        out = r * population * processed
    if convention == "paper":
        out[..., 0] = np.inf
    return out


def minimum_effort(individuals) -> tuple[int | float, int | None]:
    """The effort ``E = min_i I(M, i, z)`` and the generation ``i*`` attaining it.

    Parameters
    ----------
    individuals : array_like of float
        ``I(M, i, z)`` for ``i = 0..G`` (``inf`` where undefined).

    Returns
    -------
    effort : int or float
        ``E`` as an ``int``, or ``math.inf`` if every entry is infinite
        (no run ever succeeded).
    generation : int or None
        The earliest generation at which the minimum is attained, or
        ``None`` if ``E`` is infinite.

    Raises
    ------
    ValueError
        If ``individuals`` is empty, not 1-D, or holds NaN or negative values.
    """
    values = np.asarray(individuals, dtype=np.float64)
    if values.ndim != 1 or values.size == 0:
        raise ValueError("individuals must be a non-empty 1-D sequence, one entry per generation")
    if np.any(np.isnan(values)) or np.any(values < 0):
        raise ValueError(f"individuals must be non-negative numbers or inf, got {individuals!r}")
    best = int(np.argmin(values))
    if not np.isfinite(values[best]):
        return math.inf, None
    return _count(float(values[best])), best


# ----------------------------------------------------------- Wilson intervals


def wilson_interval(successes: int, runs: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided Wilson score interval for a binomial proportion.

    Wilson's closed form (no continuity correction), the normal quantile from
    the standard library's :class:`statistics.NormalDist`; equal to
    ``scipy.stats.binomtest(successes, runs).proportion_ci(
    confidence_level=confidence, method="wilson")`` (tested), without
    importing scipy.stats (a second at start-up).  The result always
    contains ``successes / runs``.

    Parameters
    ----------
    successes : int
        Number of successful runs, ``0 <= successes <= runs``.
    runs : int
        Number of runs, ``>= 1``.
    confidence : float, default 0.95
        Confidence level, in ``(0, 1)``.

    Returns
    -------
    tuple of float
        ``(lower, upper)``, with ``0 <= lower <= successes/runs <= upper <= 1``.

    Raises
    ------
    ValueError
        For ``runs < 1``, ``successes`` outside ``0..runs`` or
        ``confidence`` outside ``(0, 1)``.
    """
    if not _is_int(runs) or runs < 1:
        raise ValueError(f"runs must be an integer >= 1, got {runs!r}")
    if not _is_int(successes) or not 0 <= successes <= runs:
        raise ValueError(f"successes must be an integer in 0..{runs}, got {successes!r}")
    confidence = _check_open_unit("confidence", confidence)
    x, n = int(successes), int(runs)
    z = NormalDist().inv_cdf(1.0 - (1.0 - confidence) / 2.0)
    z2 = z * z
    center = (x + z2 / 2.0) / (n + z2)
    half = z * math.sqrt(x * (n - x) / n + z2 / 4.0) / (n + z2)
    low, high = max(0.0, center - half), min(1.0, center + half)
    point = x / n
    # Guard against rounding putting the point estimate a few ulp outside.
    return min(low, point), max(high, point)


@dataclass(frozen=True)
class WilsonInterval:
    """Walker-Edwards-Messom interval for the effort at a fixed generation.

    Attributes
    ----------
    generation : int
        The minimising generation ``i*`` at which ``P`` was bounded.
    successes, runs : int
        Runs solved by ``i*``, and all runs.
    confidence : float
        Two-sided confidence level.
    p_lower, p_upper : float
        Wilson score interval for ``P(M, i*)``.
    effort_lower : int
        ``I(M, i*, z)`` evaluated at ``p_upper``.
    effort_upper : int or float
        ``I(M, i*, z)`` evaluated at ``p_lower`` (``math.inf`` if
        ``p_lower = 0``, which cannot happen when ``successes >= 1``).
    method : str
        Always ``"wilson"``.
    """

    generation: int
    successes: int
    runs: int
    confidence: float
    p_lower: float
    p_upper: float
    effort_lower: int | float
    effort_upper: int | float
    method: str = "wilson"

    def to_json(self) -> dict:
        """Plain, JSON-serialisable dict (``None`` for infinite values)."""
        return {
            "method": self.method,
            "generation": self.generation,
            "successes": self.successes,
            "runs": self.runs,
            "confidence": self.confidence,
            "p_lower": self.p_lower,
            "p_upper": self.p_upper,
            "effort_lower": _json(self.effort_lower),
            "effort_upper": _json(self.effort_upper),
        }


def wilson_effort_interval(
    first_solved: Sequence[int | None],
    population: int,
    generations: int,
    *,
    convention: Convention = "paper",
    z: float = PAPER_Z,
    confidence: float = 0.95,
) -> WilsonInterval | None:
    """Confidence interval for the effort (Walker, Edwards and Messom, 2007).

    Finds the minimising generation ``i*`` under ``convention``, takes the
    Wilson score interval ``[p_lo, p_hi]`` for ``P(M, i*)`` and maps it
    through ``R`` and ``I`` at that fixed ``i*``: the effort interval is
    ``[I(p_hi), I(p_lo)]`` (ends swapped, since a higher ``P`` means a
    lower effort).  The uncertainty in ``i*`` itself is not included.

    Parameters
    ----------
    first_solved : sequence of int or None
        First-solved generation of each run (``0..G``) or ``None``.
    population : int
        ``M``.
    generations : int
        ``G``, the last generation index.
    convention : {"paper", "koza"}, default "paper"
        Which ``I(M, i, z)`` to minimise; see the module docstring.
    z : float, default 0.99
        Confidence factor for ``R``.
    confidence : float, default 0.95
        Confidence level of the interval.

    Returns
    -------
    WilsonInterval or None
        ``None`` if the effort is undefined (no run solved, or ``G = 0``
        under the paper's convention).

    Raises
    ------
    ValueError
        For any invalid input (see :func:`effort_report`).
    """
    population, generations, z, confidence, convention = _checked(population, generations, z, confidence, convention)
    solved = _first_solved_array(first_solved, generations)
    p = _p_curve(solved, generations)
    _, star = minimum_effort(_individuals(_runs_required_array(p, z)[np.newaxis, :], population, convention)[0])
    if star is None:
        return None
    return _wilson_at(solved, star, population, z, confidence, convention)


def _wilson_at(
    solved: np.ndarray, star: int, population: int, z: float, confidence: float, convention: Convention
) -> WilsonInterval:
    runs = int(solved.size)
    successes = int(np.count_nonzero(solved <= star))
    p_lo, p_hi = wilson_interval(successes, runs, confidence)
    processed = star if convention == "paper" else star + 1
    r_at = _runs_required_array(np.array([p_hi, p_lo]), z)
    lower, upper = (_count(float(r) * population * processed) for r in r_at)
    return WilsonInterval(
        generation=star,
        successes=successes,
        runs=runs,
        confidence=confidence,
        p_lower=p_lo,
        p_upper=p_hi,
        effort_lower=lower,
        effort_upper=upper,
    )


# ------------------------------------------------------------------ bootstrap


@dataclass(frozen=True)
class BootstrapInterval:
    """Percentile bootstrap interval for the effort, resampling runs.

    Attributes
    ----------
    convention : str
        ``"paper"`` or ``"koza"``.
    effort : int or float
        The effort of the original runs (``math.inf`` if undefined).
    lower, upper : int or float
        Percentile interval of the resampled efforts; ``math.inf`` where the
        percentile falls among resamples in which no run succeeded.
    confidence : float
        Two-sided confidence level.
    resamples : int
        Number of bootstrap resamples.
    seed : int or None
        The integer seed used, or ``None`` if a ``Generator`` was passed.
    undefined_fraction : float
        Fraction of resamples whose effort was undefined (infinite).
    method : str
        Always ``"bootstrap-percentile"``.
    """

    convention: str
    effort: int | float
    lower: int | float
    upper: int | float
    confidence: float
    resamples: int
    seed: int | None
    undefined_fraction: float
    method: str = "bootstrap-percentile"

    def to_json(self) -> dict:
        """Plain, JSON-serialisable dict (``None`` for infinite values)."""
        return {
            "method": self.method,
            "convention": self.convention,
            "effort": _json(self.effort),
            "lower": _json(self.lower),
            "upper": _json(self.upper),
            "confidence": self.confidence,
            "resamples": self.resamples,
            "seed": self.seed,
            "undefined_fraction": self.undefined_fraction,
        }


def bootstrap_effort_interval(
    first_solved: Sequence[int | None],
    population: int,
    generations: int,
    *,
    seed: int | np.random.Generator,
    convention: Convention = "paper",
    z: float = PAPER_Z,
    confidence: float = 0.95,
    resamples: int = 10_000,
) -> BootstrapInterval:
    """Percentile bootstrap interval for the effort ``E``.

    Draws ``resamples`` sets of ``N`` runs with replacement from the ``N``
    observed runs, recomputes ``P``, ``R``, ``I`` and ``E`` for each (so the
    minimising generation may change between resamples) and returns the
    ``(1 - confidence)/2`` and ``(1 + confidence)/2`` empirical quantiles
    (numpy's ``"inverted_cdf"`` method, no interpolation, so resamples with
    an infinite effort are handled exactly).

    Parameters
    ----------
    first_solved : sequence of int or None
        First-solved generation of each run (``0..G``) or ``None``.
    population : int
        ``M``.
    generations : int
        ``G``, the last generation index.
    seed : int or numpy.random.Generator
        Seed for ``numpy.random.default_rng``; the same int seed gives the
        same interval.  A ``Generator`` is used as is (and advanced).
    convention : {"paper", "koza"}, default "paper"
        Which ``I(M, i, z)`` to minimise.
    z : float, default 0.99
        Confidence factor for ``R``.
    confidence : float, default 0.95
        Confidence level of the interval.
    resamples : int, default 10000
        Number of bootstrap resamples, ``>= 1``.

    Returns
    -------
    BootstrapInterval

    Raises
    ------
    ValueError
        For any invalid input, ``resamples < 1`` or a seed that is neither
        a non-negative int nor a ``Generator``.
    """
    population, generations, z, confidence, convention = _checked(population, generations, z, confidence, convention)
    if not _is_int(resamples) or resamples < 1:
        raise ValueError(f"resamples must be an integer >= 1, got {resamples!r}")
    if isinstance(seed, np.random.Generator):
        rng, seed_used = seed, None
    elif _is_int(seed) and seed >= 0:
        rng, seed_used = np.random.default_rng(int(seed)), int(seed)
    else:
        raise ValueError(f"seed must be a non-negative int or a numpy.random.Generator, got {seed!r}")
    solved = _first_solved_array(first_solved, generations)
    efforts, _ = _bootstrap_efforts(solved, population, generations, rng, resamples, convention, z)

    original = _p_curve(solved, generations)[np.newaxis, :]
    point = _individuals(_runs_required_array(original, z), population, convention).min()
    alpha = 1.0 - confidence
    lower, upper = np.quantile(efforts, [alpha / 2, 1 - alpha / 2], method="inverted_cdf")
    return BootstrapInterval(
        convention=convention,
        effort=_count(float(point)),
        lower=_count(float(lower)),
        upper=_count(float(upper)),
        confidence=confidence,
        resamples=int(resamples),
        seed=seed_used,
        undefined_fraction=float(np.mean(~np.isfinite(efforts))),
    )


# --------------------------------------------------------------------- report


@dataclass(frozen=True)
class Effort:
    """The effort under one convention.

    Attributes
    ----------
    convention : str
        ``"paper"`` (``I = R*M*i``) or ``"koza"`` (``I = R*M*(i+1)``).
    effort : int or float
        ``E = min_i I(M, i, z)``; ``math.inf`` if undefined.
    generation : int or None
        The earliest minimising generation ``i*``; ``None`` if undefined.
    p_success : float or None
        ``P(M, i*)``; ``None`` if undefined.
    r : int or None
        ``R(z)`` at ``i*``; ``None`` if undefined.
    wilson : WilsonInterval or None
        Walker-Edwards-Messom interval; ``None`` if undefined.
    """

    convention: str
    effort: int | float
    generation: int | None
    p_success: float | None
    r: int | None
    wilson: WilsonInterval | None

    def to_json(self) -> dict:
        """Plain, JSON-serialisable dict (``None`` for infinite values)."""
        return {
            "convention": self.convention,
            "effort": _json(self.effort),
            "generation": self.generation,
            "p_success": self.p_success,
            "r": self.r,
            "wilson": None if self.wilson is None else self.wilson.to_json(),
        }


@dataclass(frozen=True)
class EffortReport:
    """Koza's performance statistics for one set of runs.

    Per-generation tuples have ``generations + 1`` entries, index ``i``
    being generation ``i`` (initial population = generation 0).

    Attributes
    ----------
    first_solved : tuple of (int or None)
        The runs' first-solved generations, as given.
    runs : int
        ``N``, the number of runs.
    solved : int
        Runs that ever found a solution.
    population : int
        ``M``.
    generations : int
        ``G``, the last generation index.
    z : float
        Confidence factor for ``R``.
    confidence : float
        Confidence level of the intervals.
    p_success : tuple of float
        ``P(M, i)``.
    r : tuple of (int or float)
        ``R(z)`` per generation, ``math.inf`` where ``P = 0``.
    i_paper : tuple of (int or float)
        ``R*M*i``; ``math.inf`` where ``P = 0`` and at ``i = 0``.
    i_koza : tuple of (int or float)
        ``R*M*(i+1)``; ``math.inf`` where ``P = 0``.
    effort_paper, effort_koza : Effort
        The effort under each convention.
    """

    first_solved: tuple[int | None, ...]
    runs: int
    solved: int
    population: int
    generations: int
    z: float
    confidence: float
    p_success: tuple[float, ...]
    r: tuple[int | float, ...]
    i_paper: tuple[int | float, ...]
    i_koza: tuple[int | float, ...]
    effort_paper: Effort
    effort_koza: Effort

    def to_json(self) -> dict:
        """Plain, JSON-serialisable dict (``None`` for infinite values)."""
        return {
            "generation_numbering": "initial population is generation 0",
            "first_solved": list(self.first_solved),
            "runs": self.runs,
            "solved": self.solved,
            "population": self.population,
            "generations": self.generations,
            "z": self.z,
            "confidence": self.confidence,
            "generation": list(range(self.generations + 1)),
            "p_success": list(self.p_success),
            "r": [_json(v) for v in self.r],
            "i_paper": [_json(v) for v in self.i_paper],
            "i_koza": [_json(v) for v in self.i_koza],
            "effort": {
                "paper": self.effort_paper.to_json(),
                "koza": self.effort_koza.to_json(),
            },
        }


def effort_report(
    first_solved: list[int | None],
    population: int,
    generations: int,
    z: float = PAPER_Z,
    confidence: float = 0.95,
) -> EffortReport:
    """All of Koza's performance statistics for ``N`` runs, both conventions.

    Parameters
    ----------
    first_solved : list of int or None
        For each of ``N >= 1`` runs, the generation (``0..G``, initial
        population = 0) at which it first found a solution, or ``None``.
    population : int
        ``M``, the population size (the paper: 400).
    generations : int
        ``G``, the last generation index (the paper: 10).
    z : float, default 0.99
        Confidence factor for ``R``, in ``(0, 1)``.
    confidence : float, default 0.95
        Confidence level of the Wilson intervals, in ``(0, 1)``.

    Returns
    -------
    EffortReport

    Raises
    ------
    ValueError
        If ``first_solved`` is empty or has an entry that is not ``None``
        nor an int in ``0..G``; if ``population < 1``, ``generations < 0``,
        or ``z`` or ``confidence`` is not in ``(0, 1)``.

    Examples
    --------
    >>> rep = effort_report([5] * 10 + [None] * 10, population=400, generations=10)
    >>> rep.p_success[5], rep.r[5], rep.i_paper[5], rep.i_koza[5]
    (0.5, 7, 14000, 16800)
    >>> rep.effort_paper.effort, rep.effort_koza.effort
    (14000, 16800)
    """
    population, generations, z, confidence, _ = _checked(population, generations, z, confidence, "koza")
    solved = _first_solved_array(first_solved, generations)
    runs = int(solved.size)
    p = _p_curve(solved, generations)
    r = _runs_required_array(p, z)

    efforts = {}
    curves = {}
    for convention in CONVENTIONS:
        curve = _individuals(r[np.newaxis, :], population, convention)[0]
        curves[convention] = tuple(_count(float(v)) for v in curve)
        effort, star = minimum_effort(curve)
        efforts[convention] = Effort(
            convention=convention,
            effort=effort,
            generation=star,
            p_success=None if star is None else float(p[star]),
            r=None if star is None else int(r[star]),
            wilson=None if star is None else _wilson_at(solved, star, population, z, confidence, convention),
        )
    return EffortReport(
        first_solved=tuple(None if g > generations else int(g) for g in solved.tolist()),
        runs=runs,
        solved=int(np.count_nonzero(solved <= generations)),
        population=population,
        generations=generations,
        z=z,
        confidence=confidence,
        p_success=tuple(float(v) for v in p),
        r=tuple(_count(float(v)) for v in r),
        i_paper=curves["paper"],
        i_koza=curves["koza"],
        effort_paper=efforts["paper"],
        effort_koza=efforts["koza"],
    )


# -------------------------------------------------------------------- helpers


def _count(value: float) -> int | float:
    """A whole-number float as ``int``; infinity stays ``math.inf``."""
    return int(value) if math.isfinite(value) else math.inf


def _json(value: int | float | None) -> int | float | None:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return None
    return value


# ------------------------------------------------------------------ verdicts
#
# Every finding of the report reads "holds", "does not hold" or
# "inconclusive", decided by a 95% interval named beside it.

HOLDS, DOES_NOT_HOLD, INCONCLUSIVE = "holds", "does not hold", "inconclusive"


def decide(lower: float, upper: float, threshold: float = 0.0) -> str:
    """The verdict on "the quantity exceeds ``threshold``" from its interval."""
    if lower > threshold:
        return HOLDS
    if upper < threshold:
        return DOES_NOT_HOLD
    return INCONCLUSIVE


def newcombe_interval(successes_a: int, runs_a: int, successes_b: int, runs_b: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """(difference, lower, upper): Newcombe's hybrid score interval (his method
    10, from the two Wilson intervals) for p_a - p_b."""
    if runs_a < 1 or runs_b < 1:
        raise ValueError("both proportions need at least one trial")
    pa, pb = successes_a / runs_a, successes_b / runs_b
    la, ua = wilson_interval(successes_a, runs_a, confidence)
    lb, ub = wilson_interval(successes_b, runs_b, confidence)
    d = pa - pb
    return d, d - math.sqrt((pa - la) ** 2 + (ub - pb) ** 2), d + math.sqrt((ua - pa) ** 2 + (pb - lb) ** 2)


def _bootstrap_efforts(solved: np.ndarray, population: int, generations: int, rng: np.random.Generator, resamples: int, convention: Convention, z: float) -> tuple[np.ndarray, np.ndarray]:
    """(efforts, resampled run indices) of ``resamples`` bootstrap resamples of one set of runs."""
    runs = solved.size
    width = generations + 2
    picks = rng.integers(0, runs, size=(resamples, runs))
    sample = solved[picks]
    offsets = (np.arange(resamples) * width)[:, np.newaxis]
    counts = np.bincount((sample + offsets).ravel(), minlength=resamples * width).reshape(resamples, width)
    p = np.cumsum(counts, axis=1)[:, : generations + 1] / runs
    return _individuals(_runs_required_array(p, z), population, convention).min(axis=1), picks


def effort_ordering(
    first_solved: dict[str, Sequence[int | None]],
    order: Sequence[str],
    population: int,
    generations: int,
    *,
    seed: int = 0,
    resamples: int = 10_000,
    convention: Convention = "koza",
    z: float = PAPER_Z,
    confidence: float = 0.95,
) -> dict:
    """Does E(order[0]) < E(order[1]) < ... hold? A bootstrap over each
    problem's runs (resampled independently): for each neighbouring pair the
    percentile interval of log(E_b / E_a), its verdict ("holds" when the
    interval lies above 0), the ordering's verdict (holds if every pair
    holds, does not hold if any pair's interval lies below 0, else
    inconclusive), and the share of resamples in which the whole ordering
    holds (``p_order``). Infinite efforts compare as larger than any finite."""
    rng = np.random.default_rng(seed)
    efforts = {}
    for name in order:
        solved = _first_solved_array(first_solved[name], generations)
        efforts[name], _ = _bootstrap_efforts(solved, population, generations, rng, resamples, convention, z)
    alpha = 1.0 - confidence
    pairs = []
    holds_all = np.ones(resamples, bool)
    for a, b in zip(order, order[1:]):
        ea, eb = efforts[a], efforts[b]
        holds_all &= ea < eb
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.isinf(ea) & np.isinf(eb), 0.0, np.log(eb) - np.log(ea))
        lower, upper = np.quantile(ratio, [alpha / 2, 1 - alpha / 2], method="inverted_cdf")
        pairs.append({"smaller": a, "larger": b, "log_ratio_ci": [_json(float(lower)), _json(float(upper))], "verdict": decide(float(lower), float(upper))})
    verdicts = [p["verdict"] for p in pairs]
    overall = HOLDS if all(v == HOLDS for v in verdicts) else (DOES_NOT_HOLD if DOES_NOT_HOLD in verdicts else INCONCLUSIVE)
    return {"order": list(order), "p_order": float(holds_all.mean()), "pairs": pairs, "verdict": overall, "test": f"bootstrap over runs, {resamples} resamples, {int(confidence * 100)}% percentile intervals of log effort ratios ({convention} effort)"}


def size_effort_correlation(
    first_solved: dict[str, Sequence[int | None]],
    sizes: dict[str, Sequence[float]],
    population: int,
    generations: int,
    *,
    seed: int = 0,
    resamples: int = 2_000,
    convention: Convention = "koza",
    z: float = PAPER_Z,
    confidence: float = 0.95,
) -> dict:
    """Spearman's rank correlation across problems between the mean size of
    the solved runs' final best 40 (``sizes[name][k]`` is run k's, NaN when
    run k did not solve) and the effort, with a bootstrap interval over runs
    (each problem's runs resampled; a resample with no solved run, or with
    tied efforts, is left out). Verdict "holds" when the interval lies above 0."""
    from scipy.stats import spearmanr

    names = list(first_solved)
    rng = np.random.default_rng(seed)
    per_effort, per_size = [], []
    point_e, point_s = [], []
    for name in names:
        solved = _first_solved_array(first_solved[name], generations)
        size = np.asarray(sizes[name], float)
        e, picks = _bootstrap_efforts(solved, population, generations, rng, resamples, convention, z)
        per_effort.append(e)
        chosen = size[picks]
        with np.errstate(invalid="ignore"):
            per_size.append(np.nanmean(np.where(np.isfinite(chosen), chosen, np.nan), axis=1) if chosen.size else np.full(resamples, np.nan))
        point = effort_report(list(first_solved[name]), population, generations, z)
        point_e.append(float(point.effort_koza.effort if convention == "koza" else point.effort_paper.effort))
        point_s.append(float(np.nanmean(size)) if np.isfinite(size).any() else math.nan)
    E = np.stack(per_effort, axis=1)
    S = np.stack(per_size, axis=1)
    rhos = []
    for k in range(resamples):
        if np.isfinite(S[k]).all() and len(set(E[k])) == len(names) and len(set(S[k])) == len(names):
            rhos.append(spearmanr(S[k], E[k]).statistic)
    point_rho = float(spearmanr(point_s, point_e).statistic) if all(math.isfinite(v) for v in point_s) else math.nan
    if not rhos:
        return {"rho": _json(point_rho), "ci": [None, None], "verdict": INCONCLUSIVE, "test": "Spearman rank correlation, bootstrap over runs (no usable resample)"}
    alpha = 1.0 - confidence
    lower, upper = np.quantile(rhos, [alpha / 2, 1 - alpha / 2], method="inverted_cdf")
    return {
        "rho": _json(point_rho), "ci": [float(lower), float(upper)], "verdict": decide(float(lower), float(upper)),
        "usable_resamples": len(rhos),
        "test": f"Spearman rank correlation across {len(names)} problems, bootstrap over runs ({resamples} resamples, {int(confidence * 100)}% percentile interval)",
    }
