"""The online study's rows summarised for the report: moves to acceptance, the shares ground truth
confirms (95% Wilson intervals), and hours at the paper's pace."""

from __future__ import annotations

import numpy as np

from handeye.grading.statistics import wilson_interval


SECONDS_PER_MOVE = 1.0  # the paper's pace: "one second a move" (331,778 moves, 92 hours; docs/rig.md, "Calibrate")


def hours(moves: int | float | None) -> float | None:
    """Robot moves as hours at the paper's pace (:data:`SECONDS_PER_MOVE`)."""
    return None if moves is None else moves * SECONDS_PER_MOVE / 3600


def _share(flags: list[bool]) -> dict:
    n, k = len(flags), sum(bool(f) for f in flags)
    return {"confirmed": k, "of": n, "rate": k / n if n else None, "wilson": list(wilson_interval(k, n)) if n else [None, None]}


def summary(rows: list[dict]) -> dict:
    """The study's rows (seeds, one problem or several) in one: how many accepted, the moves (median and range)
    to the first seen reach and to acceptance, the shares ground truth confirms (95% Wilson intervals over the
    rows), and the headline in hours at the paper's pace."""
    accepted = [r["accepted_moves"] for r in rows if r["accepted_moves"] is not None]
    first = [r["first_seen_moves"] for r in rows if r["first_seen_moves"] is not None]
    median = lambda v: float(np.median(v)) if v else None
    sweeps = sorted({r["sweep_moves"] for r in rows})
    return {
        "rows": len(rows),
        "accepted": len(accepted),
        "first_seen": len(first),
        "first_seen_moves_median": median(first),
        "first_seen_moves_min": min(first) if first else None,
        "first_seen_moves_max": max(first) if first else None,
        "accepted_moves_median": median(accepted),
        "accepted_moves_min": min(accepted) if accepted else None,
        "accepted_moves_max": max(accepted) if accepted else None,
        "first_seen_confirmed": _share([r["first_seen_confirmed"] for r in rows if r["first_seen_confirmed"] is not None]),
        "accepted_confirmed": _share([r["accepted_confirmed"] for r in rows if r["accepted_confirmed"] is not None]),
        "accepted_hours_median": hours(median(accepted)),
        "sweep_moves": sweeps[0] if len(sweeps) == 1 else None,
        "sweep_hours": hours(sweeps[0]) if len(sweeps) == 1 else None,
        "seconds_median": median([r["seconds"] for r in rows]),
    }
