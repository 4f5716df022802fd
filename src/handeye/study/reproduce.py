"""``handeye reproduce``: the paper end to end.

1. the look-up table (cached); 2. GP runs of the three problems (20, 20, 40,
times ``runs_scale``) in the simulator on the table, and on the fitted model;
3. Koza's statistics; 4. the best programs run on the lab's robot; 5. the
report. Runs go to the results database as they finish, so an interrupted
reproduce started again on the same folder goes on where it stopped.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from handeye import __version__
from handeye.gp.evolve import GPConfig
from handeye.lab.camera import Camera
from handeye.lab.scene import load_scene
from handeye.program import parse
from handeye.simulator.execute import Simulator
from handeye.simulator.perturb import Perturbation
from handeye.study import report
from handeye.study.database import Results
from handeye.study.baselines import compare as compare_planners
from handeye.study.experiment import run_experiment, summarise
from handeye.study.online import online_study
from handeye.study.robust import trial_programs
from handeye.study.figures import distortion_figure
from handeye.study.rig import Rig, table_for
from handeye.study.transfer import PAPER_COUNTS, select_programs, transfer
from handeye.study.viewer import problem_data
from handeye.study.worlds import prepare

PAPER_RUNS = {"problem1": 20, "problem2": 20, "problem3": 40}
NO_GROUND_TRUTH = ("A real rig has no ground truth: Table 2's successes are runs in which the robot's own vision saw the fingertip on the target "
                   "(the lab's are graded by where the fingertip really ended), and the studies beyond the paper, which grade by ground truth, were skipped.")


@dataclass(frozen=True)
class Beyond:
    """The settings of the studies past the paper."""

    perturbation: Perturbation = Perturbation()
    trials: int = 50  # perturbed starts per program on the robot
    programs: int = 5  # programs per problem and style taken to the robot
    online_seeds: int = 3
    online_cycles: int = 20
    plan_repeats: int = 10  # runs of each sampling planner
    plan_time_limit: float = 5.0  # [s]

    def __post_init__(self):
        for name in ("trials", "programs", "online_seeds", "online_cycles", "plan_repeats"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.plan_time_limit <= 0:
            raise ValueError(f"plan_time_limit must be positive, got {self.plan_time_limit}")
OWN_FILES = {"results.sqlite", "results.sqlite-wal", "results.sqlite-shm", "results.json", "report.html", "fig5.png", "fig6.png", "fig7.png", "fig8.png"}


class ReproduceError(ValueError):
    pass


def check_folder(out_dir: Path) -> None:
    """The output folder must be new, empty, or one of ours."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ReproduceError(f"{out_dir}: is a file, not a folder")
    if out_dir.is_dir():
        foreign = sorted(p.name for p in out_dir.iterdir() if p.name not in OWN_FILES and not p.name.startswith(".handeye"))
        if foreign:
            raise ReproduceError(f"{out_dir}: holds files that are not a handeye report ({', '.join(foreign[:3])}{', ...' if len(foreign) > 3 else ''}); choose a new or empty folder")


def _typical(records: list[dict]) -> dict:
    solved = [r for r in records if r["solved_generation"] is not None]
    if not solved:
        return records[0]
    later = [r for r in solved if r["solved_generation"] > 0] or solved
    later.sort(key=lambda r: (r["solved_generation"], r["run"]))
    return later[len(later) // 2]


def reproduce(
    out_dir: Path,
    *,
    seed: int = 0,
    runs_scale: float = 1.0,
    workers: int = 2,
    dask: str | None = None,
    problems=("problem1", "problem2", "problem3"),
    status: Callable[[str], None] = lambda m: None,
    progress_factory=None,
    beyond: Beyond | None = Beyond(),
    rig=None,
) -> dict:
    """The paper end to end into ``out_dir``; with ``beyond`` (the default) also
    the studies past the paper: robust evolution and its transfer from
    perturbed starts, learning online on the robot, and the planners.
    ``rig``: the lab's (the default) or a real one (:class:`handeye.study.rig.RealRig`),
    which has no ground truth: Table 2 is then graded by the robot's own
    vision and the studies beyond the paper, which grade by ground truth, are skipped."""
    started = time.perf_counter()
    rig = Rig() if rig is None else rig
    if not rig.ground_truth:
        beyond = None
    out_dir.mkdir(parents=True, exist_ok=True)
    results_db = Results(out_dir / "results.sqlite")
    bar = progress_factory("calibrating") if progress_factory else None
    table, _, built = table_for(rig.scene(problems[0]), rig, workers=workers, progress=bar, log=status)
    config = GPConfig()
    problems_out = {}
    viewer = []
    for name in problems:
        runs = max(1, int(round(PAPER_RUNS.get(name, 20) * runs_scale)))
        per = {}
        for kinematics in ("table", "model"):
            prepared = prepare(name, kinematics=kinematics, rig=rig, log=status)
            bar = progress_factory(f"{name} ({kinematics}): GP runs") if progress_factory else None
            records = run_experiment(prepared.world, results_db, f"{name}/{kinematics}", name, runs=runs, seed=seed, config=config, workers=workers, progress=bar, dask=dask)
            per[kinematics] = (prepared, records)
        prepared, records = per["table"]
        summary = summarise(records, config)
        scene = rig.scene(name)
        status(f"{name}: running the best programs on the robot")
        transfers = {}
        for kinematics, (_, recs) in per.items():
            chosen = select_programs(recs, PAPER_COUNTS.get(name, 20))
            rows = transfer(scene, chosen, rig, seed=seed)
            successes = sum(r["success"] for r in rows)
            transfers[kinematics] = {"programs": len(rows), "successes": successes, "rate": successes / len(rows) if rows else None, "trials": rows}
        solved_sizes = [float(np.mean(r["elite_sizes"])) for r in records if r["solved_generation"] is not None]
        problems_out[name] = {
            "runs": runs,
            "statistics": summary["statistics"],
            "solved_generations": summary["solved_generations"],
            "best_programs": summary["best_programs"],
            "final_top40_size_solved": float(np.mean(solved_sizes)) if solved_sizes else None,
            "model_statistics": summarise(per["model"][1], config)["statistics"],
            "transfer": transfers,
        }
        if beyond is not None:
            problems_out[name]["beyond"] = _beyond(name, prepared, records, results_db, runs, seed, config, workers, dask, rig, beyond, status, progress_factory)
        viewer.append(problem_data(name, prepared.world, prepared.image, prepared.table.all_joints(), records, transfers["table"]["trials"], summary["statistics"]))
        for t in transfers.values():  # the films live in the viewer, not in results.json
            for row in t["trials"]:
                row.pop("film", None)
    results_db.close()

    # figures
    status("drawing the figures")
    figures = {}
    stats = {n: {"statistics": p["statistics"]} for n, p in problems_out.items()}
    figures["fig5"] = out_dir / "fig5.png"
    report.performance_figure(stats, figures["fig5"])
    first = problems[0]
    prepared = prepare(first, rig=rig)
    records = Results(out_dir / "results.sqlite")
    experiment = records.experiment(f"{first}/table", first, "table", asdict(config), seed, prepared.world.source_hash)
    typical = _typical(records.runs(experiment))
    records.close()
    figures["fig6"] = out_dir / "fig6.png"
    report.learning_figure(typical, first, figures["fig6"])
    simulator = Simulator(prepared.world)
    paths = []
    for text in (typical["first_solution"], typical["best_solution"]):
        if text:
            outcome = simulator.run(parse(text))
            paths.append(np.array([prepared.world.tip[prepared.world.index(p)] for p in outcome.trajectory]))
        else:
            paths.append(np.zeros((0, 2)))
    figures["fig7"] = out_dir / "fig7.png"
    report.trajectory_figure(prepared.image, paths[0], paths[1], f"{first}, run {typical['run']}", figures["fig7"])
    bench = rig.robot(rig.scene(first).cleared(), seed=0)
    figures["fig8"] = out_dir / "fig8.png"
    distortion = distortion_figure(table, bench.capture(), figures["fig8"])

    findings = _findings(problems_out, paths)
    if not rig.ground_truth:
        findings.insert(0, NO_GROUND_TRUTH)
    results = {
        "version": __version__,
        "seed": seed,
        "runs_scale": runs_scale,
        "seconds": time.perf_counter() - started,
        "table": {"known": int(table.known.sum()), "poses": int(np.prod(table.shape)), "moves": table.moves, "built_now": built},
        "distortion": distortion,
        "problems": problems_out,
        "typical_run": {"problem": first, "run": typical["run"], "first_solution_generation": typical["solved_generation"],
                        "first_solution_path_px": report.path_length(paths[0]), "final_best_path_px": report.path_length(paths[1])},
        "findings": findings,
        "ground_truth": rig.ground_truth,
        "beyond": None if beyond is None else {"perturbation": beyond.perturbation.to_json(), **{k: v for k, v in asdict(beyond).items() if k != "perturbation"}},
    }
    report.write_report(out_dir, results, figures, viewer)
    results["seconds"] = time.perf_counter() - started
    return results


def _beyond(name, prepared, records, results_db, runs, seed, config, workers, dask, rig, beyond: Beyond, status, progress_factory) -> dict:
    """Robust evolution and transfer from perturbed starts, online learning, and the planners, on one problem."""
    bar = progress_factory(f"{name} (robust): GP runs") if progress_factory else None
    robust = run_experiment(prepared.world, results_db, f"{name}/robust", name, runs=runs, seed=seed, config=config, workers=workers, progress=bar, dask=dask, perturbation=beyond.perturbation)
    scene = load_scene(name)
    status(f"{name}: paper-style and robust programs on the robot from perturbed starts")
    styles = {}
    for style, recs in (("paper", records), ("robust", robust)):
        chosen = select_programs(recs, beyond.programs)
        margin = beyond.perturbation.reach_margin if style == "robust" else 0.0  # each style under the reach rule it was evolved for
        styles[style] = {"statistics": summarise(recs, config)["statistics"], "transfer": trial_programs(scene, chosen, rig=rig, trials=beyond.trials, seed=seed, workers=workers, reach_margin=margin)}
    status(f"{name}: learning online on the robot")
    online = [online_study(name, seed=seed + k, rig=rig, max_cycles=beyond.online_cycles) for k in range(beyond.online_seeds)]
    for row in online:
        row.pop("history", None)
    status(f"{name}: the planners")
    planners = compare_planners(prepared, records, repeats=beyond.plan_repeats, time_limit=beyond.plan_time_limit)
    return {"robust": styles, "online": online, "planners": planners}


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.0f}%"


def _findings(problems: dict, paths) -> list[str]:
    out = []
    effort = {n: p["statistics"]["effort"]["koza"]["effort"] for n, p in problems.items()}
    names = list(problems)
    if {"problem1", "problem2", "problem3"} <= set(names):
        e1, e2, e3 = (effort[n] for n in ("problem1", "problem2", "problem3"))
        holds = e2 is not None and e1 is not None and e3 is not None and e2 < e1 < e3
        out.append(f"Paper: problem 2 is the easiest and problem 3 the hardest (effort P2 < P1 < P3). Ours: P1 {e1}, P2 {e2}, P3 {e3}: " + ("holds." if holds else "does not hold."))
        sizes = {n: problems[n]["final_top40_size_solved"] for n in names}
        order_e = sorted(names, key=lambda n: float("inf") if effort[n] is None else effort[n])
        order_s = sorted(names, key=lambda n: float("inf") if sizes[n] is None else sizes[n])
        out.append(f"Paper: the size of the solutions grows with the effort. Ours: sizes {', '.join(f'{n} {sizes[n]:.0f}' if sizes[n] else f'{n} -' for n in names)}: " + ("holds." if order_e == order_s else "does not hold."))
    table = sum(p["transfer"]["table"]["successes"] for p in problems.values())
    table_n = sum(p["transfer"]["table"]["programs"] for p in problems.values())
    model = sum(p["transfer"]["model"]["successes"] for p in problems.values())
    model_n = sum(p["transfer"]["model"]["programs"] for p in problems.values())
    if table_n and model_n:
        holds = table / table_n > model / model_n
        out.append(f"Paper: programs evolved on the table transfer to the robot better than those evolved on a model. Ours: {table} of {table_n} against {model} of {model_n}: " + ("holds." if holds else "does not hold."))
    rates = {n: {st: d["transfer"]["rate"] for st, d in p["beyond"]["robust"].items()} for n, p in problems.items() if p.get("beyond")}
    if {"problem1", "problem2"} <= set(rates):
        r = {n: rates[n] for n in ("problem1", "problem2")}
        holds = all(v["robust"] is not None and v["robust"] >= 0.95 for v in r.values())
        text = "; ".join(f"{n} robust {_pct(v['robust'])} against paper-style {_pct(v['paper'])}" for n, v in r.items())
        out.append(f"Issue 7's target: robust evolution's programs succeed in at least 95% of robot trials from perturbed starts on problems 1 and 2. Ours: {text}: " + ("holds." if holds else "does not hold."))
    online = {n: [o for o in p["beyond"]["online"]] for n, p in problems.items() if p.get("beyond")}
    if online:
        parts = []
        for n, rows in online.items():
            moves = [o["moves_until_transfer"] for o in rows if o["moves_until_transfer"] is not None]
            parts.append(f"{n} {len(moves)} of {len(rows)} seeds" + (f", median {np.median(moves):.0f} moves" if moves else ""))
        sweep = next(iter(online.values()))[0]["sweep_moves"]
        out.append(f"Learning online on the robot: a program that transfers after {'; '.join(parts)}, against {sweep:,} moves for the full sweep (3 repeats) before paper-style evolution.")
    if len(paths[0]) and len(paths[1]):
        first_px, final_px = report.path_length(paths[0]), report.path_length(paths[1])
        verdict = "the same program (the first solution was never improved)." if first_px == final_px else ("holds." if final_px < first_px else "does not hold.")
        out.append(f"Paper (Fig. 7): the final generation's best solution takes a shorter path than the first solution. Ours: {final_px:.0f} px against {first_px:.0f} px: {verdict}")
    return out
