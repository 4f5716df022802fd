"""The ``handeye`` command line.

Exit codes: 0 success; 1 the work failed; 2 bad input (a usage error, a scene
file, an image or a table that cannot be used). Errors are one line on
stderr naming what is wrong and where, never a traceback.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Literal, Optional

import typer
import typer.core
from rich.console import Console
from rich.table import Table


class _Commands(typer.core.TyperGroup):
    """The root command: an empty argument (``--out ""``, ``--out=``) is refused before any command runs. Every value
    the commands take is a name, a number or a path, and an empty path would be taken for the working folder."""

    def parse_args(self, ctx, args):
        for i, arg in enumerate(args):
            if arg == "" or (arg.startswith("--") and arg.endswith("=")):
                where = arg[:-1] if arg else f"argument {i + 1} (after {args[i - 1]})" if i else "argument 1"
                raise fail(f"{where}: is empty; give a value (no option or argument takes an empty one, and an empty path would be the working folder)")
        return super().parse_args(ctx, args)


# rich_markup_mode=None: help texts are plain text, so that units in brackets ("[px]", "[s]") are shown, not taken for markup
app = typer.Typer(cls=_Commands, add_completion=False, no_args_is_help=True, rich_markup_mode=None, help="Hand-eye learning by genetic programming (Chongstitvatana and Polvichai).")
scene_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="List, inspect and render scenes.")
app.add_typer(scene_app, name="scene")
from handeye.rig.cli import rig_app, rig_session  # noqa: E402  (the bench's commands; --rig for the others)
app.add_typer(rig_app, name="rig")

out = Console()
err = Console(stderr=True)

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2

# the choices of --kinematics, --fitness and --method, checked by click before any work and listed in --help
# (the same as handeye.study.worlds.KINEMATICS, handeye.gp.fitness.FORMULAS and handeye.planning.METHODS, which a test holds equal;
# written out here because the command line imports those modules only when a command runs)
Kinematics = Literal["table", "model"]
Fitness = Literal["text", "printed"]
Method = Literal["bfs", "rrtconnect", "prm"]


#: the largest --seed: what SQLite's integers and OMPL's seed hold (2**63 - 1)
SEED_MAX = 2**63 - 1


def fail(message: str, code: int = EXIT_BAD_INPUT) -> "typer.Exit":
    from rich.markup import escape

    message = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)  # one visible line: control bytes as \x07
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    return typer.Exit(code)


def _check_dask(address: str | None) -> None:
    """``--dask``: a scheduler address Dask can parse (``tcp://host:8786``, ``host:8786``), checked before any work."""
    if address is None:
        return
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        protocol, location = parse_address(address)
        if protocol in ("tcp", "tls", "ws", "wss"):
            parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise fail(f"--dask {address}: not a scheduler address ({exc}); give one like tcp://host:8786")


def _interrupted(exc, as_json: bool = False) -> "typer.Exit":
    """Ctrl-C: what was saved, and how to go on; exit 130. Under --json, the same on stdout as JSON too
    (``interrupted``, ``saved``, ``total``, ``message``), so that a script reading it gets an answer."""
    err.print(str(exc), highlight=False, soft_wrap=True)
    if as_json:
        print(json.dumps({"interrupted": True, "saved": exc.saved, "total": exc.total, "message": str(exc)}, indent=2))
    return typer.Exit(130)


def _load_scene(name: str):
    from handeye.lab.scene import SceneError, load_scene

    try:
        return load_scene(name)
    except SceneError as exc:
        raise fail(str(exc))


def _check_output(path: Path, suffixes: tuple[str, ...] = (), what: str = "the output") -> Path:
    """Refuse, before any work, an output file that cannot be written."""
    from handeye.files import OutputError, check_output_file

    try:
        return check_output_file(path, suffixes, what)
    except OutputError as exc:
        raise fail(str(exc))


def _check_folder(path: Path) -> Path:
    """Refuse, before any work, an output folder that cannot be written."""
    from handeye.files import OutputError, check_output_folder

    try:
        return check_output_folder(path)
    except OutputError as exc:
        raise fail(str(exc))


def _write_image(path: Path, image) -> None:
    """Encode ``image`` by ``path``'s suffix and write it atomically; OSError as it comes."""
    import cv2

    from handeye.files import write_atomic

    write_atomic(path, cv2.imencode(path.suffix.lower(), image)[1].tobytes())


def _write_png(path: Path, image) -> None:
    path = _check_output(Path(path), (".png", ".jpg", ".jpeg"))
    try:
        _write_image(path, image)
    except OSError as exc:
        raise fail(f"{path}: cannot write: {exc.strerror}")


def _scene_summary(scene) -> dict:
    return {
        "name": scene.name,
        "description": scene.description,
        "source": scene.source,
        "initial": list(scene.initial),
        "target": {"center": list(scene.target.center), "radius": scene.target.radius},
        "obstacles": [[list(p) for p in polygon] for polygon in scene.obstacles],
        "arm": {"links": list(scene.arm.links), "ranges": [list(r) for r in scene.arm.ranges], "link_width": scene.arm.link_width},
    }


@scene_app.command("list")
def scene_list(as_json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """The built-in scenes: the paper's three problems."""
    from handeye.lab.scene import list_scenes

    scenes = list_scenes()
    if as_json:
        print(json.dumps([{"name": s.name, "description": s.description, "obstacles": len(s.obstacles)} for s in scenes], indent=2))
        return
    table = Table("name", "obstacles", "description")
    for s in scenes:
        table.add_row(s.name, str(len(s.obstacles)), s.description)
    out.print(table)


@scene_app.command("show")
def scene_show(scene: str = typer.Argument(..., help="A built-in scene name or a TOML file."), as_json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """Print a scene after checking it."""
    loaded = _load_scene(scene)
    summary = _scene_summary(loaded)
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    from rich.markup import escape

    out.print(f"[bold]{escape(loaded.name)}[/]  ({escape(loaded.source)})")
    out.print(loaded.description)
    out.print(f"initial pose: shoulder {loaded.initial[0]:g}, elbow {loaded.initial[1]:g}, wrist {loaded.initial[2]:g} \\[deg]")
    out.print(f"target: centre ({loaded.target.center[0]:g}, {loaded.target.center[1]:g}) mm, radius {loaded.target.radius:g} mm")
    for k, polygon in enumerate(loaded.obstacles):
        out.print(f"obstacle {k}: " + ", ".join(f"({x:g}, {y:g})" for x, y in polygon))
    out.print(f"arm: links {', '.join(f'{v:g}' for v in loaded.arm.links)} mm; ranges " + ", ".join(f"[{a:g}, {b:g}]" for a, b in loaded.arm.ranges))


def _render(scene, pose, seed: int):
    from handeye.lab.robot import LabRobot
    from handeye.robot import RobotError

    try:
        robot = LabRobot(scene, seed=seed)
    except RobotError as exc:
        raise fail(f"{scene.source}: initial: {exc}")
    try:
        if pose is not None:
            robot.reset(tuple(pose))
    except RobotError as exc:
        raise fail(f"--pose: {exc}")
    return robot.capture()


@scene_app.command("render")
def scene_render(
    scene: str = typer.Argument(..., help="A built-in scene name or a TOML file."),
    output: Path = typer.Option(..., "-o", "--output", help="The PNG to write."),
    pose: Optional[tuple[float, float, float]] = typer.Option(None, "--pose", help="Shoulder, elbow, wrist [deg]; default: the scene's initial pose."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="Seed of the servo and camera noise."),
) -> None:
    """Render what the lab's camera sees of a scene."""
    loaded = _load_scene(scene)
    _write_png(output, _render(loaded, pose, seed))
    out.print(f"wrote {output}", markup=False, soft_wrap=True)


@scene_app.command("render-all")
def scene_render_all(out_dir: Path = typer.Option(Path("out"), "--out", help="Folder for the PNGs."), seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="Seed of the servo and camera noise.")) -> None:
    """Render the three built-in problems into a folder."""
    from handeye.lab.scene import BUILTIN

    _check_folder(out_dir)
    for name in BUILTIN:
        path = out_dir / f"{name}.png"
        _write_png(path, _render(_load_scene(name), None, seed))
        out.print(f"wrote {path}", markup=False, soft_wrap=True)


figure_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="The paper's figures.")
app.add_typer(figure_app, name="figure")


def _progress(description: str):
    """A rich progress bar on stderr and the callback that drives it."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn(), console=err, transient=False)
    task = bar.add_task(description, total=None)

    def update(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    return bar, update


def _stage_bars(bar):
    """A ``progress_factory`` of stages' bars in one rich Progress: a stage's bar appears when the stage first
    reports, so that a stage with nothing to do (a table loaded from the cache) shows no empty "0/?" bar."""
    def factory(description: str):
        task = []

        def update(done: int, total: int) -> None:
            if not task:
                task.append(bar.add_task(description, total=None))
            bar.update(task[0], completed=done, total=total)

        return update

    return factory


def _table(scene, repeats: int = 3, workers: int = 2, output: Optional[Path] = None, rebuild: bool = False, quiet: bool = False, rig=None):
    from handeye.kinematics.table import TableError
    from handeye.study.rig import Rig, table_for

    bar, update = _progress("calibrating")
    started = [False]

    def progress(done, total):  # the bar appears only when a sweep reports, not for a cached table
        if not started[0]:
            started[0] = True
            bar.start()
        update(done, total)

    log = (lambda m: None) if quiet else (lambda m: err.print(m, highlight=False))
    try:
        return table_for(scene, rig or Rig(), repeats=repeats, workers=workers, output=output, rebuild=rebuild, progress=progress, log=log)
    except TableError as exc:
        raise fail(str(exc))
    except OSError as exc:
        raise fail(f"{output or 'the table cache'}: cannot write: {exc.strerror or exc}")
    finally:
        if started[0]:
            bar.stop()


@app.command("calibrate")
def calibrate_command(
    scene: str = typer.Argument("problem1", help="A scene naming the arm and camera (its obstacles are cleared for the sweep)."),
    repeats: int = typer.Option(3, "--repeats", min=1, help="Sweeps to average."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Also write the table here (.npz)."),
    workers: int = typer.Option(2, "--workers", min=1, help="Identical simulated arms sharing the sweep (a real arm: 1)."),
    rebuild: bool = typer.Option(False, "--rebuild", help="Sweep again even if a sound table is cached."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    rig_spec: Optional[str] = typer.Option(None, "--rig", help="Sweep a real arm by its rig file (or replay:recording.npz) instead of the lab's; SCENE is then only a label. Clear the bench first."),
) -> None:
    """Learn the forward kinematics as a look-up table (paper, section 4), cached."""
    import time

    import numpy as np

    from handeye.kinematics.model import fit_model
    from handeye.grading.groundtruth import kinematics_error, lattice_truth
    from handeye.study.rig import Rig

    if output is not None:
        output = _check_output(output, (".npz",), "the table file")  # before the sweep, not after it
    if rig_spec is not None:
        from handeye.rig.cli import calibrate_rig

        with rig_session(rig_spec, calibrating=True, quiet=as_json) as real:
            calibrate_rig(real, repeats=repeats, output=output, rebuild=rebuild, as_json=as_json, table=lambda bench: _table(bench, repeats, 1, output, rebuild, as_json, rig=real))
        return
    loaded = _load_scene(scene)
    started = time.perf_counter()
    table, path, built = _table(loaded, repeats, workers, output, rebuild, quiet=as_json)
    seconds = time.perf_counter() - started
    rig = Rig()
    from handeye.lab.camera import Camera

    camera = Camera(rig.camera)
    truth = lattice_truth(loaded, camera, rig.servo)
    try:
        model, unfitted = fit_model(table), None
    except ValueError as exc:  # a table of too few known poses: the table stands, the model cannot be fitted to it
        model, unfitted = None, str(exc)
    known = table.known
    w, h = rig.camera.width, rig.camera.height
    table_error = kinematics_error(table.all_joints(), known, truth, w, h)
    model_error = kinematics_error(model.all_joints(), known, truth, w, h) if model is not None else None
    result = {
        "table": str(path),
        "output": str(output) if output else None,
        "built": built,
        "seconds": round(seconds, 2),
        "poses": int(np.prod(table.shape)),
        "known": int(known.sum()),
        "repeats": table.repeats,
        "moves": table.moves,
        "content_hash": table.content_hash(),
        "table_error": table_error,
        "model_error": model_error,
        "model": {"links": model.links, "offsets": model.offsets, "rms_px": model.rms_px} if model is not None else {"error": unfitted},
    }
    if as_json:
        print(json.dumps(result, indent=2))
        return
    out.print(f"table: {path}" + (f" (also {output})" if output else "") + (" [built now]" if built else " [from cache]"), markup=False, highlight=False, soft_wrap=True)
    out.print(f"{result['known']} of {result['poses']} poses known; {table.repeats} repeats; {table.moves} robot moves; {seconds:.1f} s")
    grid = Table("fingertip error vs ground truth \\[px]", "mean", "p99", "max", "worst image cell (mean)")
    for name, e in (("look-up table", table_error), ("fitted model", model_error)):
        if e is None:
            grid.add_row(name, "-", "-", "-", f"none: {unfitted}")
            continue
        worst = max((v for row in e["grid_mean_px"] for v in row if v is not None), default=None)
        px = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731  (no pose known: no error)
        grid.add_row(name, px(e["mean_px"]), px(e["p99_px"]), px(e["max_px"]), px(worst))
    out.print(grid)


@app.command("see")
def see_command(
    image: Path = typer.Argument(..., help="A camera frame (PNG or JPEG)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    overlay: Optional[Path] = typer.Option(None, "--overlay", help="Write the frame with what was found drawn on it."),
) -> None:
    """Find the target, the obstacles and the arm's joints in a camera image."""
    from handeye.vision import JOINT_NAMES, VisionError, draw_overlay, draw_regions, observe, read_image

    if overlay is not None:
        _check_output(overlay, (".png", ".jpg", ".jpeg"), "the overlay")
        try:
            same = overlay.resolve() == image.resolve()
        except OSError:
            same = False
        if same:
            raise fail(f"--overlay {overlay}: is the frame being read; write the overlay to another file")
    try:
        frame = read_image(image)
    except ValueError as exc:
        raise fail(str(exc))
    try:
        seen = observe(frame, whole_target=True)
    except VisionError as exc:
        note = ""
        if overlay is not None:  # what the colour thresholds found, to see why
            try:
                _write_image(overlay, draw_regions(frame))
                note = f" (--overlay {overlay}: the colour regions vision found)"
            except VisionError:  # not a colour frame at all: nothing to draw
                pass
            except OSError as write_error:  # the vision error is the answer; the overlay's failure is told beside it
                note = f" (--overlay {overlay}: cannot write: {write_error.strerror})"
        raise fail(f"{image}: cannot read the frame: {exc}{note}", EXIT_FAILED)
    except ValueError as exc:
        raise fail(str(exc))
    if overlay is not None:
        _write_png(overlay, draw_overlay(frame, seen))
    data = seen.to_json()
    if as_json:
        print(json.dumps(data, indent=2))
        return
    for name in JOINT_NAMES:
        x, y = data[name]
        out.print(f"{name:10s} ({x:7.2f}, {y:7.2f}) px")
    t = data["target"]
    out.print(f"target     centre ({t['center'][0]:.2f}, {t['center'][1]:.2f}) px, radius {t['radius']:.2f} px")
    out.print(f"obstacles  {data['obstacle_pixels']} px")
    if overlay is not None:
        out.print(f"wrote {overlay}", markup=False, soft_wrap=True)


@app.command("eye-test")
def eye_test_command(
    scene: str = typer.Argument(..., help="A built-in scene name or a TOML file."),
    poses: int = typer.Option(2000, "--poses", min=1, help="Random collision-free poses to test."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="Seed of the poses, the servos and the camera noise."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Vision accuracy against the lab's ground truth, camera noise on."""
    from handeye.grading.groundtruth import eye_test
    from handeye.study.rig import Rig

    loaded = _load_scene(scene)
    try:
        result = eye_test(loaded, Rig().robot(loaded, seed=seed), poses=poses, seed=seed)
    except ValueError as exc:
        raise fail(str(exc))
    if as_json:
        print(json.dumps(result.to_json(), indent=2))
        return
    t = Table("poses", "median error \\[px]", "p99 error \\[px]", "max \\[px]", "misnamed", "unreadable")
    t.add_row(str(result.poses), f"{result.median_error_px:.3f}", f"{result.p99_error_px:.3f}", f"{result.max_error_px:.3f}", str(result.misnamed), str(result.unreadable))
    out.print(t)


@figure_app.command("distortion")
def figure_distortion(
    output: Path = typer.Option(..., "-o", "--output", help="The figure to write: a .png, .pdf or .svg file."),
    scene: str = typer.Option("problem1", "--scene", help="The scene naming the arm and camera."),
    repeats: int = typer.Option(3, "--repeats", min=1, help="Sweeps of the look-up table the figure is drawn from (as calibrate's)."),
) -> None:
    """The paper's Figure 8: the finger's imaged length over the workspace against its average."""
    output = _check_output(output, (".png", ".pdf", ".svg"), "the figure")  # before the table, which may take a sweep
    from handeye.presentation.figures import distortion_figure
    from handeye.study.rig import Rig

    loaded = _load_scene(scene)
    table, _, _ = _table(loaded, repeats)
    bench = Rig().robot(loaded.cleared(), seed=0)
    bench.reset(loaded.initial)
    try:
        stats = distortion_figure(table, bench.capture(), output)
    except OSError as exc:
        raise fail(f"{output}: cannot write: {exc.strerror or exc}", EXIT_FAILED)
    out.print(f"wrote {output}: finger {stats['shortest_px']:.1f} to {stats['longest_px']:.1f} px, average {stats['average_px']:.1f} px ({100 * stats['spread']:.0f}% spread)", markup=False, soft_wrap=True)


def _prepare(scene: str, kinematics: str, table: Optional[Path], quiet: bool, rig=None):
    """The simulated world of a scene (photographed by ``rig``, the lab's by default); a missing table is built first, with its progress bar."""
    from handeye.lab.scene import SceneError
    from handeye.study.worlds import SceneSetupError, SceneUnreadableError, prepare

    bar, update = _progress("calibrating (no cached table)")
    started = [False]

    def progress(done, total):
        if not started[0]:
            started[0] = True
            bar.start()
        update(done, total)

    log = (lambda m: None) if quiet else (lambda m: err.print(m, highlight=False))
    try:
        return prepare(scene, kinematics=kinematics, table_path=table, progress=progress, log=log, **({} if rig is None else {"rig": rig}))
    except SceneUnreadableError as exc:  # a usable image vision cannot read: the work failed, as in `see`
        raise fail(str(exc), EXIT_FAILED)
    except (SceneError, SceneSetupError) as exc:
        raise fail(str(exc))
    finally:
        if started[0]:
            bar.stop()


def _read_program(program: str):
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


SEMANTICS_HELP = "The paper's ambiguous readings: a variant (default, v0.1, termination=move, ...) or readings KEY=VALUE joined by commas (docs/semantics.md, 'Readings')."


def _semantics(text: str, fitness: str | None = None, population: int = 0):
    from dataclasses import replace as _replace

    from handeye.gp.operators import check_initial_sizes
    from handeye.semantics import SemanticsError, parse_semantics

    try:
        semantics = parse_semantics(text)
        check_initial_sizes(*semantics.initial_sizes, population)
        return _replace(semantics, fitness=fitness) if fitness is not None else semantics
    except (SemanticsError, ValueError) as exc:
        raise fail(f"--semantics: {exc}")


def _perturbation(robust: bool, episodes: int, slip: float, margin: float, noise: float, reach_margin: float, ranking: str = "solved", exact_generations: int = 0):
    from handeye.simulator.perturb import Perturbation

    if not robust:
        return None
    try:
        return Perturbation(episodes=episodes, slip=slip, margin=margin, distance_noise=noise, reach_margin=reach_margin, ranking=ranking, exact_generations=exact_generations)
    except ValueError as exc:
        raise fail(f"--robust: {exc}")


ROBUST_OPTIONS = ("episodes", "slip", "margin", "noise", "reach_margin", "ranking", "exact_generations")


def _gp_config(population: int, generations: int):
    """``--population`` and ``--generations`` as a GPConfig of the paper's proportions (the paper's own at 400)."""
    from handeye.gp.evolve import GPConfig

    try:
        config = GPConfig() if population == 400 else GPConfig.scaled(population)
        return GPConfig(**{**config.__dict__, "generations": generations})
    except ValueError as exc:
        raise fail(str(exc))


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


def _default_program_path(ctx: typer.Context, prepared, seed: int) -> Path:
    """evolved/SCENE-seedN-DIGEST.sexp: DIGEST hashes the world (made from the scene's image, the table and the
    kinematics) and every option of the command but -o and --json (population, generations, fitness, the robust
    options, and any option added later), so that runs differing in any of them keep their own files, and the
    same run writes the same file."""
    import hashlib

    options = {k: v for k, v in ctx.params.items() if k not in ("output", "as_json")}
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


@app.command("evolve")
def evolve_command(
    ctx: typer.Context,
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or a picture (PNG/JPEG) of the arm among obstacles and target."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="The run's seed: the same seed gives the same run."),
    population: int = typer.Option(400, "--population", min=10, max=100_000, help="Programs per generation (the paper's proportions are kept), at most 100,000."),
    generations: int = typer.Option(10, "--generations", min=1),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table (learned look-up table) or model (fitted mathematical model)."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file (default: the cached table of the lab's arm and camera)."),
    fitness: Fitness = typer.Option("text", "--fitness", help="text (the cost as the paper's text reads it) or printed (as the paper prints it)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Where to save the best program (default: evolved/SCENE-seedN-DIGEST.sexp, DIGEST a short hash of every setting of the run: the scene's image, the table and every option but -o and --json; a run with other settings never overwrites it). Checked before the run; on Ctrl-C the best program so far is saved there."),
    robust: bool = typer.Option(False, "--robust", help="Robust evolution: every program run on perturbed episodes (start, collision margin, slips, vision noise); solved only if it reaches in all."),
    episodes: int = typer.Option(16, "--episodes", min=1, max=1000, help="With --robust: episodes per program and generation, at most 1,000 (each holds its own world's flags)."),
    slip: float = typer.Option(0.05, "--slip", help="With --robust: probability that an accepted step does not happen."),
    margin: float = typer.Option(2.0, "--margin", help="With --robust: largest collision margin [px], drawn per episode."),
    noise: float = typer.Option(0.3, "--noise", help="With --robust: sd of the distance reading's noise [px]."),
    reach_margin: float = typer.Option(1.0, "--reach-margin", help="With --robust: the target counts as reached only this far inside its rim [px] (run such programs on the robot with the same --reach-margin)."),
    ranking: str = typer.Option("solved", "--ranking", help="With --robust: solved (rank by episodes solved, then mean cost) or cost (by mean cost alone, the first rule)."),
    exact_generations: int = typer.Option(0, "--exact-generations", min=0, help="With --robust: the first N generations are the paper's exact run (a paper-style start), the rest on episodes."),
    pool_file: Optional[Path] = typer.Option(None, "--pool", help="With --robust: a seeded start's pool, a text file of programs, one S-expression a line (e.g. the solutions of paper-style runs; blank lines and lines starting with # skipped)."),
    pool_draws: int = typer.Option(0, "--pool-draws", min=0, help="With --pool: programs drawn from the pool by the run's seed into the first generation on episodes, in place of its last ones."),
    semantics_text: str = typer.Option("default", "--semantics", help=SEMANTICS_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    rig_spec: Optional[str] = typer.Option(None, "--rig", help="Photograph the bench of a real arm (its rig file, or replay:recording.npz) instead of the lab's; SCENE is then the bench's label (or a picture)."),
) -> None:
    """Evolve robot programs by genetic programming in the simulator (paper, section 5; --robust: beyond it)."""
    from handeye.gp.evolve import evolve
    from handeye.gp.fitness import FORMULAS
    from handeye.program import to_sexpr
    from handeye.simulator.execute import Simulator

    if fitness not in FORMULAS:
        raise fail(f"--fitness must be one of {', '.join(FORMULAS)}, got {fitness!r}")
    config = _gp_config(population, generations)
    semantics = _semantics(semantics_text, fitness, config.population)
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
        _check_output(output, what="the program file")  # before the run, not after it
    if rig_spec is not None:
        with rig_session(rig_spec, quiet=as_json) as real:
            prepared = _prepare(scene, kinematics, table, as_json, rig=real)
    else:
        prepared = _prepare(scene, kinematics, table, as_json)
    path = output or _default_program_path(ctx, prepared, seed)
    if output is None:
        _check_output(path, what="the program file")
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


@app.command("run")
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
    semantics = _semantics(semantics_text)
    prepared = _prepare(scene, kinematics, table, as_json)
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


@app.command("show")
def show_command(
    program: str = typer.Argument(..., help="A program file (.sexp) or an S-expression."),
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or (without --robot) a picture."),
    robot: bool = typer.Option(False, "--robot", help="Run the program on the lab's robot (vision in the loop) and film its camera, instead of the simulator."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="The GIF to write (default: SCENE-sim.gif or SCENE-robot.gif)."),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table or model (the simulator's kinematics)."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="The robot's seed (servo errors and camera noise)."),
    fps: float = typer.Option(12.0, "--fps", min=1.0, max=50.0, help="Frames per second."),
    scale: int = typer.Option(2, "--scale", min=1, max=4, help="Enlarge the camera image this many times."),
    reach_margin: float = typer.Option(0.0, "--reach-margin", min=0.0, help="With --robot: the target counts as reached only when the fingertip is seen this far inside its rim [px] (the rule of `evolve --robust --reach-margin`)."),
    semantics_text: str = typer.Option("default", "--semantics", help=SEMANTICS_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    rig_spec: Optional[str] = typer.Option(None, "--rig", help="With --robot: run on a real arm (its rig file, or replay:recording.npz) instead of the lab's; SCENE is then the bench's label."),
) -> None:
    """Write an animated GIF of one program's run, in the simulator or on the robot, for slides and papers."""
    import cv2

    from handeye.presentation import playback
    from handeye.study.worlds import is_image

    code = _read_program(program)
    semantics = _semantics(semantics_text)
    if robot and is_image(scene):
        raise fail(f"{scene}: --robot needs a built-in scene or a TOML scene for the lab's robot, not a picture")
    name = _file_stem(Path(scene).stem if (scene.endswith(".toml") or is_image(scene)) else scene)
    path = _check_output(output or Path(f"{name}-{'robot' if robot else 'sim'}.gif"), (".gif",), "the animation")  # before the run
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
                loaded = _load_scene(scene)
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
        prepared = _prepare(scene, kinematics, table, as_json)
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


def _open_results(out_dir: Path):
    from handeye.study.database import DatabaseError, Results

    _check_folder(out_dir)
    try:
        return Results(out_dir / "results.sqlite")
    except DatabaseError as exc:
        raise fail(str(exc))


@app.command("experiment")
def experiment_command(
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or a picture."),
    runs: int = typer.Option(20, "--runs", min=1, help="Seeded GP runs."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="Run k is seeded by (seed, k)."),
    workers: int = typer.Option(2, "--workers", min=1, help="Worker processes (the results do not depend on it)."),
    out_dir: Path = typer.Option(Path("results"), "--out", help="Folder of the results database; an interrupted experiment started again on it goes on where it stopped."),
    population: int = typer.Option(400, "--population", min=10, max=100_000, help="Programs per generation, at most 100,000."),
    generations: int = typer.Option(10, "--generations", min=1),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table or model."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file."),
    dask: Optional[str] = typer.Option(None, "--dask", help="Send the runs to an existing Dask cluster (scheduler address, e.g. tcp://host:8786)."),
    random_search: bool = typer.Option(False, "--random-search", help="Random search at GP's cost instead of GP: population x generations fresh programs per run from generation 0's generator, counted in blocks of the population."),
    semantics_text: str = typer.Option("default", "--semantics", help=SEMANTICS_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """N seeded GP runs of one scene (or random search at GP's cost) and Koza's statistics over them (paper, section 6)."""
    from handeye.study.experiment import Interrupted, run_experiment, summarise
    from handeye.study.worlds import scene_key

    config = _gp_config(population, generations)
    semantics = _semantics(semantics_text, population=config.population)
    _check_dask(dask)
    method = "random" if random_search else "gp"
    results = _open_results(out_dir)
    prepared = _prepare(scene, kinematics, table, as_json)
    bar, update = _progress(f"{prepared.name}: {'random search' if random_search else 'GP'} runs")
    from handeye.study.database import DatabaseError

    try:
        with bar:
            records = run_experiment(prepared.world, results, f"{prepared.name}/{kinematics}" + ("/random" if random_search else ""), scene_key(scene), runs=runs, seed=seed, config=config, workers=workers, progress=update, dask=dask, semantics=semantics, method=method)
    except Interrupted as exc:
        raise _interrupted(exc, as_json)
    except DatabaseError as exc:
        raise fail(str(exc))
    except OSError as exc:
        raise fail(f"--dask {dask}: cannot reach the scheduler: {exc}", EXIT_FAILED)
    finally:
        results.close()
    summary = summarise(records, config) | {"method": method, "semantics": semantics.to_json()}
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    _print_summary(prepared.name, summary)
    out.print(f"results in {out_dir / 'results.sqlite'}", markup=False, soft_wrap=True)


def _print_summary(scene: str, summary: dict) -> None:
    """An experiment's summary (:func:`handeye.study.experiment.summarise`) for people: its efforts and P(M, i)."""
    if not summary.get("runs"):
        out.print(f"{scene}: no runs yet", markup=False)
        return
    e = summary["effort"]
    t = Table("scene", "runs", "solved", "effort (paper: R*M*i)", "effort (Koza: R*M*(i+1))", "95% interval (Wilson, Koza)")
    koza = e["koza"]
    wilson = koza.get("wilson") or {}
    effort = lambda v: "none (no run solved)" if v is None else str(v)  # noqa: E731  (the JSON keeps null)
    interval = "-" if wilson.get("effort_lower") is None else f"{wilson['effort_lower']} to {'unbounded' if wilson.get('effort_upper') is None else wilson['effort_upper']}"
    t.add_row(scene, str(summary["runs"]), str(summary["solved"]), effort(e["paper"]["effort"]), effort(koza["effort"]), interval)
    out.print(t)
    out.print("P(M,i): " + " ".join(f"{p:.2f}" for p in summary["p_success"]))


@app.command("plan")
def plan_command(
    scene: str = typer.Argument(..., help="A built-in scene, a TOML file, or a picture."),
    method: Method = typer.Option("bfs", "--method", help="bfs (the optimum on the 5-degree lattice), rrtconnect or prm (OMPL, continuous joint space)."),
    kinematics: Kinematics = typer.Option("table", "--kinematics", help="table or model."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file."),
    time_limit: float = typer.Option(5.0, "--time-limit", min=0.001, max=86400.0, help="The sampling planners' budget [s], at most a day."),
    seed: int = typer.Option(1, "--seed", min=1, max=SEED_MAX, help="OMPL's random seed (the sampling planners)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """A planning baseline in the simulator: the shortest lattice path, or RRT-Connect / PRM. Exits 1 when no path is found (the JSON says "found": false)."""
    from handeye.planning import METHODS
    from handeye.planning.scenes import plan_scene

    if method not in METHODS:
        raise fail(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    prepared = _prepare(scene, kinematics, table, as_json)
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


@app.command("reproduce")
def reproduce_command(
    out_dir: Path = typer.Option(Path("report"), "--out", help="Folder for report.html, results.json, the figures and the results database."),
    workers: int = typer.Option(2, "--workers", min=1, help="Worker processes (the results do not depend on it)."),
    runs_scale: float = typer.Option(1.0, "--runs-scale", min=0.01, help="Multiply the paper's run counts (20, 20, 40)."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="The base seed of the GP runs, robot trials and studies."),
    dask: Optional[str] = typer.Option(None, "--dask", help="Send the GP runs to an existing Dask cluster (scheduler address)."),
    paper_only: bool = typer.Option(False, "--paper-only", help="Only the paper: skip robust evolution, online learning and the planners."),
    episodes: int = typer.Option(16, "--episodes", min=1, max=1000, help="Robust evolution: episodes per program and generation, at most 1,000."),
    trials: int = typer.Option(50, "--trials", min=1, help="Robot trials from perturbed starts per program."),
    robust_trials: Optional[int] = typer.Option(None, "--robust-trials", min=1, help="Robot trials from perturbed starts per robust program (default: twice --trials; the first --trials of them paired with the control's)."),
    table2_trials: int = typer.Option(20, "--table2-trials", min=1, help="Table 2: robot trials per program, each on a fresh robot from the scene's start."),
    robust_programs: int = typer.Option(5, "--robust-programs", min=1, help="Programs per problem and style taken to the robot from perturbed starts."),
    online_seeds: int = typer.Option(3, "--online-seeds", min=1, help="Seeds of the online learner per problem."),
    pool_draws: int = typer.Option(100, "--pool-draws", min=0, help="Robust evolution's seeded start: programs each robust run draws from the distinct solutions of the paper-style runs at scale (0: none, a paper-style start alone)."),
    scale_runs: int = typer.Option(1000, "--scale-runs", min=1, help="Table 1 at scale: GP and random-search runs per problem under the default reading (the paper's runs are the first of them)."),
    semantics_text: str = typer.Option("default", "--semantics", help=SEMANTICS_HELP),
    ablation_file: Optional[Path] = typer.Option(None, "--ablation", help="An ablation.json of `handeye ablate` to show in the report (default: OUT/ablation.json if `ablate --out OUT` ran there)."),
    rig_spec: Optional[str] = typer.Option(None, "--rig", help="On a real arm (its rig file, or replay:recording.npz): its one bench instead of the lab's three problems; its table must be swept first (calibrate --rig)."),
) -> None:
    """Reproduce the paper end to end: table, GP runs, statistics, transfer to the robot, report; then the studies beyond it."""
    from handeye.kinematics.table import TableError
    from handeye.study.database import DatabaseError
    from handeye.study.reproduce import ReproduceError, check_folder, reproduce

    from handeye.study.experiment import Interrupted
    from handeye.study.reproduce import Beyond

    semantics = _semantics(semantics_text)
    if ablation_file is not None and not ablation_file.is_file():
        raise fail(f"--ablation {ablation_file}: no such file (an ablation.json written by `handeye ablate`)")
    _check_dask(dask)
    try:
        check_folder(out_dir)
        beyond = None if paper_only else Beyond(perturbation=replace(Beyond().perturbation, episodes=episodes), trials=trials, robust_trials=robust_trials, programs=robust_programs, online_seeds=online_seeds, pool_draws=pool_draws)
    except (ReproduceError, ValueError) as exc:
        raise fail(str(exc))
    _open_results(out_dir).close()
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description:36s}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=err) as bar:
        factory = _stage_bars(bar)
        try:
            options = dict(seed=seed, runs_scale=runs_scale, workers=workers, dask=dask, status=lambda m: bar.console.print(m, highlight=False), progress_factory=factory, beyond=beyond,
                           scale_runs=scale_runs, semantics=semantics, ablation_path=ablation_file, table2_trials=table2_trials)
            if rig_spec is not None:
                with rig_session(rig_spec) as real:
                    results = reproduce(out_dir, rig=real, problems=(real.name,), **options)
            else:
                results = reproduce(out_dir, **options)
        except Interrupted as exc:
            raise _interrupted(exc)
        except (DatabaseError, TableError, ReproduceError) as exc:
            raise fail(str(exc))
        except OSError as exc:
            raise fail(f"--dask {dask}: cannot reach the scheduler: {exc}", EXIT_FAILED)
    from handeye.presentation.report import tables

    table1, table2 = tables(results)
    from rich import box

    t = Table(title="ours (the paper's)", box=box.SIMPLE, padding=(0, 1))
    for heading in ("problem", "solved", "effort", "size", "robot, table: reliable (trials)", "robot, model: reliable (trials)"):
        t.add_column(heading, no_wrap=True)
    for a, b in zip(table1, table2):
        pct = lambda v: "-" if v is None else f"{v:.0%}"
        t.add_row(a["problem"], f"{a['solved']}/{a['runs']}", f"{'-' if a['effort_koza'] is None else a['effort_koza']} ({a['paper_effort']})", f"{a['size']:.0f} ({a['paper_size']})" if a["size"] else "-",
                  f"{pct(b['table'])} ({pct(b['table_trial_rate'])}; paper {pct(b['paper'])})", f"{pct(b['model'])} ({pct(b['model_trial_rate'])}; [15] {pct(b['paper_ref15'])})")
    out.print(t)
    for finding in results["findings"]:
        out.print("- " + finding, highlight=False)
    out.print(f"report: {out_dir / 'report.html'} ({results['seconds']:.0f} s)", markup=False, soft_wrap=True)


def _effort_text(value) -> str:
    return "-" if value is None else f"{value:,}"


@app.command("results")
def results_command(
    out_dir: Path = typer.Argument(..., help="A results folder (holding results.sqlite)."),
    experiment: Optional[int] = typer.Option(None, "--experiment", min=1, max=SEED_MAX, help="One experiment's summary, as `experiment --json` gives it."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """The experiments in a results database: scene, settings digest, seed, runs, solved, effort."""
    from handeye.gp.evolve import GPConfig
    from handeye.study.database import DatabaseError, Results
    from handeye.semantics import Semantics, SemanticsError
    from handeye.study.experiment import summarise

    path = out_dir / "results.sqlite" if out_dir.is_dir() else out_dir
    if not path.is_file():
        raise fail(f"{out_dir}: no results database there (expected {path if out_dir.is_dir() else out_dir / 'results.sqlite'})")
    try:
        db = Results(path, read_only=True)  # listing changes nothing in the file
    except DatabaseError as exc:
        raise fail(str(exc))

    def settings(e: dict) -> tuple[GPConfig, str]:
        """The experiment's configuration and its semantics' label; a row this version did not write is refused by name."""
        try:
            return GPConfig(**e["config"]), Semantics.from_json(e["semantics"]).label()
        except (TypeError, ValueError, KeyError, SemanticsError) as exc:
            raise DatabaseError(f"{path}: experiment {e['id']}: its settings are not what this version wrote ({exc}); the database is damaged") from None

    try:
        listing = db.experiments()
        if experiment is not None:
            info = db.experiment_info(experiment)
            if info is None:
                raise fail(f"--experiment {experiment}: no such experiment in {path} (ids: {', '.join(str(e['id']) for e in listing) or 'none'})")
            config, _ = settings(info)
            records = db.runs(experiment)
            summary = (summarise(records, config) if records else {"runs": 0}) | {k: info[k] for k in ("id", "name", "scene", "kinematics", "method", "seed", "digest", "semantics", "perturbation", "config")}
            if as_json:
                print(json.dumps(summary, indent=2))
            else:
                out.print(f"experiment {info['id']}: {info['name']}, {info['method']}, seed {info['seed']}, settings {info['digest'][:10]}", markup=False, soft_wrap=True)
                _print_summary(str(info["scene"]), summary)
            return
        rows = []
        for e in listing:
            config, label = settings(e)
            effort = summarise(db.runs(e["id"], generations=False), config)["effort"]["koza"]["effort"] if e["runs"] else None
            rows.append({k: e[k] for k in ("id", "name", "scene", "kinematics", "method", "seed", "runs", "solved", "digest")} | {"semantics": e["semantics"], "effort": effort, "label": label})
    except DatabaseError as exc:
        raise fail(str(exc))
    finally:
        db.close()
    if as_json:
        print(json.dumps({"database": str(path), "experiments": [{k: v for k, v in r.items() if k != "label"} for r in rows]}, indent=2))
        return
    t = Table("id", "name", "method", "semantics", "seed", "runs", "solved", "effort (Koza)", "settings")
    for r in rows:
        t.add_row(str(r["id"]), r["name"], r["method"], r["label"], str(r["seed"]), str(r["runs"]), str(r["solved"]), _effort_text(r["effort"]), r["digest"][:10])
    out.print(t)


@app.command("ablate")
def ablate_command(
    scenes: Optional[list[str]] = typer.Argument(None, help="Scenes (default: the three problems)."),
    runs: int = typer.Option(1000, "--runs", min=1, help="Runs of GP and of random search per variant and problem."),
    workers: int = typer.Option(2, "--workers", min=1, help="Worker processes (the results do not depend on it)."),
    seed: int = typer.Option(0, "--seed", min=0, max=SEED_MAX, help="Run k is seeded by (seed, k)."),
    out_dir: Path = typer.Option(Path("ablation"), "--out", help="Folder of the results database and ablation.json; started again on it, the ablation goes on where it stopped."),
    variant_names: Optional[list[str]] = typer.Option(None, "--variant", help="Only these variants (repeatable; default all: default, each reading flipped, v0.1)."),
    table: Optional[Path] = typer.Option(None, "--table", help="A look-up table file."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """The paper's ambiguous readings measured at scale: P(M,0), effort with intervals, random search, sizes, and the paper's ordering, per variant."""
    from handeye.semantics import VARIANTS, SemanticsError, variant
    from handeye.study import ablation
    from handeye.study.database import DatabaseError
    from handeye.study.experiment import Interrupted

    if out_dir.exists() and not out_dir.is_dir():
        raise fail(f"{out_dir}: is a file, not a folder")
    try:
        chosen = {n: variant(n) for n in variant_names} if variant_names else dict(VARIANTS)
    except SemanticsError as exc:
        raise fail(f"--variant: {exc}")
    names = scenes or ["problem1", "problem2", "problem3"]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise fail(f"the scene {repeated[0]} is given twice: each scene is ablated once")
    results = _open_results(out_dir)
    worlds = {}
    for name in names:
        prepared = _prepare(name, "table", table, as_json)
        if prepared.name in worlds:  # two files of one scene name: their results would go under one name
            raise fail(f"{name}: its scene is named {prepared.name!r}, as another scene given is; give scenes of distinct names")
        worlds[prepared.name] = prepared.world
    factory = None
    if not as_json:
        def factory(description):
            bar, update = _progress(description)
            return _BarUpdate(bar, update)
    try:
        data = ablation.ablate(worlds, results, runs=runs, seed=seed, workers=workers, variants=chosen, progress_factory=factory,
                               status=(lambda m: None) if as_json else (lambda m: err.print(m, highlight=False)))
    except Interrupted as exc:
        raise _interrupted(exc, as_json)
    except DatabaseError as exc:
        raise fail(str(exc))
    finally:
        results.close()
    ablation.write(out_dir / "ablation.json", data)
    if as_json:
        print(json.dumps(data, indent=2))
        return
    t = Table("variant", "problem", "solved", "P(M,0)", "effort (Koza)", "95% (bootstrap)", "random search", "GP / random", "size")
    for v in data["variants"]:
        for p, d in v["problems"].items():
            ci = d["effort_ci"]["bootstrap"]
            ratio = "-" if d["effort_ratio"] is None else f"{d['effort_ratio']:.2f}"
            t.add_row(v["name"], p, f"{d['solved']}/{d['runs']}", f"{d['p0']:.3f}", _effort_text(d["effort"]), f"{_effort_text(ci[0])} to {_effort_text(ci[1])}", _effort_text(d["random_effort"]), ratio, "-" if d["size"] is None else f"{d['size']:.0f}")
    out.print(t)
    for v in data["variants"]:
        if v["order"]:
            out.print(f"{v['name']}: the paper's ordering E(P2) < E(P1) < E(P3): {v['order']['verdict']} (bootstrap probability {v['p_order']:.3f})")
    out.print(f"{data['seconds']:.0f} s; {out_dir / 'ablation.json'}, {out_dir / 'results.sqlite'}")


@app.command("report")
def report_command(
    results_file: Path = typer.Argument(..., help="A results.json written by `handeye reproduce`."),
    markdown: bool = typer.Option(False, "--markdown", help="Print the README's figure tables as Markdown, each between its markers."),
    update: Optional[Path] = typer.Option(None, "--update", help="Rewrite the marked figure blocks of this README from RESULTS instead of printing them."),
) -> None:
    """The README's figure tables from a results file (the figures the README shows, printed from data)."""
    from handeye.presentation import markdown as md

    if not markdown and update is None:
        raise fail("say --markdown (print the tables) or --update README.md (rewrite its marked blocks)")
    if markdown and update is not None:
        raise fail("--markdown prints the tables, --update rewrites a README's: give one of them")
    try:
        data = json.loads(results_file.read_text(encoding="utf-8"))
        blocks = md.blocks(data)
    except OSError as exc:
        raise fail(f"{results_file}: cannot read: {exc.strerror or exc}")
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise fail(f"{results_file}: not a results.json of `handeye reproduce` ({type(exc).__name__}: {exc})")
    if update is not None:
        try:
            text = update.read_text(encoding="utf-8")
        except OSError as exc:
            raise fail(f"{update}: cannot read: {exc.strerror or exc}")
        except UnicodeDecodeError as exc:
            raise fail(f"{update}: is not a UTF-8 text file (byte {exc.start}); --update takes a README in Markdown")
        found = md.readme_blocks(text)
        unclosed = md.unclosed_blocks(text)
        if unclosed:
            raise fail(f"{update}: the marker <!-- figures:{unclosed[0]} --> has no <!-- /figures:{unclosed[0]} --> after it; nothing was changed")
        if not found:
            raise fail(f"{update}: holds no figure markers (<!-- figures:NAME --> ... <!-- /figures:NAME -->); nothing was changed")
        missing = sorted(set(blocks) - set(found))
        from handeye.files import write_atomic

        write_atomic(update, md.update_readme(text, data).encode())
        out.print(f"updated {update}" + (f"; blocks it has no markers for: {', '.join(missing)}" if missing else ""))
        return
    print(md.render(data), end="")


class _BarUpdate:
    """A progress callback that starts and stops its bar (one bar per experiment)."""

    def __init__(self, bar, update):
        self.bar, self.update, self.started = bar, update, False

    def __call__(self, done: int, total: int) -> None:
        if not self.started:
            self.started = True
            self.bar.start()
        self.update(done, total)
        if done >= total:
            self.bar.stop()


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        err.print("interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
