"""The solutions stored in a results database, for the differential and the gap."""

from __future__ import annotations

from handeye.semantics import Semantics
from handeye.study.differential.harness import HarnessError, scene_harness
from handeye.study.differential.analysis import differential


# -- a reproduce database's solutions ------------------------------------------------------------
def database_solutions(path) -> list[dict]:
    """Every solution stored in a results database (``results.sqlite`` of ``handeye reproduce``): each
    run's first and best solution (the same program once), with its experiment's name, scene,
    kinematics and semantics. A missing or foreign file is refused (:class:`HarnessError`) by name."""
    from pathlib import Path

    from handeye.study.database import DatabaseError, Results

    path = Path(path)
    if not path.is_file():
        raise HarnessError(f"{path}: no results database there")
    try:
        results = Results(path)
    except DatabaseError as exc:
        raise HarnessError(str(exc)) from None
    try:
        out = []
        for experiment in results.experiments():
            semantics = Semantics.from_json(experiment["semantics"])
            for run in results.runs(experiment["id"], generations=False):
                texts = [t for t in (run["first_solution"], run["best_solution"]) if t]
                for which, text in zip(("first", "best"), texts):
                    if which == "best" and text == texts[0]:
                        continue
                    out.append({"experiment": experiment["name"], "scene": experiment["scene"], "kinematics": experiment["kinematics"], "semantics": semantics,
                                "run": run["run"], "which": which, "program": text})
        return out
    finally:
        results.close()


def differential_database(path, table, scenes=None) -> dict:
    """:func:`differential` on every solution of a results database, each scene's harness built on
    ``table`` (a :class:`LookupTable` or its path), each program under its experiment's semantics:
    per scene and semantics the counts, and every divergence (with its experiment and run)."""
    solutions = database_solutions(path)
    by_scene: dict[str, list] = {}
    for solution in solutions:
        if scenes is None or solution["scene"] in scenes:
            by_scene.setdefault(solution["scene"], []).append(solution)
    out = {"database": str(path), "solutions": 0, "equal": 0, "scenes": {}, "divergences": []}
    for scene, items in sorted(by_scene.items()):
        harness = scene_harness(scene, table)
        groups: dict[Semantics, list] = {}
        for item in items:
            groups.setdefault(item["semantics"], []).append(item)
        row = out["scenes"][scene] = {"solutions": len(items), "equal": 0, "world": harness.summary()}
        for semantics, group in groups.items():
            result = differential(harness, [g["program"] for g in group], semantics)
            row["equal"] += result["equal"]
            for d in result["divergences"]:
                item = group[d["index"]]
                out["divergences"].append({"scene": scene, "experiment": item["experiment"], "run": item["run"], "which": item["which"], **d})
        out["solutions"] += row["solutions"]
        out["equal"] += row["equal"]
    return out


# -- a command line for the measurements (the lead wires it into handeye's CLI) ----------------------
