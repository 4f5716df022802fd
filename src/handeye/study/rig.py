"""The set-up: which robot the system is given, and its cached look-up table.

This is the one place where the system is handed a robot: the lab's
:class:`LabRobot` (:class:`Rig`), or a real arm and webcam described by a rig
file (:class:`RealRig`, a :class:`handeye.rig.robot.RigRobot`); from here on
it sees only the :class:`handeye.robot.Robot` interface.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from handeye.kinematics.table import LookupTable, cached_path, calibrate, load_cached
from handeye.lab.arm import ServoParams
from handeye.lab.camera import CameraParams
from handeye.lab.robot import LabRobot, rig_description
from handeye.lab.scene import Scene, load_scene
from handeye.robot import STEP_DEGREES


@dataclass(frozen=True)
class Rig:
    """An arm and camera: how to get a robot for a scene, and what they are."""

    camera: CameraParams = CameraParams()
    servo: ServoParams = ServoParams()

    ground_truth = True  # the lab knows where its arm really is; a real rig does not
    max_workers = None  # identical simulated arms can share a sweep
    vision = None  # the lab's vision thresholds

    def scene(self, spec: str) -> Scene:
        """The scene a name or file names (the lab builds it as the file says)."""
        return load_scene(spec)

    def photograph(self, scene: Scene):
        """(camera image, commanded pose) of the scene with the arm at its initial pose (the lab's robot of seed 0)."""
        robot = self.robot(scene, seed=0)
        return robot.capture(), robot.commanded

    def robot(self, scene: Scene, seed=0) -> LabRobot:
        return LabRobot(scene, self.camera, self.servo, seed=seed)

    def factory(self, scene: Scene) -> Callable[..., LabRobot]:
        """A picklable ``make_robot(seed=...)`` for worker processes."""
        return functools.partial(LabRobot, scene, self.camera, self.servo)

    def description(self, scene: Scene) -> dict:
        """The arm and camera, and a digest of the code that sweeps and reads them (a cache key)."""
        from handeye import vision
        from handeye.files import code_digest
        from handeye.kinematics import table
        from handeye.lab import arm, camera, robot, world

        return rig_description(scene, self.camera, self.servo) | {"code": code_digest(arm, camera, robot, world, vision, table)}


def table_for(
    scene: Scene,
    rig: Rig = Rig(),
    *,
    repeats: int = 3,
    workers: int = 2,
    seed: int = 0,
    output: Path | None = None,
    rebuild: bool = False,
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] = lambda message: None,
    approach: str = "reset",
) -> tuple[LookupTable, Path, bool]:
    """The look-up table of the scene's arm and camera, from the cache or swept
    anew in the empty workspace (``approach``: :func:`handeye.kinematics.table.calibrate`'s).
    Returns (table, cache path, built now)."""
    bench = scene.cleared()
    if rig.max_workers is not None:
        workers = min(workers, rig.max_workers)  # a real rig is one arm
    description = rig.description(bench)
    if approach != "reset":  # the sweep is part of the table's identity (the default's key stays what it was)
        description = {**description, "sweep_approach": approach}
    path = cached_path(description, scene.arm.ranges, STEP_DEGREES, repeats)
    table, why = (None, "rebuild asked for") if rebuild else load_cached(path, description, scene.arm.ranges, STEP_DEGREES, repeats)
    built = table is None
    if built:
        log(f"calibrating: {why}; sweeping every joint combination {repeats} times in the empty workspace")
        table = calibrate(rig.factory(bench), scene.arm.ranges, repeats=repeats, seed=seed, workers=workers, rig=description, progress=progress, approach=approach)
        table.save(path)
    else:
        log(f"look-up table {why}: {path}")
    if output is not None and Path(output).resolve() != path.resolve():
        table.save(output)
    return table, path, built


# -- a real rig -----------------------------------------------------------------------
@dataclass(frozen=True)
class BenchArm:
    ranges: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Bench:
    """A real rig's bench as the system knows it: a name, where every run starts, the joint ranges.
    The target and the obstacles are what the camera sees (paper, section 4); nothing else is known."""

    name: str
    initial: tuple[float, float, float]
    arm: BenchArm
    source: str = "<rig>"
    obstacles: tuple = ()

    def cleared(self) -> "Bench":
        """The bench for a sweep: on a real rig the person at the bench clears it (the command says so)."""
        return self


class RealRig:
    """A real arm, servo controller and webcam by a rig file (or a recorded session of one).

    ``robot(scene, seed)`` hands out the one arm (opened on first use, then
    reset to the initial pose); ``factory`` gives it to the sweep where it
    stands. Seeds mean nothing to a real arm. Use it as a context manager, or
    :meth:`close` it: that releases the servos. A sweep (no cached table) is
    refused unless ``calibrating`` (``handeye calibrate --rig``), because it
    needs the bench cleared and hours of moves.
    """

    ground_truth = False
    max_workers = 1

    def __init__(self, rigfile, *, recording=None, calibrating: bool = False, log: Callable[[str], None] = lambda message: None):
        self.rigfile = rigfile
        self.recording = recording  # a handeye.rig.record.Recording to replay, or None for the real rig
        self.calibrating = calibrating
        self.log = log
        self._robot = None
        self._photo = None

    @property
    def vision(self):
        return self.rigfile.vision

    @property
    def name(self) -> str:
        return self.rigfile.name

    def scene(self, spec: str | None = None) -> Bench:
        """The bench, named ``spec`` (a label for the results; the rig file's ``[scene] name`` by default)."""
        return Bench(name=spec or self.rigfile.name, initial=tuple(float(a) for a in self.rigfile.initial), arm=BenchArm(self.rigfile.ranges), source=self.rigfile.source)

    def _open(self):
        if self._robot is None:
            from handeye.rig.record import open_io
            from handeye.rig.robot import RigRobot

            link, source, sleep, clock = open_io(self.rigfile, self.recording)
            self._robot = RigRobot(self.rigfile, link=link, source=source, sleep=sleep, clock=clock, log=self.log)
        return self._robot

    def robot(self, scene=None, seed=0):
        """The arm, at the initial pose."""
        robot = self._open()
        robot.reset(tuple(float(a) for a in self.rigfile.initial))
        return robot

    def photograph(self, scene=None):
        """(camera image, commanded pose) of the bench at the initial pose: taken once a session, so that every
        world made in it (table and model kinematics, a report's figures) is made from the same picture."""
        if self._photo is None:
            robot = self.robot(scene)
            self._photo = (robot.capture(), robot.commanded)
        return self._photo

    def factory(self, scene=None) -> Callable[..., object]:
        """``make_robot(seed=...)`` for the sweep: the one arm, where it stands."""
        if not self.calibrating:
            from handeye.rig.errors import RigError

            raise RigError(f"no look-up table is cached for the arm and camera of {self.rigfile.source}: sweep it first, with the bench cleared "
                           f"(the target may stay): handeye calibrate --rig {self.rigfile.source}")
        return lambda seed=None: self._open()

    def description(self, scene=None) -> dict:
        """The arm and camera (a cache key): the rig file's wiring, calibration, frame size and vision thresholds."""
        return self.rigfile.description()

    def close(self) -> None:
        """Release the servos, close the port and the camera."""
        if self._robot is not None:
            self._robot.close()
            self._robot = None

    def emergency_stop(self, reason: str) -> None:
        if self._robot is not None:
            self._robot.emergency_stop(reason)

    def __enter__(self) -> "RealRig":
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if exc is not None:
            self.emergency_stop(f"{kind.__name__}: {exc}")
        self.close()


def open_rig(spec: str, *, calibrating: bool = False, log: Callable[[str], None] = lambda message: None) -> RealRig:
    """A real rig by its rig file, or ``replay:recording.npz`` for a recorded session
    (:class:`handeye.rig.errors.RigFileError` for a file that cannot be used)."""
    from handeye.rig.config import load_rig

    if spec.startswith("replay:"):
        from handeye.rig.record import Recording

        recording = Recording(spec[len("replay:"):])
        return RealRig(recording.rig(), recording=recording, calibrating=calibrating, log=log)
    return RealRig(load_rig(spec), calibrating=calibrating, log=log)
