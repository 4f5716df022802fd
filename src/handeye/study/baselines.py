"""GP against the planners a roboticist would use instead on the same worlds.

On the same simulated world the GP evolved in: the lattice's breadth-first
search (the optimum: no program reaches the target in fewer 5-degree moves),
and OMPL's RRT-Connect and PRM in the continuous joint space with the same
collision check. Each solved GP run's best solution is replayed in the
simulator and its moves set against the optimum.

OMPL takes a seed once per process (see :mod:`handeye.planning.sampling`):
the repeated sampling runs here continue one random stream, so their
success rate, path length and time are over ``repeats`` different runs.
"""

from __future__ import annotations

import numpy as np

from handeye.planning.scenes import plan_scene
from handeye.program import parse
from handeye.simulator.execute import Simulator


def _median(values):
    return float(np.median(values)) if len(values) else None


def gp_paths(world, records: list[dict]) -> list[dict]:
    """Moves and fingertip path [px] of each solved run's best solution, replayed in the simulator."""
    simulator = Simulator(world)
    rows = []
    for record in records:
        text = record.get("best_solution")
        if not text:
            continue
        outcome = simulator.run(parse(text), trace=False)
        rows.append({"run": record["run"], "moves": outcome.moves, "path_px": outcome.sum_distance, "reached": outcome.reached,
                     "seconds": record.get("seconds")})
    return rows


def compare(prepared, records: list[dict], *, repeats: int = 10, time_limit: float = 5.0, seed: int = 1) -> dict:
    """The optimum, the sampling planners over ``repeats`` runs, and GP's solutions, on one prepared scene."""
    bfs = plan_scene("bfs", prepared)
    optimum = bfs.path_steps if bfs.found else None
    gp = gp_paths(prepared.world, records)
    moves = [r["moves"] for r in gp if r["reached"]]
    out = {
        "bfs": {"found": bfs.found, "path_steps": optimum, "path_px": bfs.path_px, "seconds": bfs.seconds, "expanded": bfs.expanded, "valid": bfs.valid},
        "gp": {
            "solutions": len(moves),
            "runs": len(records),
            "moves_median": _median(moves),
            "moves_min": min(moves) if moves else None,
            "moves_max": max(moves) if moves else None,
            "over_optimum_median": _median([m / optimum for m in moves]) if optimum else None,
            "optimal": sum(m == optimum for m in moves) if optimum is not None else None,
            "path_px_median": _median([r["path_px"] for r in gp if r["reached"]]),
            "seconds_per_run_median": _median([r["seconds"] for r in records if r.get("seconds") is not None]),
        },
    }
    for method in ("rrtconnect", "prm"):
        plans = [plan_scene(method, prepared, time_limit=time_limit, seed=seed + k) for k in range(repeats)]
        found = [p for p in plans if p.found and p.valid]
        out[method] = {
            "runs": repeats,
            "found": len(found),
            "invalid": sum(1 for p in plans if p.found and not p.valid),
            "path_steps_median": _median([p.path_steps for p in found]),
            "path_px_median": _median([p.path_px for p in found]),
            "seconds_median": _median([p.seconds for p in plans]),
            "time_limit": time_limit,
        }
    return out
