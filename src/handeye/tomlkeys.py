"""Checks shared by the files users write (scenes, rig files): a TOML table
with only known keys, a key that must be there. Each file type raises its own
error class, built as ``error(source, key, problem)``, so the message names
the file and the key."""

from __future__ import annotations

from typing import Any, Callable


def checked_table(error: Callable[[str, str, str], Exception], source: str, key: str, value: Any, allowed: set[str]) -> dict:
    """``value`` if it is a table whose keys are all ``allowed``; else ``error`` naming the first unknown key."""
    if not isinstance(value, dict):
        raise error(source, key, f"must be a table, got {type(value).__name__}")
    unknown = sorted(set(value) - allowed)
    if unknown:
        prefix = f"{key}." if key else ""
        raise error(source, prefix + unknown[0], f"unknown key (allowed: {', '.join(sorted(allowed))})")
    return value


def required(error: Callable[[str, str, str], Exception], source: str, table: dict, key: str, full: str):
    """``table[key]``, or ``error`` saying that ``full`` is missing."""
    if key not in table:
        raise error(source, full, "is missing")
    return table[key]
