"""Robot programs: ``evolve``, ``run``, ``show`` and ``plan``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal, Optional

import typer
from rich.table import Table

from handeye.cli.common import EXIT_FAILED, PIXELS_MAX, Finite, Kinematics, SEED_MAX, SEMANTICS_HELP, check_output, err, fail, gp_config, open_scene, out, prepare_world, semantics_of
from handeye.cli.rig import rig_session

commands = typer.Typer(rich_markup_mode=None)


Fitness = Literal["text", "printed"]


Method = Literal["bfs", "rrtconnect", "prm"]


def _read_program(program: str):
    import os

    from handeye.files import InputError, check_input_file
    from handeye.program import TERMINALS, ProgramError, parse

    path = Path(program)
    # an S-expression, however long, or a program of one terminal (a file named `see?` is not meant), is inline
    inline = program.lstrip().startswith("(") or program.strip() in TERMINALS

    def on_disk(test) -> bool:
        try:
            return not inline and test()
        except OSError:  # not a name the file system could hold
            return False

    if on_disk(path.is_dir):
        raise fail(f"{program}: is a folder; a program is an S-expression, given inline or in a text file")
    if on_disk(lambda: os.path.lexists(path)):  # a FIFO would be waited on, a dangling link called no such file
        try:
            check_input_file(path)
        except InputError as exc:
            raise fail(f"{program}: {exc.problem}; a program is an S-expression, given inline or in a text file")
    try:
        if path.suffix in (".sexp", ".lisp", ".txt") or on_disk(path.is_file):
            try:
                text = path.read_text(encoding="utf-8-sig")  # a byte-order mark some editors write is not a symbol
            except OSError as exc:
                raise fail(f"{program}: cannot read the program: {exc.strerror}")
            except UnicodeDecodeError as exc:
                raise fail(f"{program}: is not a UTF-8 text file (byte {exc.start}); a program is an S-expression in a text file, or inline")
            return parse(text, source=str(path))
        if not inline and ("/" in program or program.startswith("~")):  # a path, not a symbol: no file there
            raise fail(f"{program}: no such file; a program is an S-expression, given inline or in a text file")
        return parse(program, source="<PROGRAM>")
    except ProgramError as exc:
        raise fail(str(exc))


def _perturbation(robust: bool, episodes: int, slip: float, margin: float, noise: float, reach_margin: float, ranking: str = "solved", exact_generations: int = 0):
    from handeye.simulator.perturb import Perturbation

    if not robust:
        return None
    try:
        return Perturbation(episodes=episodes, slip=slip, margin=margin, distance_noise=noise, reach_margin=reach_margin, ranking=ranking, exact_generations=exact_generations)
    except ValueError as exc:
        raise fail(f"--robust: {exc}")


ROBUST_OPTIONS = ("episodes", "slip", "margin", "noise", "reach_margin", "ranking", "exact_generations")


def _robust_options_need_robust(ctx: typer.Context, robust: bool) -> None:
    """``evolve``'s robust options given without ``--robust`` are refused (they were ignored without a word), as
    ``--pool`` without it is."""
    if robust:
        return
    given = []
    for name in ROBUST_OPTIONS:
        source = ctx.get_parameter_source(name)
        if source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP"):
            given.append("--" + name.replace("_", "-"))
    if given:
        raise fail(f"{', '.join(given)}: {'options' if len(given) > 1 else 'an option'} of robust evolution (add --robust)")


def _read_pool(path: Path | None, draws: int, robust: bool) -> list:
    """``evolve --pool FILE``: its programs (one S-expression a line), checked with --pool-draws and --robust."""
    from handeye.program import ProgramError, parse

    if path is None:
        if draws:
            raise fail("--pool-draws needs --pool FILE (the programs to draw from)")
        return []
    if not robust:
        raise fail("--pool: a seeded start is robust evolution's (add --robust)")
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except OSError as exc:
        raise fail(f"--pool {path}: cannot read it: {exc.strerror or exc}")
    except UnicodeDecodeError as exc:
        raise fail(f"--pool {path}: is not a UTF-8 text file (byte {exc.start}); a pool is one S-expression a line")
    programs = []
    for number, line in enumerate(lines, 1):
        if line.strip() and not line.lstrip().startswith("#"):
            try:
                programs.append(parse(line, source=str(path), first_line=number))
            except ProgramError as exc:
                raise fail(f"--pool: {exc}")
    if not programs:
        raise fail(f"--pool {path}: holds no program")
    return programs


def _default_program_path(ctx: typer.Context, prepared, seed: int, semantics=None) -> Path:
    """evolved/SCENE-seedN-DIGEST.sexp: DIGEST hashes the world (made from the scene's image, the table and the
    kinematics) and every option of the command but -o and --json (population, generations, fitness, the robust
    options, and any option added later), so that runs differing in any of them keep their own files, and the
    same run writes the same file. ``semantics``: the readings the run has, hashed as the fitness and the other
    readings' name whichever option set them (``--fitness printed`` and ``--semantics fitness=printed`` are one
    run, one file; the default run's file is named as it always was)."""
    import hashlib
    from dataclasses import replace

    from handeye.semantics import DEFAULT

    options = {k: v for k, v in ctx.params.items() if k not in ("output", "as_json")}
    if semantics is not None:
        options["fitness"] = semantics.fitness
        options["semantics_text"] = replace(semantics, fitness=DEFAULT.fitness).label()
    if options.get("pool_file") is not None:  # a seeded start's pool by its programs, not by its file's name
        try:
            options["pool_file"] = hashlib.sha256(Path(options["pool_file"]).read_bytes()).hexdigest()
        except OSError:
            pass
    settings = {"world": prepared.world.source_hash, "options": options}
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:8]
    return Path("evolved") / f"{_file_stem(prepared.name)}-seed{seed}-{digest}.sexp"


def _file_stem(name: str) -> str:
    """A scene's name as the start of a file name inside a folder: letters, digits, '_', '-', '+' and '.' kept
    (ASCII), anything else (a '/', a space, a control byte, a letter of another script) made '_', no leading dot,
    at most 64 characters; 'scene' for a name with nothing left."""
    import re

    stem = re.sub(r"[^A-Za-z0-9_+.-]", "_", name).lstrip(".")[:64]
    return stem or "scene"


#: what a program file is never called: the suffixes of the files the commands read (pictures, scenes, tables, results)
NOT_PROGRAM_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".gif", ".toml", ".npz", ".sqlite", ".json", ".html")


def _check_program_output(output: Path, inputs: dict) -> None:
    """``-o``: not a file this command reads (it would be overwritten by the program), nor named as a picture,
    scene, table or results file (``-o prog.png`` saved an S-expression there)."""
    if output.suffix.lower() in NOT_PROGRAM_SUFFIXES:
        raise fail(f"-o {output}: a {output.suffix} name is not a program file's; give a name like best.sexp")
    for option, path in inputs.items():
        if path is None:
            continue
        try:
            same = output.exists() and path.exists() and output.samefile(path)
        except OSError:
            same = False
        if same:
            raise fail(f"-o {output}: is the file {option} reads; the program would overwrite it: give another name")


def _save_program(path: Path, text: str) -> None:
    from handeye.files import write_atomic

    write_atomic(path, (text + "\n").encode("utf-8"))


def _save_interrupted(simulator, done: list, path: Path, as_json: bool) -> None:
    """Ctrl-C during `evolve`: keep the best program of the last finished generation (saved to ``path`` and printed)."""
    from handeye.program import parse

    if not done:
        err.print("interrupted before the first generation was evaluated: nothing to save", highlight=False)
        return
    last = done[-1]
    solved = next((g.generation for g in done if g.solved), None)
    reaches = simulator.run(parse(last.best_program)).reached
    try:
        _save_program(path, last.best_program)
        saved = str(path)
    except OSError as exc:
        saved = None
        err.print(f"error: {path}: cannot save the best program: {exc.strerror or exc}", highlight=False, markup=False, soft_wrap=True)
    if as_json:
        print(json.dumps({"interrupted": True, "generations_done": len(done), "solved_generation": solved, "best_program": last.best_program,
                          "best_cost": last.best_cost, "best_reached": reaches, "saved": saved}, indent=2))
    else:
        out.print(last.best_program, highlight=False, soft_wrap=True)
    where = f"saved to {saved}" if saved else "printed above, not saved"
    err.print(f"interrupted after generation {last.generation}: the best program so far (cost {last.best_cost:.1f}, "
              f"{'reaches the target' if reaches else 'does not reach the target'}{'; solutions since generation ' + str(solved) if solved is not None else ''}) {where}",
              highlight=False, markup=False, soft_wrap=True)


@commands.command("evolve")
def evolve_command(
    ctx: typer.Context,
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or a picture (PNG/JPEG) of the arm among obstacles and target."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="The run's seed: the same seed gives the same run."),
    population: int = typer.Option(400, "--population", min=10, max=100_000, help="Programs per generation (the paper's proportions are kept), at most 100,000."),
    # 10,000: a thousand times the paper's 10 generations (hours of a run at the paper's population)
    generations: int = typer.Option(10, "--generations", min=1, max=10_000, help="Generations of the run, at most 10,000."),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table (learned look-up table) or model (fitted mathematical model)."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file (default: the cached table of the lab's arm and camera)."),
    fitness: Optional[Fitness] = typer.Option(None, "--fitness", help="text (the cost as the paper's text reads it) or printed (as the paper prints it); default: the fitness --semantics reads, text unless it says fitness=printed. Refused beside a --semantics that names another."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Where to save the best program (default: evolved/SCENE-seedN-DIGEST.sexp, DIGEST a short hash of every setting of the run: the scene's image, the table and every option but -o and --json; a run with other settings never overwrites it). Checked before the run; on Ctrl-C the best program so far is saved there."),
    robust: bool = typer.Option(False, "--robust", help="Robust evolution: every program run on perturbed episodes (start, collision margin, slips, vision noise); solved only if it reaches in all."),
    episodes: int = typer.Option(16, "--episodes", min=1, max=1000, help="With --robust: episodes per program and generation, at most 1,000 (each holds its own world's flags)."),
    slip: Finite = typer.Option(0.05, "--slip", min=0.0, max=1.0, help="With --robust: probability that an accepted step does not happen."),
    # the pixel options at most PIXELS_MAX, the longest side of any frame vision reads: no margin or noise is larger than the image
    margin: Finite = typer.Option(2.0, "--margin", min=0.0, max=PIXELS_MAX, help="With --robust: largest collision margin [px], drawn per episode."),
    noise: Finite = typer.Option(0.3, "--noise", min=0.0, max=PIXELS_MAX, help="With --robust: sd of the distance reading's noise [px]."),
    reach_margin: Finite = typer.Option(1.0, "--reach-margin", min=0.0, max=PIXELS_MAX, help="With --robust: the target counts as reached only this far inside its rim [px] (run such programs on the robot with the same --reach-margin)."),
    ranking: str = typer.Option("solved", "--ranking", help="With --robust: solved (rank by episodes solved, then mean cost) or cost (the cost ranking: by mean cost alone)."),
    exact_generations: int = typer.Option(0, "--exact-generations", min=0, help="With --robust: the first N generations are the paper's exact run (a paper-style start), the rest on episodes."),
    pool_file: Optional[Path] = typer.Option(None, "--pool", help="With --robust: a seeded start's pool, a text file of programs, one S-expression a line (e.g. the solutions of paper-style runs; blank lines and lines starting with # skipped)."),
    pool_draws: int = typer.Option(0, "--pool-draws", min=0, help="With --pool (which needs it): programs drawn from the pool by the run's seed into the first generation on episodes, in place of its last ones."),
    semantics_text: str = typer.Option("default", "--semantics", help=SEMANTICS_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    rig_spec: Optional[str] = typer.Option(None, "--rig", help="Photograph the bench of a real arm (its rig file, or replay:recording.npz) instead of the lab's; SCENE is then the bench's label (or a picture)."),
) -> None:
    """Evolve robot programs by genetic programming in the simulator (paper, section 5; --robust: beyond it)."""
    from handeye.gp.evolve import evolve
    from handeye.gp.fitness import FORMULAS
    from handeye.program import to_sexpr
    from handeye.simulator.execute import Simulator

    if fitness is not None and fitness not in FORMULAS:
        raise fail(f"--fitness must be one of {', '.join(FORMULAS)}, got {fitness!r}")
    config = gp_config(population, generations)
    semantics = semantics_of(semantics_text, fitness, config.population)
    _robust_options_need_robust(ctx, robust)
    perturbation = _perturbation(robust, episodes, slip, margin, noise, reach_margin, ranking, exact_generations)
    if perturbation is not None and perturbation.exact_generations >= generations:
        raise fail(f"--exact-generations {exact_generations} leaves none of the {generations} generations to robust evolution")
    pool = _read_pool(pool_file, pool_draws, robust)
    if pool:
        from handeye.gp.evolve import check_pool

        try:
            check_pool(pool, pool_draws, config)
        except ValueError as exc:
            raise fail(f"--pool-draws: {exc}")
    if output is not None:
        _check_program_output(output, {"SCENE": Path(scene), "--table": table, "--pool": pool_file})  # before its folder is made
    if pool_file is not None and not pool_draws:  # no program drawn: the pool would be read and ignored
        raise fail(f"--pool {pool_file} needs --pool-draws N (N programs of the pool drawn into the first generation on episodes, at least 1)")
    if output is not None:
        check_output(output, what="the program file")  # before the run, not after it
    if rig_spec is not None:
        with rig_session(rig_spec, quiet=as_json) as real:
            prepared = prepare_world(scene, kinematics, table, as_json, rig=real)
    else:
        prepared = prepare_world(scene, kinematics, table, as_json)
    path = output or _default_program_path(ctx, prepared, seed, semantics)
    if output is None:
        check_output(path, what="the program file")
    simulator = Simulator(prepared.world, semantics=semantics)
    table_view = None
    if not as_json:
        table_view = Table("generation", "best cost", "mean cost (best 40)", "best size", "solution")
    done = []  # the generations finished so far, for Ctrl-C

    def show(g):
        done.append(g)
        if table_view is not None:
            out.print(f"generation {g.generation:2d}  best {g.best_cost:9.1f}  mean of best {config.elite} {g.mean_cost_top:9.1f}  size {g.best_size:4d}  {'solution' if g.solved else '-'}", highlight=False)

    try:
        seeded = {"pool": pool, "pool_draws": pool_draws} if pool else {}  # a seeded start (--pool)
        result = evolve(simulator, config, seed=seed, on_generation=show, perturbation=perturbation, **seeded)
    except KeyboardInterrupt:
        _save_interrupted(simulator, done, path, as_json)
        raise typer.Exit(130)
    best = simulator.run(result.best_program)
    try:
        _save_program(path, to_sexpr(result.best_program))
    except OSError as exc:
        out.print(to_sexpr(result.best_program), highlight=False, soft_wrap=True)
        raise fail(f"{path}: cannot save the best program (printed above): {exc.strerror or exc}", EXIT_FAILED)
    if as_json:
        print(json.dumps({
            "scene": prepared.name,
            "seed": seed,
            "kinematics": kinematics,
            "solved": result.solved,
            "solved_generation": result.solved_generation,
            "generations": [{"generation": g.generation, "best_cost": g.best_cost, "mean_cost_top": g.mean_cost_top, "best_size": g.best_size, "solved": g.solved} for g in result.generations],
            "best_program": to_sexpr(result.best_program),
            "best_reached": best.reached,
            "best_solved": best.solved,
            "semantics": semantics.to_json(),
            "trajectory": [list(p) for p in best.trajectory],
            "perturbation": perturbation.to_json() if perturbation else None,
            "pool": {"programs": len(pool), "draws": pool_draws} if pool and pool_draws else None,
            "saved": str(path),
        }, indent=2))
        return
    verdict = f"solved in generation {result.solved_generation}" if result.solved else "no solution"
    out.print(f"{verdict}; the best program ({len(result.best_program)} symbols, cost {result.best_cost:.1f}, {'reaches the target' if best.reached else 'does not reach the target'}):")
    out.print(to_sexpr(result.best_program), highlight=False, soft_wrap=True)
    out.print(f"saved to {path}", markup=False, soft_wrap=True)


@commands.command("run")
def run_command(
    program: str = typer.Argument(..., help="A program file (.sexp) or an S-expression, e.g. '(if-not see? s- e+)'."),
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or a picture."),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table or model."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file."),
    semantics_text: str = typer.Option("default", "--semantics", help=SEMANTICS_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Run one robot program in the simulator."""
    from handeye.simulator.execute import Simulator

    code = _read_program(program)
    semantics = semantics_of(semantics_text)
    prepared = prepare_world(scene, kinematics, table, as_json)
    outcome = Simulator(prepared.world, semantics=semantics).run(code)
    data = {
        "reached": outcome.reached,
        "solved": outcome.solved,
        "contacts": outcome.contacts,
        "dead": outcome.dead,
        "evaluations": outcome.evaluations,
        "final_distance": outcome.final_distance,
        "sum_distance": outcome.sum_distance,
        "not_see": outcome.not_see,
        "pain": outcome.pain,
        "moves": outcome.moves,
        "trajectory": [list(p) for p in outcome.trajectory],
    }
    if as_json:
        print(json.dumps(data, indent=2))
        return
    state = ("reached the target" + ("" if outcome.solved else f" but touched obstacles {outcome.contacts} times: no solution under strict semantics")) if outcome.reached else ("died" if outcome.dead else "stopped after the evaluation limit")
    out.print(f"{state}: {outcome.evaluations} evaluations, {outcome.moves} moves, final distance {outcome.final_distance:.1f} px, path {outcome.sum_distance:.1f} px")
    out.print("poses: " + " -> ".join(f"({a:g}, {b:g}, {c:g})" for a, b, c in outcome.trajectory[:12]) + (" ..." if len(outcome.trajectory) > 12 else ""))


@commands.command("show")
def show_command(
    program: str = typer.Argument(..., help="A program file (.sexp) or an S-expression."),
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or (without --robot) a picture."),
    robot: bool = typer.Option(False, "--robot", help="Run the program on the lab's robot (vision in the loop) and film its camera, instead of the simulator."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="The GIF to write (default: SCENE-sim.gif or SCENE-robot.gif)."),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table or model (the simulator's kinematics)."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="The robot's seed (servo errors and camera noise)."),
    fps: Finite = typer.Option(12.0, "--fps", min=1.0, max=50.0, help="Frames per second."),
    scale: int = typer.Option(2, "--scale", min=1, max=4, help="Enlarge the camera image this many times."),
    reach_margin: Finite = typer.Option(0.0, "--reach-margin", min=0.0, max=PIXELS_MAX, help="With --robot: the target counts as reached only when the fingertip is seen this far inside its rim [px] (the rule of `evolve --robust --reach-margin`)."),
    semantics_text: str = typer.Option("default", "--semantics", help=SEMANTICS_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    rig_spec: Optional[str] = typer.Option(None, "--rig", help="With --robot: run on a real arm (its rig file, or replay:recording.npz) instead of the lab's; SCENE is then the bench's label."),
) -> None:
    """Write an animated GIF of one program's run, in the simulator or on the robot, for slides and papers."""
    import cv2

    from handeye.presentation import playback
    from handeye.study.worlds import is_image

    code = _read_program(program)
    semantics = semantics_of(semantics_text)
    if robot and is_image(scene):
        raise fail(f"{scene}: --robot needs a built-in scene or a TOML scene for the lab's robot, not a picture")
    name = _file_stem(Path(scene).stem if (scene.endswith(".toml") or is_image(scene)) else scene)
    path = check_output(output or Path(f"{name}-{'robot' if robot else 'sim'}.gif"), (".gif",), "the animation")  # before the run
    if rig_spec is not None and not robot:
        raise fail("--rig needs --robot (the simulator's run needs no arm)")
    if reach_margin and not robot:
        raise fail("--reach-margin needs --robot (the simulator's run has the paper's rule)")
    if robot and (table is not None or kinematics != "table"):
        raise fail(f"{'--table' if table is not None else '--kinematics'} is the simulator's: with --robot the robot's own arm and camera run the program")
    if robot:
        from handeye.study.rig import Rig
        from handeye.vision import VisionError

        try:
            if rig_spec is not None:
                with rig_session(rig_spec, quiet=as_json) as real:
                    run, film = playback.robot_film(real.robot(real.scene(scene), seed=seed), code, keep_images=True, reach_margin=reach_margin, semantics=semantics)
            else:
                loaded = open_scene(scene)
                run, film = playback.robot_film(Rig().robot(loaded, seed=seed), code, keep_images=True, reach_margin=reach_margin, semantics=semantics)
        except VisionError as exc:
            raise fail(f"{scene}: the robot's camera cannot be read: {exc}", EXIT_FAILED)
        frames = []
        for i, image in zip(film.image_index, film.images):  # a long run's frames every k-th (playback.MAX_FRAMES at most)
            big = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
            cv2.putText(big, f"robot  {i}/{film.image_count - 1}", (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
            frames.append(big)
        run_frames = film.image_count
        summary = {"reached": run.reached, "dead": run.dead, "moves": run.moves, "contacts": run.contacts, "evaluations": run.evaluations}
    else:
        prepared = prepare_world(scene, kinematics, table, as_json)
        outcome, film = playback.sim_film(prepared.world, playback.kinematics_grid(prepared), code, semantics)
        frames = playback.render_frames(prepared.image, film, playback.SIM_COLOUR, scale=scale, label="simulator")
        run_frames = len(film.frames)
        summary = {"reached": outcome.reached, "dead": outcome.dead, "moves": outcome.moves, "contacts": outcome.contacts, "evaluations": outcome.evaluations}  # the robot's keys
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        playback.write_gif(frames, path, fps=fps)
    except OSError as exc:
        raise fail(f"{path}: cannot write: {exc.strerror or exc}", EXIT_FAILED)
    data = {"output": str(path), "frames": len(frames), "run_frames": run_frames, "on": "robot" if robot else "simulator", **summary}
    if as_json:
        print(json.dumps(data, indent=2))
        return
    shown_frames = f"{len(frames)} frames" + (f" (of the run's {run_frames}, at most {playback.MAX_FRAMES} in a GIF)" if run_frames > len(frames) else "")
    out.print(f"wrote {path}: {shown_frames} on the {data['on']}; {'reached the target' if data['reached'] else 'did not reach the target'} in {data['moves']} moves", markup=False, soft_wrap=True)


@commands.command("plan")
def plan_command(
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or a picture."),
    method: Method = typer.Option("bfs", "--method", help="bfs (the optimum on the 5-degree lattice), rrtconnect or prm (OMPL, continuous joint space)."),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table or model."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file."),
    time_limit: Finite = typer.Option(5.0, "--time-limit", min=0.001, max=86400.0, help="The sampling planners' budget [s], at most a day."),
    seed: int = typer.Option(1, "--seed", min=1, max=SEED_MAX, help="OMPL's random seed (the sampling planners)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """A planning baseline in the simulator: the shortest lattice path, or RRT-Connect / PRM. Exits 1 when no path is found (the JSON says "found": false)."""
    from handeye.planning.scenes import plan_scene

    prepared = prepare_world(scene, kinematics, table, as_json)
    try:
        result = plan_scene(method, prepared, time_limit=time_limit, seed=seed)
    except KeyboardInterrupt:
        message = "interrupted: the planner was stopped; nothing to save"
        err.print(message, highlight=False)
        if as_json:
            print(json.dumps({"interrupted": True, "message": message}, indent=2))
        raise typer.Exit(130)
    except ImportError as exc:
        raise fail(f"--method {method} needs OMPL (pip install ompl): {exc}", EXIT_FAILED)
    except ValueError as exc:
        raise fail(str(exc))
    if as_json:
        print(json.dumps({"scene": prepared.name, "kinematics": kinematics} | result.to_json(), indent=2))
        if not result.found:
            raise typer.Exit(EXIT_FAILED)
        return
    if not result.found:
        out.print(f"{prepared.name}, {method}: no path found in {result.seconds:.2f} s ({result.detail.get('status', 'no lattice path to the target')})")
        raise typer.Exit(EXIT_FAILED)
    unit = "moves" if method == "bfs" else "5-degree steps of joint travel"
    check = "the simulator's move rules" if method == "bfs" else "the dense re-check"
    out.print(f"{prepared.name}, {method}: a path of {result.path_steps:.4g} {unit}, fingertip {result.path_px:.1f} px, in {result.seconds:.2f} s; {check}: {'valid' if result.valid else 'INVALID'}")
    poses = result.path
    out.print("poses: " + " -> ".join(f"({a:g}, {b:g}, {c:g})" if method == "bfs" else f"({a:.1f}, {b:.1f}, {c:.1f})" for a, b, c in poses[:12]) + (" ..." if len(poses) > 12 else ""))
