"""The values of the TOML files users write (scenes, rig files), checked one way for both: a number is a finite
real number (not a boolean, not a string) no larger than a cap. Each file type raises its own error class, built
as ``error(source, key, problem)``, so the message names the file and the key."""

from __future__ import annotations

import math
import numbers
from typing import Any, Callable

Error = Callable[[str, str, str], Exception]

#: How large a number of a scene or a rig file may be: far past any length [mm], angle [deg], time [ms] or area
#: [px] of a bench, and small enough that sums and products of a few of them stay exact to well under a micrometre.
MAX_MAGNITUDE = 1e9

def number(error: Error, source: str, key: str, value: Any, what: str = "this file's numbers", cap: float = MAX_MAGNITUDE) -> float:
    """``value`` as a float if it is a finite real number of at most ``cap`` in size; else ``error`` naming ``key``
    (``what`` names whose numbers are capped: "a scene's numbers are at most 1e+09 in size")."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(source, key, f"must be a number, got {type(value).__name__} {value!r}")
    if isinstance(value, numbers.Integral):  # exact, however large: compared before it is made a float, which could overflow
        if abs(value) > cap:
            raise error(source, key, f"{value!r} is too large: {what} are at most {cap:g} in size")
        return float(value)
    as_float = float(value)
    if not math.isfinite(as_float):
        raise error(source, key, f"must be finite, got {value!r}")
    if abs(as_float) > cap:
        raise error(source, key, f"{value!r} is too large: {what} are at most {cap:g} in size")
    return as_float
