"""The result of one planning run, the same for every method."""

from __future__ import annotations

from dataclasses import dataclass, field

METHODS = ("bfs", "rrtconnect", "prm")


@dataclass(frozen=True)
class Plan:
    """A planner's answer on one scene.

    ``path`` is a list of poses (shoulder, elbow, wrist) [deg], start first,
    goal last, empty when nothing was found. ``path_steps``: the number of
    5-degree moves for the lattice search (an int); for a continuous path the
    total joint travel (L1, degrees) divided by the lattice step (a float), so
    the two compare. ``path_px``: the fingertip's path length in image pixels
    (the lattice: the sum of the simulator's fingertip jumps, as its
    ``sum_distance``; a continuous path: along the interpolated fingertip).
    ``valid``: the path was checked independently of the search (the lattice:
    the simulator's move rules replayed step by step; a continuous path: the
    dense re-check); None when there is no path. ``seconds``: the search
    itself, not the scene's preparation.
    """

    method: str
    found: bool
    path: tuple[tuple[float, float, float], ...]
    path_steps: int | float | None
    seconds: float
    path_px: float | None = None
    valid: bool | None = None
    expanded: int | None = None  # the lattice: poses reached by the search; sampling: roadmap or tree vertices
    detail: dict = field(default_factory=dict)  # method-specific facts (status, goal states, seed, time limit, ...)

    def to_json(self) -> dict:
        steps = self.path_steps
        if isinstance(steps, float):
            steps = round(steps, 3)
        data = {
            "method": self.method,
            "found": bool(self.found),
            "path_steps": steps,
            "path": [[round(float(a), 3) for a in pose] for pose in self.path],
            "seconds": round(float(self.seconds), 4),
            "path_px": None if self.path_px is None else round(float(self.path_px), 2),
            "valid": self.valid,
            "expanded": self.expanded,
        }
        data.update(self.detail)
        return data
