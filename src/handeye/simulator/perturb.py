"""Uncertainty for robust evolution (beyond the paper).

The paper, section 6: "Although the result is satisfactory, it is not robust.
The initial condition must be exactly the same as in the simulation, even a
small deviation can lead to failure." Here a program can be run on *episodes*
instead of the one exact run: each episode has its own

- start: the scene's initial pose moved by 1 to 2 lattice steps per joint
  (sign and size drawn per joint), a valid pose (in range, known, in view,
  clear of obstacles, not on the target);
- collision margin: drawn uniformly in [0, ``margin``] px; a link collides
  where its clearance is <= half its width + the margin (servo and table
  error: the table's fingertip is off by 0.84 px mean, 1.84 px p99, 2.46 px
  max, mostly the servos' backlash);
- slips: a step that the world would accept does not happen with probability
  ``slip`` (the arm stays; no PAIN, as for any uncontacted command);
- vision noise: the fingertip distance behind ``inc?`` and ``dec?`` is read
  with Gaussian noise of sd ``distance_noise`` px at the start and after each
  move;
- a reach margin: the target counts as reached only where the fingertip lies
  at least ``reach_margin`` px inside its rim (the same in every episode, and
  the rule the robot's controller then uses for these programs: a run that
  stops as soon as vision sees the fingertip on the target otherwise stops on
  the rim, where vision's sub-pixel error decides whether the real fingertip
  is in).

Slips and noise are pre-drawn per episode as streams indexed by the motion
command count (the k-th motion command of a run reads entry k), so an
episode is a fixed object and a run on it is reproducible. The interpreter is
:func:`handeye.simulator.execute.Simulator.run_episodes`. docs/semantics.md,
"Robust evolution (beyond the paper)", gives each choice beside the paper.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np

from handeye.simulator.world import COLLIDE_BIT, EDGE_SHIFT, OUT_BIT, REACHED_BIT, SEE_BIT, SimWorld

RANKINGS = ("cost", "solved")  # robust evolution's selection: by mean cost; by episodes solved, then mean cost
DEFAULT_COMMANDS = 10_000  # stream length: 100 evaluations of a program with up to 100 motion terminals


@dataclass(frozen=True)
class Perturbation:
    """How the episodes of a robust evaluation differ from the exact run.

    Defaults, and why:

    - ``episodes = 16``: sixteen starts per program and generation; with
      fresh episodes every generation a surviving elite has been tried on
      many more. Of the 64 offset combinations, 8 cover too few: the best
      solutions then hold on fewer fresh episodes (in the simulator, 0.86
      of them on problem 1 and 0.71 on problem 2, against 0.98 and 0.88).
    - ``start_steps = (1, 2)``: each joint starts 1 or 2 steps (5 to 10
      degrees) off, either way.
    - ``slip = 0.05``: the lab's servos never lose a step outright, but the
      robot does not follow the simulator step for step (a step the simulator
      accepts is refused on the robot by a graze, or taken back at the view's
      edge); one step in twenty is a rate at which a 20 to 40 step solution
      meets one or two such surprises per episode, so a program that counts
      steps blindly fails and one that senses recovers.
    - ``margin = 2.0`` px: the table's fingertip error is 0.84 px mean,
      1.84 px at the 99th percentile and 2.46 px at most; a margin drawn
      uniformly in [0, 2] px has a mean near the mean error and, over eight
      episodes, a largest draw near the 99th percentile.
    - ``distance_noise = 0.3`` px: the vision system's joint error is about
      0.12 px median and 0.37 px at the 99th percentile; 0.3 px per read
      makes a distance change under about half a pixel (a step that barely
      moves the fingertip toward or away from the target) unreliable, as it
      is on the robot.
    - ``reach_margin = 1.0`` px: what vision can get wrong about "the
      fingertip is on the target", added up at the 99th percentile or worst
      case: the fingertip's position 0.37 px (eye test), the target's centre
      0.07 px and radius 0.05 px (against its projection), and the disc's
      imaged radius varying 0.12 px with direction under the lens'
      distortion: 0.6 px, rounded up to a whole pixel (about 1.4 mm on
      the bench). It is a rule of the task, not a random draw: the robot's
      controller must use it too (``run_on_robot(..., reach_margin=)``).

    Two settings say how robust evolution selects and starts, not how the
    episodes are drawn (docs/semantics.md, "Selection"):

    - ``ranking = "solved"``: programs are ranked by how many of the
      generation's episodes they solve (reached, and under the strict reading
      without contact), then by the mean cost. ``"cost"``, the cost ranking, by
      the mean cost alone: it rewards a run that reaches by sliding along an
      obstacle as much as one that reaches clear of it, so under the strict
      reading it leads away from solutions (problem 1, 20 seeds, 30
      generations: 1 run solved by cost, 13 by episodes solved).
    - ``exact_generations = 0``: the first generations are the paper's run
      (each program run once from the exact start, nothing counted as a
      robust solution), the rest on episodes: a paper-style start. 0 starts
      on episodes from the random population.
    """

    episodes: int = 16
    start_steps: tuple[int, int] = (1, 2)
    slip: float = 0.05
    margin: float = 2.0  # [px]
    distance_noise: float = 0.3  # [px]
    reach_margin: float = 1.0  # [px]
    # How robust evolution selects and where it starts (not how episodes are drawn); see robust_rule below.
    ranking: str = "solved"
    exact_generations: int = 0

    def __post_init__(self):
        if isinstance(self.episodes, bool) or not isinstance(self.episodes, (int, np.integer)) or self.episodes < 1:
            raise ValueError(f"episodes must be an integer of at least 1, got {self.episodes!r}")
        steps = self.start_steps
        if (
            not isinstance(steps, (tuple, list))
            or len(steps) != 2
            or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in steps)
            or not 0 <= steps[0] <= steps[1]
        ):
            raise ValueError(f"start_steps must be two integers 0 <= low <= high (lattice steps per joint), got {steps!r}")
        object.__setattr__(self, "start_steps", (int(steps[0]), int(steps[1])))
        object.__setattr__(self, "episodes", int(self.episodes))
        if not _is_number(self.slip) or not 0.0 <= self.slip <= 1.0:
            raise ValueError(f"slip must be a probability in [0, 1], got {self.slip!r}")
        if not _is_number(self.margin) or not 0.0 <= self.margin < math.inf:
            raise ValueError(f"margin must be a finite number of pixels >= 0, got {self.margin!r}")
        if not _is_number(self.distance_noise) or not 0.0 <= self.distance_noise < math.inf:
            raise ValueError(f"distance_noise must be a finite number of pixels >= 0, got {self.distance_noise!r}")
        if not _is_number(self.reach_margin) or not 0.0 <= self.reach_margin < math.inf:
            raise ValueError(f"reach_margin must be a finite number of pixels >= 0, got {self.reach_margin!r}")
        for name in ("slip", "margin", "distance_noise", "reach_margin"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if self.ranking not in RANKINGS:
            raise ValueError(f"ranking must be one of {', '.join(RANKINGS)}, got {self.ranking!r}")
        g = self.exact_generations
        if isinstance(g, bool) or not isinstance(g, (int, np.integer)) or g < 0:
            raise ValueError(f"exact_generations must be an integer of at least 0, got {g!r}")
        object.__setattr__(self, "exact_generations", int(g))

    @property
    def stochastic(self) -> bool:
        """Runs on these episodes are random (slips or vision noise)."""
        return self.slip > 0.0 or self.distance_noise > 0.0

    def to_json(self) -> dict:
        """The settings as JSON; the selection settings only where they differ
        from the cost ranking from a random start, so that an experiment
        under those keeps its identity in the results database."""
        data = asdict(self)
        data["start_steps"] = list(self.start_steps)
        for name, first in (("ranking", "cost"), ("exact_generations", 0)):
            if data[name] == first:
                del data[name]
        return data

    @classmethod
    def from_json(cls, data: dict) -> "Perturbation":
        """The inverse of :meth:`to_json`: JSON without a ranking is the cost ranking's."""
        values = {"ranking": "cost", **data}
        if "start_steps" in values:
            values["start_steps"] = tuple(values["start_steps"])
        return cls(**values)


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) and not math.isnan(value)


@dataclass(frozen=True)
class Episodes:
    """K episodes: where each starts, its collision margin and its random streams.

    ``slips`` (K, C) bool: motion command c (counted from 0 in the run) slips
    when ``slips[k, c]``; shape (K, 0) when nothing slips. ``noise`` (K, C + 1)
    float64 [px]: entry 0 is added to the distance read at the start, entry
    c + 1 to the one read after motion command c; shape (K, 0) without noise.
    ``reach_margin`` [px]: the target is reached only this far inside its rim
    (all episodes alike).
    """

    starts: np.ndarray  # (K, 3) int64 lattice indices
    margins: np.ndarray  # (K,) float64 [px]
    slips: np.ndarray  # (K, C) bool, or (K, 0)
    noise: np.ndarray  # (K, C + 1) float64 [px], or (K, 0)
    reach_margin: float = 0.0  # [px]

    def __post_init__(self):
        starts = np.ascontiguousarray(np.asarray(self.starts, dtype=np.int64).reshape(-1, 3))
        count = starts.shape[0]
        margins = np.ascontiguousarray(np.asarray(self.margins, dtype=np.float64).reshape(-1))
        slips = np.ascontiguousarray(np.asarray(self.slips, dtype=np.bool_).reshape(count, -1))
        noise = np.ascontiguousarray(np.asarray(self.noise, dtype=np.float64).reshape(count, -1))
        if count < 1 or margins.shape != (count,):  # guards the kernel's memory: one flags array per start is read
            raise ValueError(f"episodes need K >= 1 starts and K margins, got {starts.shape[0]} starts and {margins.shape} margins")
        if np.any(margins < 0) or not np.all(np.isfinite(margins)):
            raise ValueError("episode margins must be finite and >= 0")
        if slips.shape[1] and noise.shape[1] and noise.shape[1] != slips.shape[1] + 1:
            raise ValueError(f"noise must hold one more entry than slips per episode, got {noise.shape[1]} and {slips.shape[1]}")
        for name, value in (("starts", starts), ("margins", margins), ("slips", slips), ("noise", noise), ("reach_margin", float(self.reach_margin))):
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return self.starts.shape[0]

    def __getitem__(self, k: int) -> "Episodes":
        """Episode k alone (for tracing one run)."""
        k = range(len(self))[k]
        return Episodes(self.starts[k : k + 1], self.margins[k : k + 1], self.slips[k : k + 1], self.noise[k : k + 1], self.reach_margin)

    @property
    def stochastic(self) -> bool:
        return self.slips.shape[1] > 0 or self.noise.shape[1] > 0

    @property
    def commands(self) -> int | None:
        """How many motion commands the streams cover (None: no streams, any number)."""
        if self.slips.shape[1]:
            return self.slips.shape[1]
        if self.noise.shape[1]:
            return self.noise.shape[1] - 1
        return None

    @classmethod
    def exact(cls, world: SimWorld, count: int = 1) -> "Episodes":
        """``count`` unperturbed episodes: the initial pose, margin 0, no slips, no noise."""
        return cls(np.tile(np.array(world.initial, np.int64), (count, 1)), np.zeros(count), np.zeros((count, 0), bool), np.zeros((count, 0)))


def valid_starts(world: SimWorld, perturbation: Perturbation) -> np.ndarray:
    """(M, 3) every pose the perturbation can start from that is valid: in the
    lattice, known, in view, not colliding (margin 0), not on the target; in a
    fixed order (joint offsets from most negative to most positive)."""
    low, high = perturbation.start_steps
    sizes = range(low, high + 1)
    offsets = sorted({sign * size for size in sizes for sign in (-1, 1)})
    initial = np.array(world.initial, np.int64)
    shape = np.array(world.shape)
    candidates = []
    for delta in itertools.product(offsets, repeat=3):
        pose = initial + np.array(delta)
        if np.any(pose < 0) or np.any(pose >= shape):
            continue
        index = tuple(int(v) for v in pose)
        if world.known[index] and not world.out[index] and not world.collide[index] and not world.reached[index]:
            candidates.append(pose)
    return np.array(candidates, np.int64).reshape(-1, 3)


def sample_episodes(world: SimWorld, perturbation: Perturbation, rng: np.random.Generator, commands: int = DEFAULT_COMMANDS) -> Episodes:
    """K episodes drawn from ``rng`` (see the module's docstring).

    Starts: each joint's offset has a size drawn uniformly from
    ``start_steps`` and a random sign; a draw that lands on an invalid pose is
    drawn again. Since every combination of offsets is equally likely, that is
    the same as drawing uniformly among the valid combinations, which is what
    is done (no rejection loop). If no combination is valid (the initial pose
    boxed in), every episode starts at the initial pose. ``commands``: how many
    motion commands the slip and noise streams cover; a run of at most
    ``max_evaluations`` evaluations of a program with ``m`` motion terminals
    issues at most ``max_evaluations * m``.

    The draws, in order: the K start choices (if any start is valid), the K
    margins (only if ``margin > 0``), the (K, C) uniforms behind the slips
    (only if ``slip > 0``), the (K, C + 1) normal noises (only if
    ``distance_noise > 0``).
    """
    if commands < 1:
        raise ValueError(f"commands must be at least 1, got {commands}")
    count = perturbation.episodes
    choices = valid_starts(world, perturbation)
    if choices.shape[0]:
        starts = choices[rng.integers(0, choices.shape[0], count)]
    else:
        starts = np.tile(np.array(world.initial, np.int64), (count, 1))
    margins = rng.uniform(0.0, perturbation.margin, count) if perturbation.margin > 0 else np.zeros(count)
    if perturbation.slip > 0:
        slips = rng.random((count, commands)) < perturbation.slip
    else:
        slips = np.zeros((count, 0), bool)
    if perturbation.distance_noise > 0:
        noise = rng.normal(0.0, perturbation.distance_noise, (count, commands + 1))
    else:
        noise = np.zeros((count, 0))
    return Episodes(starts, margins, slips, noise, perturbation.reach_margin)


def flags_for_margin(world: SimWorld, margin: float, reach_margin: float = 0.0) -> np.ndarray:
    """(S, E, W) uint8 like :func:`handeye.simulator.world.pack_flags`, with
    a pose colliding where its clearance is <= half_width + margin (and only
    where the kinematics knows it), an edge blocked where its half-way
    clearance is, and the target reached only where the fingertip is at
    least ``reach_margin`` px inside its rim (distance <= radius -
    reach_margin). At both margins 0 it equals ``pack_flags(world)``. The
    margins are taken as checked (:class:`Perturbation`, :class:`Episodes`)."""
    limit = float(world.half_width) + float(margin)
    with np.errstate(invalid="ignore"):
        # float64 on both sides: a float32 comparison would round the limit
        collide = world.collide | (world.known & (world.clearance.astype(np.float64) <= limit))
        blocked = world.blocked_edge | (world.edge_clearance.astype(np.float64) <= limit)
    flags = world.out.astype(np.uint8) * OUT_BIT
    flags |= collide.astype(np.uint8) * COLLIDE_BIT
    reached = world.reached
    if reach_margin > 0:
        reached = reached & (world.distance <= float(world.target_radius) - float(reach_margin))
    flags |= reached.astype(np.uint8) * REACHED_BIT
    flags |= world.see.astype(np.uint8) * SEE_BIT
    for axis in range(3):
        flags |= blocked[axis].astype(np.uint8) << (EDGE_SHIFT + axis)
    return flags
