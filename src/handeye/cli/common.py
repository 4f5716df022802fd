"""What every command shares: output and errors (one line on stderr, exit 2 for bad input, 1 for failed work),
the checks of paths and options made before any work, progress bars, and the world a scene or picture makes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal, Optional

import typer
from rich.console import Console



out = Console()


err = Console(stderr=True)


EXIT_FAILED = 1


EXIT_BAD_INPUT = 2


# the choices of --kinematics, --fitness and --method, checked by click before any work and listed in --help
# (the same as handeye.study.worlds.KINEMATICS, handeye.gp.fitness.FORMULAS and handeye.planning.METHODS, which a test holds equal;
# written out here because the command line imports those modules only when a command runs)
Kinematics = Literal["table", "model"]


#: the largest --seed: what SQLite's integers and OMPL's seed hold (2**63 - 1)
SEED_MAX = 2**63 - 1


#: the largest distance in pixels an option takes (a collision or reach margin, a noise's sd): the longest side of a
#: frame vision reads (handeye.vision.MAX_FRAME_SIDE, which a test holds equal); more than the lab camera's whole
#: 320 x 240 frame and any real camera's, so no margin or noise of a real run is refused
PIXELS_MAX = 8192.0


def _finite(value):
    """NaN and infinities refused by name, before an option's range is checked (NaN fails every comparison,
    so its range's message, "at most 86400", was wrong for it)."""
    from pydantic_core import PydanticCustomError

    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        return value  # not a number at all: the float type's own message
    if math.isnan(number):
        raise PydanticCustomError("not_a_number", "{value} is not a number", {"value": str(value)})
    if math.isinf(number):
        raise PydanticCustomError("not_finite", "{value} is not finite: give a finite number", {"value": str(value)})
    return value


class _FiniteCheck:
    """Typer validates an option's value with pydantic: this runs :func:`_finite` before the type and its
    ``min=``/``max=`` (which --help still shows); pydantic is imported only when a command's options are built."""

    def __get_pydantic_core_schema__(self, source, handler):
        from pydantic_core import core_schema

        return core_schema.no_info_before_validator_function(_finite, handler(source))


#: the type of every float option: ``x: Finite = typer.Option(...)``; NaN is "not a number", inf "not finite"
Finite = Annotated[float, _FiniteCheck()]


def fail(message: str, code: int = EXIT_BAD_INPUT) -> "typer.Exit":
    from rich.markup import escape

    message = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)  # one visible line: control bytes as \x07
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    return typer.Exit(code)


def open_scene(name: str):
    from handeye.study.bench import SceneError, load_scene

    try:
        return load_scene(name)
    except SceneError as exc:
        raise fail(str(exc))


def check_output(path: Path, suffixes: tuple[str, ...] = (), what: str = "the output") -> Path:
    """Refuse, before any work, an output file that cannot be written."""
    from handeye.files import OutputError, check_output_file

    try:
        return check_output_file(path, suffixes, what)
    except OutputError as exc:
        raise fail(str(exc))


def check_folder(path: Path) -> Path:
    """Refuse, before any work, an output folder that cannot be written."""
    from handeye.files import OutputError, check_output_folder

    try:
        return check_output_folder(path)
    except OutputError as exc:
        raise fail(str(exc))


def progress_bar(description: str):
    """A rich progress bar on stderr and the callback that drives it."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn(), console=err, transient=False)
    task = bar.add_task(description, total=None)

    def update(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    return bar, update


def lazy_progress(description: str):
    """(progress, stop): a progress callback whose bar appears only when the work first reports, so that work with
    nothing to do (a table from the cache) shows no bar, and the stop that ends a bar that appeared."""
    bar, update = progress_bar(description)
    started = [False]

    def progress(done: int, total: int) -> None:
        if not started[0]:
            started[0] = True
            bar.start()
        update(done, total)

    def stop() -> None:
        if started[0]:
            bar.stop()

    return progress, stop


def log_for(quiet: bool):
    """A status line on stderr, or nothing when ``quiet`` (under --json)."""
    return (lambda m: None) if quiet else (lambda m: err.print(m, highlight=False))


def prepare_world(scene: str, kinematics: str, table: Optional[Path], quiet: bool, rig=None):
    """The simulated world of a scene (photographed by ``rig``, the lab's by default); a missing table is built first, with its progress bar."""
    from handeye.kinematics.table import TableError
    from handeye.study.bench import SceneError
    from handeye.study.worlds import SceneSetupError, SceneUnreadableError, prepare

    progress, stop = lazy_progress("calibrating (no cached table)")
    try:
        return prepare(scene, kinematics=kinematics, table_path=table, progress=progress, log=log_for(quiet), **({} if rig is None else {"rig": rig}))
    except SceneUnreadableError as exc:  # a usable image vision cannot read: the work failed, as in `see`
        raise fail(str(exc), EXIT_FAILED)
    except (SceneError, SceneSetupError, TableError) as exc:  # TableError: a cache folder that cannot hold the table, before any sweep
        raise fail(str(exc))
    finally:
        stop()


SEMANTICS_HELP = "The paper's ambiguous readings: a variant (default, v0.1, termination=move, ...) or readings KEY=VALUE joined by commas (docs/semantics.md, 'Readings')."


def _names_fitness(text: str) -> bool:
    """Whether the readings ``text`` name the fitness (``fitness=...``, alone or among others; the variant
    ``fitness=printed`` is one); ``default`` and ``v0.1`` keep the default's."""
    return any(part.partition("=")[0].strip().replace("-", "_") == "fitness" for part in text.split(",") if "=" in part)


def semantics_of(text: str, fitness: str | None = None, population: int = 0):
    """``--semantics`` read; ``fitness`` (``--fitness``, None when not given) sets the fitness reading, refused
    where the readings name another."""
    from dataclasses import replace as _replace

    from handeye.gp.operators import check_initial_sizes
    from handeye.semantics import SemanticsError, parse_semantics

    try:
        semantics = parse_semantics(text)
        check_initial_sizes(*semantics.initial_sizes, population)
    except (SemanticsError, ValueError) as exc:
        raise fail(f"--semantics: {exc}")
    if fitness is None or fitness == semantics.fitness:
        return semantics
    if _names_fitness(text):
        raise fail(f"--fitness {fitness} and --semantics {text.strip()}: the one asks for the fitness {fitness}, the other for {semantics.fitness}; give one of them")
    return _replace(semantics, fitness=fitness)


def gp_config(population: int, generations: int):
    """``--population`` and ``--generations`` as a GPConfig of the paper's proportions (the paper's own at 400)."""
    from handeye.gp.evolve import GPConfig

    try:
        config = GPConfig() if population == 400 else GPConfig.scaled(population)
        return GPConfig(**{**config.__dict__, "generations": generations})
    except ValueError as exc:
        raise fail(str(exc))

def write_image(path: Path, image) -> None:
    """Encode ``image`` by ``path``'s suffix and write it atomically; OSError as it comes."""
    import cv2

    from handeye.files import write_atomic

    write_atomic(path, cv2.imencode(path.suffix.lower(), image)[1].tobytes())


def write_png(path: Path, image) -> None:
    path = check_output(Path(path), (".png", ".jpg", ".jpeg"))
    try:
        write_image(path, image)
    except OSError as exc:
        raise fail(f"{path}: cannot write: {exc.strerror}")

