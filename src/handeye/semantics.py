"""The readings of the paper's ambiguous sentences, as one typed value.

Where the paper can be read more than one way and the reading changes a
result, :class:`Semantics` holds the choice. It is passed to the simulator
(:class:`handeye.simulator.execute.Simulator`), which hands it to the GP
(:func:`handeye.gp.evolve.evolve`) and to random search; it is stored with
every experiment in the results database and shown in the report. The
defaults are argued from the paper's words in docs/semantics.md ("Readings");
:data:`PREVIOUS` (the variant ``v0.1``) holds the readings of release 0.1,
so that its figures can be reproduced and set beside the defaults' (``handeye ablate``).

- ``termination``: when the termination criteria ("Successful: the arm has
  reached the target", "the value of PAIN-variable is over 500 units") are
  tested. ``"evaluation"``: after each evaluation of the program tree, the
  paper's unit of "iteratively execute each program until one of the
  termination criteria has been qualified"; a fingertip that passes through
  the target in the middle of an evaluation and leaves it does not count.
  ``"move"``: after every motion command, the run stopping in the middle of
  an evaluation.
- ``solution``: what counts as a solution. ``"strict"``: the run reached the
  target and no step of it was refused by contact ("the robot program that can
  control the arm to reach the target while avoiding obstacles").
  ``"lenient"``: the run reached the target, whatever it touched on the way.
- ``conditions``: how ``if-and`` / ``if-or`` evaluate their first two
  arguments. ``"eager"``: both, always, left to right ("executes its third
  argument if its first argument and its second argument are true").
  ``"short-circuit"``: the second only when the first does not decide (Lisp's
  ``and`` / ``or``). The arguments can be motion terminals, so this changes
  which moves happen.
- ``initial_sizes``: the initial population's programs have
  ``initial_sizes[0]`` to ``initial_sizes[1]`` symbols ("Each individual has
  at least 40 symbols"; the paper gives no upper bound).
- ``size_pressure``: ``"none"`` (the paper names none) or ``"lexicographic"``
  (selection breaks ties of cost by the smaller program; Luke and Panait's
  lexicographic parsimony pressure).
- ``fitness``: ``"text"`` or ``"printed"``, the fitness formula
  (:mod:`handeye.gp.fitness`).
- ``dead_band`` [px]: ``inc?`` / ``dec?`` ("checks whether the distance ... is
  increasing") hold only when the fingertip's distance to the target grew /
  shrank by more than this with the last motion; 0 reads any change.
- ``reach_margin`` [px]: "reached the target" is the fingertip seen this far
  inside the target's imaged rim, in the simulator and on the robot alike;
  0 is the rim itself.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, fields, replace

TERMINATIONS = ("evaluation", "move")
SOLUTIONS = ("strict", "lenient")
CONDITIONS = ("eager", "short-circuit")
MAX_REACH_MARGIN = 10.0  # [px] the built-in targets are 8 to 9 px in radius
MAX_DEAD_BAND = 10.0  # [px] inc? / dec?'s dead band: a step moves the fingertip by a few pixels
SMALLEST_PROGRAM = 4  # symbols in the smallest grown program, (if-not a b c)
SIZE_PRESSURES = ("none", "lexicographic")
FITNESSES = ("text", "printed")

_PIXELS = {"dead_band": MAX_DEAD_BAND, "reach_margin": MAX_REACH_MARGIN}  # the readings in pixels, and the most each may be
_CHOICES = {"termination": TERMINATIONS, "solution": SOLUTIONS, "conditions": CONDITIONS, "size_pressure": SIZE_PRESSURES, "fitness": FITNESSES}


class SemanticsError(ValueError):
    """A reading that does not exist, or sizes that cannot be."""


@dataclass(frozen=True)
class Semantics:
    termination: str = "evaluation"
    solution: str = "strict"
    conditions: str = "eager"
    initial_sizes: tuple[int, int] = (40, 100)
    size_pressure: str = "none"
    fitness: str = "text"
    dead_band: float = 0.0  # [px]
    reach_margin: float = 0.0  # [px]

    def __post_init__(self):
        for name, choices in _CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                raise SemanticsError(f"semantics: {name} must be one of {', '.join(choices)}, got {value!r}")
        sizes = self.initial_sizes
        if not (isinstance(sizes, (tuple, list)) and len(sizes) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in sizes)):
            raise SemanticsError(f"semantics: initial_sizes must be two whole numbers (least, most), got {sizes!r}")
        if not 1 <= sizes[0] <= sizes[1]:
            raise SemanticsError(f"semantics: initial_sizes must satisfy 1 <= least <= most, got {tuple(sizes)}")
        if sizes[1] < SMALLEST_PROGRAM:
            raise SemanticsError(f"semantics: initial_sizes' most must be at least {SMALLEST_PROGRAM} (a grown program's root is a function: the smallest is an if-not and three terminals), got {tuple(sizes)}")
        object.__setattr__(self, "initial_sizes", (int(sizes[0]), int(sizes[1])))
        for name, most in _PIXELS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= most:
                raise SemanticsError(f"semantics: {name} must be a number of pixels from 0 to {most:g}, got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def strict(self) -> bool:
        return self.solution == "strict"

    @property
    def every_move(self) -> bool:
        return self.termination == "move"

    @property
    def eager(self) -> bool:
        return self.conditions == "eager"

    def to_json(self) -> dict:
        data = asdict(self)
        data["initial_sizes"] = list(self.initial_sizes)
        for name in _PIXELS:
            if data[name] == 0.0:  # the reading every stored experiment before it had: their identities stay
                del data[name]
        return data

    @classmethod
    def from_json(cls, data: dict) -> "Semantics":
        if not isinstance(data, dict):
            raise SemanticsError(f"semantics: expected a table of readings, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SemanticsError(f"semantics: unknown reading {unknown[0]!r} (known: {', '.join(sorted(known))})")
        values = dict(data)
        if "initial_sizes" in values and isinstance(values["initial_sizes"], list):
            values["initial_sizes"] = tuple(values["initial_sizes"])
        return cls(**values)

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.to_json(), sort_keys=True).encode()).hexdigest()[:12]

    def label(self) -> str:
        """A short human name: the readings that differ from the default, or 'default'."""
        return name_of(self)


DEFAULT = Semantics()

#: The readings of release 0.1: the target and PAIN tested
#: after every motion command, contact allowed on the way, short-circuit
#: conditions.
PREVIOUS = Semantics(termination="move", solution="lenient", conditions="short-circuit")

#: Each reading flipped one at a time from the default, for the ablation.
FLIPS: dict[str, Semantics] = {
    "termination=move": replace(DEFAULT, termination="move"),
    "solution=lenient": replace(DEFAULT, solution="lenient"),
    "conditions=short-circuit": replace(DEFAULT, conditions="short-circuit"),
    "initial_sizes=40-60": replace(DEFAULT, initial_sizes=(40, 60)),
    "size_pressure=lexicographic": replace(DEFAULT, size_pressure="lexicographic"),
    "fitness=printed": replace(DEFAULT, fitness="printed"),
}

#: The ablation's variants, by name, in the order they are reported.
VARIANTS: dict[str, Semantics] = {"default": DEFAULT, **FLIPS, "v0.1": PREVIOUS}


def name_of(semantics: Semantics) -> str:
    for name, value in VARIANTS.items():
        if value == semantics:
            return name
    differ = [f"{f.name}={getattr(semantics, f.name)}" for f in fields(Semantics) if getattr(semantics, f.name) != getattr(DEFAULT, f.name)]
    return ",".join(differ) or "default"


def variant(name: str) -> Semantics:
    """A named variant (``handeye ablate --variant``), refused by name if unknown."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise SemanticsError(f"unknown semantics variant {name!r} (known: {', '.join(VARIANTS)})") from None


def parse_semantics(text: str) -> Semantics:
    """A variant's name (``default``, ``v0.1``, ``termination=move``, ...) or
    readings joined by commas over the default
    (``termination=move,conditions=short-circuit,initial_sizes=40-60``)."""
    text = text.strip()
    if text in VARIANTS:
        return VARIANTS[text]
    values: dict = {}
    known = {f.name for f in fields(Semantics)}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, sep, value = part.partition("=")
        key = key.strip().replace("-", "_")
        if not sep:
            raise SemanticsError(f"semantics: {part!r} is neither a variant ({', '.join(VARIANTS)}) nor a reading KEY=VALUE")
        if key not in known:
            raise SemanticsError(f"semantics: unknown reading {key!r} (known: {', '.join(sorted(known))})")
        if key in values:
            raise SemanticsError(f"semantics: the reading {key!r} is given twice (in {text!r}): which one was meant?")
        if key == "initial_sizes":
            least, dash, most = value.partition("-")
            if not dash or not least.strip().isdigit() or not most.strip().isdigit():
                raise SemanticsError(f"semantics: initial_sizes must read LEAST-MOST (e.g. 40-100), got {value!r}")
            values[key] = (int(least), int(most))
        elif key in _PIXELS:
            try:
                number = float(value)
            except ValueError:
                raise SemanticsError(f"semantics: {key} must be a number of pixels, got {value.strip()!r}") from None
            if not math.isfinite(number):
                raise SemanticsError(f"semantics: {key} must be a finite number of pixels, got {value.strip()!r}")
            values[key] = number
        else:
            values[key] = value.strip()
    return replace(DEFAULT, **values)
