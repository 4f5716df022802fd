"""The values of the TOML files users write (scenes, rig files), checked one way for both: a number is a finite
real number (not a boolean, not a string) no larger than a cap, and the text nests its arrays and inline tables no
deeper than any such file needs. Each file type raises its own error class, built as ``error(source, key,
problem)``, so the message names the file and the key."""

from __future__ import annotations

import math
import numbers
import re
import tomllib
from typing import Any, Callable

Error = Callable[[str, str, str], Exception]

#: How large a number of a scene or a rig file may be: far past any length [mm], angle [deg], time [ms] or area
#: [px] of a bench, and small enough that sums and products of a few of them stay exact to well under a micrometre.
MAX_MAGNITUDE = 1e9

#: How deep a file's arrays and inline tables may nest. The deepest value of a scene or a rig file nests 2 deep
#: (``polygon = [[x, y], ...]``, ``marker_hsv = [[h, s, v], [h, s, v]]``), 4 written as inline tables in an array;
#: Python's TOML reader recurses per level and fails at a few hundred.
MAX_DEPTH = 32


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


# strings (the multi-line ones first: the longer delimiter) and comments, whose brackets do not count; then a bracket
_TOKENS = re.compile(r'"""(?:[^\\]|\\.)*?"""(?:"{1,2}(?!"))?|\'\'\'.*?\'\'\'(?:\'{1,2}(?!\'))?|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|([\[\]{}])', re.S)


def nesting(text: str) -> tuple[int, int]:
    """(how deep, at which line) the arrays and inline tables of TOML ``text`` nest deepest: its brackets and
    braces counted outside strings and comments (a table header ``[a]`` or ``[[a]]`` counts too, and closes at
    once). One pass over the text; a text with no more opening brackets than :data:`MAX_DEPTH` is not scanned."""
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return 0, 0
    depth = deepest = where = 0
    for token in _TOKENS.finditer(text):
        bracket = token.group(1)
        if bracket:
            depth += 1 if bracket in "[{" else -1
            if depth > deepest:
                deepest, where = depth, token.start()
    return deepest, text.count("\n", 0, where) + 1


def toml_data(error: Error, source: str, text: str, what: str = "a file") -> dict:
    """The TOML ``text`` read; ``error`` naming the file when it is not TOML (zero bytes named as UTF-16 or binary),
    or nests deeper than :data:`MAX_DEPTH` (refused before it is read: Python's reader would recurse until it fails)."""
    if "\x00" in text:  # no TOML holds one; UTF-16 without a byte-order mark decodes as UTF-8 with one every other character
        head = text[:200]
        utf16 = len(head) >= 4 and max(head[0::2].count("\x00"), head[1::2].count("\x00")) > len(head) // 4
        raise error(source, "", "cannot be read: not UTF-8 TOML text: " + ("it looks like UTF-16 (every other byte zero); save it as UTF-8" if utf16 else "it holds zero bytes (a binary file?)"))
    deepest, line = nesting(text)
    if deepest > MAX_DEPTH:
        raise error(source, "", f"line {line}: arrays and inline tables nest {deepest} deep; {what} may nest them at most {MAX_DEPTH} deep")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(source, "", f"is not valid TOML: {exc}") from None
    except RecursionError:  # not reached past the check above; kept so that no file can give a traceback
        raise error(source, "", f"nests its arrays and inline tables too deep to read; {what} may nest them at most {MAX_DEPTH} deep") from None
