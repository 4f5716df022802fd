"""Learning on the robot: the paper's future work.

Section 7 of the paper: "the on-line algorithm that dynamically builds the
forward kinematics and the map of the environment at the same time as the
learning is progressing". Instead of sweeping every lattice pose first
(331,778 robot moves for the default 3-repeat table), the learner starts with
an empty table and fills it only at the poses the robot actually visits while
it babbles and while evolved programs run on it; the simulator is rebuilt
from the table as it grows and GP evolves in it again.

Like :mod:`handeye.act`, this module knows the world only through a
:class:`handeye.robot.Robot` and its camera frames; it never imports the lab
or the study code. The choices, where the issue is silent:

- **The table** is a :class:`handeye.kinematics.table.LookupTable` over the
  robot's joint ranges at the 5-degree step, all NaN and ``readable`` 0 at the
  start. Its reads are: the first frame (the arm at its initial pose, recorded
  when babbling starts), every frame the learner captures after one of its
  own steps (babbling, resets), and every frame the program controller
  captures after a step that moved (through :func:`handeye.act.run_on_robot`'s
  ``on_pose`` hook; the controller's own first frame of each run is not
  passed on). Each read adds the joints :func:`handeye.vision.locate_joints`
  found to that pose's running sum; the entry is the mean of every read of
  the pose, and ``readable`` counts the reads (capped at 255 by its uint8;
  the learner keeps exact counts). A pose is known once vision has read it
  once (``repeats`` is 1); a visited pose vision could not read stays NaN.
  ``moves`` is the robot moves spent so far, ``rig`` ``{"online": True}``,
  ``spread`` the fingertip's scatter over the reads [px], ``shoulder`` the
  mean over all reads.
- **The map of the environment** is the obstacle mask vision finds in the
  first frame (the arm at its initial pose), plus the obstacle pixels that
  later frames the learner captures itself (babbling and resetting, not the
  program runs: the controller's frames reach the learner only as joints)
  show inside the region the arm hid in the first frame (its arm mask dilated
  by 2 px); nothing outside that region is ever added. The target is the
  first frame's. The link width is read from the first frame.
  The map also holds what the robot's contact reports teach: a step refused
  by contact marks its lattice edge (pose to pose one step along that joint)
  blocked in the simulator, unless the robot has moved along that edge more
  often than it was refused there. Likewise a visited pose that vision failed
  to read more often than it read it is out of bound in the simulator (the
  controller steps back from such poses).
- **Bootstrap (motor babbling)**: from the initial pose, each joint in turn
  (shoulder, elbow, wrist) ``babble_steps`` steps anticlockwise and back, then
  as many clockwise and back; a direction stops early at a refused step or a
  frame vision cannot read or that puts a joint within the view margin of the
  border. Every step command is counted. With the default 4 steps that is at
  most 48 moves and 25 poses, enough for the fit (at least 10 known poses;
  :class:`OnlineError` if babbling read fewer, for example an arm boxed in
  at its start).
- **Kinematics of the simulator**, each cycle: the table where it is known;
  elsewhere the prediction of :func:`handeye.kinematics.model.fit_model`
  fitted to the known poses (an optimistic model the robot's experience
  corrects). Every pose is known to the simulator except those learned
  unreadable. The world is built with :func:`handeye.simulator.world.build_world`
  from the first frame, the map and the initial pose (the pose the
  controller commanded when the learner started), then the learned blocked
  edges are added. It is rebuilt every cycle (about 0.5 to 2 s, the sensors
  of all 110,593 lattice poses), never cached.
- **Each cycle**: one GP run (:func:`handeye.gp.evolve.evolve`, the default
  :class:`GPConfig`, seed ``SeedSequence([seed, cycle])``, the simulator under
  ``semantics``, :data:`handeye.semantics.DEFAULT` unless given); the program
  sent to the robot is the run's best solution (the lowest-cost program that
  reached the target in the last generation that had one) or, if the
  simulator found none, its best program. It runs on the robot from the
  initial pose with :func:`handeye.act.run_on_robot` (vision in the loop,
  the same ``semantics``), every pose it visits and what vision saw there
  going into the table through the ``on_pose`` hook.
- **The stopping rule** uses only what the robot itself reports: its camera
  frames, read by the learner's vision, and its contact reports. A run is a
  *seen reach* when the controller's vision saw the fingertip on the target
  and, under the strict reading (``semantics.solution == "strict"``, the
  default), no step of the run was refused by contact. After a seen reach
  the learner *checks* the program ``checks`` times (2 by default): the arm
  goes home (a reset, below), the same program runs again from the initial
  pose, and that run must be a seen reach too. The program is *accepted*,
  and the learning stops, when its first run and every check are seen
  reaches; a check that is not ends the checks, the program is dropped and
  the cycle ends as one without a reach (reset, next cycle). Check runs and
  their resets are learning moves like any other (counted in ``run_moves``
  and ``reset_moves``, and ``check_moves`` says how many) and feed the table
  too. Nothing else stops the learning but ``max_cycles`` cycles. The
  learner is given only the robot (the Robot interface: joint ranges, the
  commanded pose, steps, resets, frames, and the optional ``vision``
  thresholds); it never reads a scene, a target position or a lab robot's
  true pose, and takes no judge of its programs from outside.
- **Reset**: a real arm must be moved back. After a run that did not end the
  learning (and before each check), the arm goes home by steps along the
  cheapest lattice route (Dijkstra) over the edges it has already moved along,
  in babbling, runs or earlier resets, either way (known free by experience),
  leaving out edges learned blocked; the run's own path is such a route unless
  the run also bumped into one of its edges. If there is none, edges learned
  blocked but moved along at least once are allowed (cost 3 instead of 1); if
  still none, edges never tried are allowed too (cost 2; 6 into a pose vision
  failed to read). A frame is captured and recorded after each step. A refused
  step (the servos' backlash approaches a pose from the other side on the way
  back and can graze an obstacle) is tried once more; refused again, its edge
  is left out and the route planned anew from where the arm stands (at most 20
  plans). Only if that fails is the arm driven home with ``Robot.reset``, the
  moves counted as the number of steps between the two poses (as the sweep
  counts its moves around an obstacle); the result counts those fallbacks.
  Babbling returns by retracing its own steps, with the same fallback.
- **Moves** are every step command the robot received (refused ones too),
  by phase: babbling, program runs (including the controller's steps back
  from out of view; the checks' runs too) and resets (the checks' too), plus
  the counted fallback moves. ``first_seen_moves`` is the moves when the
  first seen reach's run stopped; ``accepted_moves`` the moves when the
  accepted program's last check stopped, which is the whole learning's (no
  reset follows it).
- **Determinism**: GP seeds come from (seed, cycle), the fit is
  deterministic and the robot is the only other source of chance, so the
  same seed on the same robot (same robot seed) gives the same result.
"""

from __future__ import annotations

import dataclasses
import heapq
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from handeye.act import RobotRun, run_on_robot
from handeye.geometry import lattice_axes
from handeye.gp.evolve import GPConfig, evolve
from handeye.kinematics.model import fit_model
from handeye.kinematics.table import LookupTable
from handeye.program import to_sexpr
from handeye.robot import STEP_DEGREES, Joint, Robot, RobotProxy, StepResult
from handeye.semantics import DEFAULT, Semantics
from handeye.simulator.execute import RunLimits, Simulator
from handeye.simulator.world import VIEW_MARGIN, SimWorld, build_world
from handeye.vision import Observation, VisionError, locate_joints, obstacle_mask, observe, vision_of

MIN_FIT_POSES = 10  # fit_model refuses fewer
HIDDEN_MARGIN = 2  # [px] the first frame's arm mask is dilated by this much: where later frames may reveal obstacles


class OnlineError(RuntimeError):
    """The learner cannot go on (for example babbling found too few readable poses to fit a model)."""


DEFAULT_CHECKS = 2  # re-runs of a seen reach before it is accepted (docs/semantics.md, "Learning on the robot")


@dataclass(frozen=True)
class CheckRecord:
    """One check of a seen reach: the program run again from the initial pose."""

    moves: int  # robot step commands so far, when the check's run stopped
    robot_reached: bool  # the robot's vision saw the fingertip on the target
    contacts: int  # steps the robot refused by contact in the run
    seen_reach: bool  # robot_reached and (under the strict reading) no contact
    robot_moves: int  # steps that moved in the run


@dataclass(frozen=True)
class CycleRecord:
    """One cycle of the online learner."""

    cycle: int
    moves: int  # robot step commands so far, when this cycle's (first) run stopped on the robot
    reset_moves: int  # this cycle's reset moves after its last run (0 when the learning stopped here)
    poses_known: int  # table poses known after this cycle's runs
    sim_solved: bool  # GP found a program that reaches the target in the simulator
    robot_reached: bool  # the robot's vision saw the fingertip on the target in the first run
    seen_reach: bool  # robot_reached and, under the strict reading, no step refused by contact: what the stopping rule asks
    accepted: bool  # the seen reach passed every check: the learning stopped with this program
    program: str
    robot_moves: int  # steps that moved in the first run
    contacts: int  # steps the robot refused by contact in the first run
    check_moves: int = 0  # moves the checks took (their resets and runs)
    checks: tuple[CheckRecord, ...] = ()

    def to_json(self) -> dict:
        data = dataclasses.asdict(self)
        data["checks"] = [dataclasses.asdict(c) for c in self.checks]
        return data


@dataclass
class OnlineResult:
    seed: int
    cycles: int
    babble_moves: int
    run_moves: int  # program runs, the checks' included
    reset_moves: int  # resets, the checks' included
    fallback_resets: int  # resets that needed Robot.reset
    fallback_moves: int  # the moves counted for them (in babble_moves or reset_moves; not step commands)
    poses_known: int
    program: str | None  # the last program run on the robot (the accepted one if accepted)
    reached: bool  # a program was accepted: its run and every check were seen reaches (the learner's own verdict)
    checks: int = DEFAULT_CHECKS  # the checks asked of a seen reach
    solution: str = "strict"  # the reading a seen reach was judged under (handeye.semantics)
    check_moves: int = 0  # moves the checks took, in run_moves and reset_moves
    history: list[CycleRecord] = field(default_factory=list)
    table: LookupTable | None = None  # the table at the end (not in to_json)

    @property
    def moves(self) -> int:
        return self.babble_moves + self.run_moves + self.reset_moves

    @property
    def accepted(self) -> bool:
        return self.reached

    def _first(self, key: str) -> CycleRecord | None:
        return next((r for r in self.history if getattr(r, key)), None)

    @property
    def first_seen(self) -> CycleRecord | None:
        """The cycle of the first seen reach, None if there was none."""
        return self._first("seen_reach")

    @property
    def first_seen_moves(self) -> int | None:
        first = self.first_seen
        return None if first is None else first.moves

    @property
    def accepted_cycle(self) -> CycleRecord | None:
        return self._first("accepted")

    @property
    def accepted_moves(self) -> int | None:
        """Robot moves until the program was accepted (its last check's stop), None if none was."""
        return self.moves if self.reached else None

    def to_json(self) -> dict:
        first, accepted = self.first_seen, self.accepted_cycle
        return {
            "seed": self.seed,
            "cycles": self.cycles,
            "moves": self.moves,
            "babble_moves": self.babble_moves,
            "run_moves": self.run_moves,
            "reset_moves": self.reset_moves,
            "check_moves": self.check_moves,
            "fallback_resets": self.fallback_resets,
            "fallback_moves": self.fallback_moves,
            "poses_known": self.poses_known,
            "checks": self.checks,
            "solution": self.solution,
            "program": self.program,
            "reached": self.reached,
            "first_seen_cycle": None if first is None else first.cycle,
            "first_seen_moves": self.first_seen_moves,
            "accepted_cycle": None if accepted is None else accepted.cycle,
            "accepted_moves": self.accepted_moves,
            "history": [record.to_json() for record in self.history],
        }


class _Counting(RobotProxy):
    """A Robot that forwards to another and counts and reports every step command."""

    def __init__(self, robot: Robot, on_step: Callable[[tuple, Joint, int, StepResult], None]):
        super().__init__(robot)
        self._on_step = on_step
        self.steps = 0

    def step(self, joint, direction) -> StepResult:
        before = tuple(self.robot.commanded)
        self.steps += 1
        result = self.robot.step(joint, direction)
        self._on_step(before, Joint(joint), int(direction), result)
        return result


def _in_view(joints: np.ndarray, shape) -> bool:
    h, w = shape[:2]
    return not ((joints < VIEW_MARGIN).any() or (joints[:, 0] > w - 1 - VIEW_MARGIN).any() or (joints[:, 1] > h - 1 - VIEW_MARGIN).any())


class OnlineLearner:
    """Builds the table and the map from the robot's own moves while GP learns.

    Construct it with the robot standing at its initial pose; :meth:`learn`
    babbles, then cycles (simulate, evolve, run on the robot, reset).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        seed: int = 0,
        babble_steps: int = 4,
        config: GPConfig = GPConfig(),
        limits: RunLimits = RunLimits(),
        semantics: Semantics = DEFAULT,
        log: Callable[[str], None] = lambda message: None,
    ):
        if not isinstance(semantics, Semantics):
            raise TypeError(f"semantics must be a Semantics, got {type(semantics).__name__}")
        self.seed = seed
        self.semantics = semantics
        self.babble_steps = babble_steps
        self.config = config
        self.limits = limits
        self.log = log
        self.step = STEP_DEGREES
        self.ranges = tuple(tuple(float(v) for v in r) for r in robot.joint_ranges)
        self.shape = tuple(len(a) for a in lattice_axes(np.asarray(self.ranges), self.step))
        self._sum = np.zeros(self.shape + (4, 2))
        self._tip_square = np.zeros(self.shape)
        self._reads = np.zeros(self.shape, np.int64)
        self._fails = np.zeros(self.shape, np.int64)
        self._edge_contacts = np.zeros((3,) + self.shape, np.int64)
        self._edge_moves = np.zeros((3,) + self.shape, np.int64)
        self._fallback_moves = 0
        self.fallback_resets = 0
        self.robot = _Counting(robot, self._on_step)
        self.initial = tuple(float(a) for a in robot.commanded)
        self.image = robot.capture()
        self.vision = vision_of(robot)
        self.first: Observation = observe(self.image, self.vision)  # VisionError if the start cannot be read
        self.obstacles = self.first.obstacle_mask.copy()
        kernel = np.ones((2 * HIDDEN_MARGIN + 1, 2 * HIDDEN_MARGIN + 1), np.uint8)
        self._hidden = cv2.dilate(self.first.arm_mask.astype(np.uint8), kernel).astype(bool)

    # -- what the robot teaches ----------------------------------------------
    def index(self, pose) -> tuple[int, int, int]:
        return tuple(int(round((a - low) / self.step)) for a, (low, _) in zip(pose, self.ranges))  # type: ignore[return-value]

    def record(self, pose, joints: np.ndarray | None) -> None:
        """One visit of a pose: the joints vision located there, or None if it could not read the frame."""
        i = self.index(pose)
        if joints is None:
            self._fails[i] += 1
            return
        joints = np.asarray(joints, dtype=np.float64)
        self._sum[i] += joints
        self._tip_square[i] += float(joints[3] @ joints[3])
        self._reads[i] += 1

    def _on_step(self, before, joint: Joint, direction: int, result: StepResult) -> None:
        edge = None if result.at_limit else self._edge(self.index(before), int(joint), direction)
        if edge is None:
            return
        if result.moved:
            self._edge_moves[edge] += 1
        elif result.contacts:
            self._edge_contacts[edge] += 1

    def _look(self) -> np.ndarray | None:
        """A frame of the learner's own: recorded, the map updated; the joints if readable and in view."""
        frame = self.robot.capture()
        self.obstacles |= obstacle_mask(frame, self.vision) & self._hidden
        try:
            joints = locate_joints(frame, self.vision)
        except VisionError:
            joints = None
        self.record(self.robot.commanded, joints)
        return joints if joints is not None and _in_view(joints, frame.shape) else None

    # -- the model -------------------------------------------------------------
    @property
    def known(self) -> np.ndarray:
        return self._reads > 0

    def table(self) -> LookupTable:
        """The look-up table as learned so far."""
        known = self.known
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = self._sum / self._reads[..., None, None]
            spread = np.sqrt(np.maximum(self._tip_square / self._reads - (mean[..., 3, :] ** 2).sum(-1), 0.0))
        points = np.where(known[..., None, None], mean[..., 1:, :], np.nan).astype(np.float32)
        reads = int(self._reads.sum())
        shoulder = self._sum[..., 0, :].reshape(-1, 2).sum(axis=0) / reads if reads else np.full(2, np.nan)
        return LookupTable(
            points=points,
            readable=np.minimum(self._reads, 255).astype(np.uint8),
            shoulder=shoulder,
            ranges=self.ranges,
            step=self.step,
            repeats=1,
            rig={"online": True},
            moves=self.moves,
            spread=np.where(known, spread, np.nan).astype(np.float32),
        )

    @property
    def moves(self) -> int:
        return self.robot.steps + self._fallback_moves

    def kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """(S, E, W, 4, 2) joints for the simulator and (S, E, W) known: the table
        where visited and read, the model fitted to it elsewhere."""
        table = self.table()
        if int(table.known.sum()) < MIN_FIT_POSES:
            raise OnlineError(f"only {int(table.known.sum())} poses read so far; the model needs at least {MIN_FIT_POSES}")
        joints = fit_model(table).all_joints()
        known = table.known
        joints[known] = table.all_joints()[known]
        usable = ~(self._fails > self._reads)
        return joints, usable

    def world(self) -> SimWorld:
        """The simulator's world from the first frame, the map and the kinematics so far."""
        joints, usable = self.kinematics()
        observation = dataclasses.replace(self.first, obstacle_mask=self.obstacles.copy())
        world = build_world(self.image, observation, joints, usable, self.index(self.initial), self.ranges, self.step, "online")
        blocked = (self._edge_contacts > 0) & (self._edge_contacts >= self._edge_moves)
        changes = {"blocked_edge": world.blocked_edge | blocked}
        if getattr(world, "edge_clearance", None) is not None:  # keep a world's raw clearances consistent with its blocked edges
            changes["edge_clearance"] = np.where(blocked, -np.inf, world.edge_clearance).astype(np.float32)
        return dataclasses.replace(world, **changes)

    # -- moving ----------------------------------------------------------------
    def babble(self) -> int:
        """The bootstrap: the first frame recorded, then each joint a few steps each way and back; returns the moves spent."""
        start = self.moves
        self.record(self.initial, self.first.joints)
        for joint in Joint:
            for direction in (+1, -1):
                taken = 0
                for _ in range(self.babble_steps):
                    result = self.robot.step(joint, direction)
                    if not result.moved:
                        break
                    taken += 1
                    if self._look() is None:
                        break
                for _ in range(taken):
                    if not self._step_home(joint, -direction):
                        break
                if tuple(self.robot.commanded) != self.initial:
                    self._fallback_reset()
        return self.moves - start

    def _step_home(self, joint: Joint, direction: int) -> bool:
        """One step of a return (retried once if refused); False if it could not be taken."""
        for _ in range(2):
            if self.robot.step(joint, direction).moved:
                self._look()
                return True
        return False

    def _fallback_reset(self) -> None:
        here = np.asarray(self.robot.commanded)
        self._fallback_moves += int(round(np.abs(here - np.asarray(self.initial)).sum() / self.step))
        self.fallback_resets += 1
        self.robot.reset(self.initial)
        self._look()

    def _edge(self, index, joint: int, direction: int) -> tuple[int, int, int, int] | None:
        """The lattice edge (joint, lower end) a step from ``index`` crosses, None if it leaves the lattice."""
        lower = list(index)
        if direction < 0:
            lower[joint] -= 1
        if not 0 <= lower[joint] < self.shape[joint] - 1:
            return None
        return (int(joint), *lower)  # type: ignore[return-value]

    def route_home(self, avoid: frozenset = frozenset(), mode: str = "free") -> list[tuple[int, int, int]] | None:
        """The cheapest route (lattice indices) from where the arm stands to the initial pose, None if there is none.

        ``mode`` "free": over edges the robot has moved along and not learned
        blocked, each costing 1; "moved": blocked ones too (cost 3); "explore":
        any lattice edge too (one never tried costs 2, into a pose vision
        failed to read more often than it read it 6). Edges in ``avoid`` never.
        """
        start, goal = self.index(self.robot.commanded), self.index(self.initial)
        cost = {start: 0}
        previous = {start: None}
        heap = [(0, start)]
        while heap:
            here_cost, node = heapq.heappop(heap)
            if node == goal:
                break
            if here_cost > cost[node]:
                continue
            for joint in range(3):
                for direction in (+1, -1):
                    edge = self._edge(node, joint, direction)
                    if edge is None or edge in avoid:
                        continue
                    nxt = list(node)
                    nxt[joint] += direction
                    nxt = tuple(nxt)
                    moved, refused = self._edge_moves[edge], self._edge_contacts[edge]
                    if moved and refused < moved:
                        step = 1
                    elif moved and mode != "free":
                        step = 3
                    elif mode == "explore" and not refused:
                        step = 6 if self._fails[nxt] > self._reads[nxt] else 2
                    else:
                        continue
                    if here_cost + step < cost.get(nxt, 1 << 30):
                        cost[nxt] = here_cost + step
                        previous[nxt] = node
                        heapq.heappush(heap, (here_cost + step, nxt))
        if goal not in previous:
            return None
        route = [goal]
        while previous[route[-1]] is not None:
            route.append(previous[route[-1]])
        return route[::-1]

    def return_home(self, max_plans: int = 20) -> int:
        """Drive the arm back to the initial pose by steps, along edges it has moved along first; returns the moves spent."""
        start = self.moves
        avoid: set = set()
        for _ in range(max_plans):
            if tuple(self.robot.commanded) == self.initial:
                break
            route = None
            for mode in ("free", "moved", "explore"):
                route = self.route_home(frozenset(avoid), mode)
                if route is not None:
                    break
            if route is None:
                break
            for here, there in zip(route[:-1], route[1:]):
                joint = next(j for j in range(3) if here[j] != there[j])
                direction = there[joint] - here[joint]
                if not self._step_home(Joint(joint), direction):
                    avoid.add(self._edge(here, joint, direction))
                    break
        if tuple(self.robot.commanded) != self.initial:
            self._fallback_reset()
        return self.moves - start

    # -- the loop --------------------------------------------------------------
    def seen_reach(self, outcome: RobotRun) -> bool:
        """The stopping rule's test of one run, from the robot's own reports only: its vision saw the
        fingertip on the target and, under the strict reading, it refused no step by contact."""
        return bool(outcome.reached) and (not self.semantics.strict or outcome.contacts == 0)

    def run(self, program: np.ndarray) -> RobotRun:
        """The program once on the robot from where the arm stands (the initial pose), every pose into the table."""
        return run_on_robot(self.robot, program, self.limits, on_pose=self.record, semantics=self.semantics)

    def learn(self, max_cycles: int = 20, checks: int = DEFAULT_CHECKS) -> OnlineResult:
        """Babble, then cycle until a program is accepted (its run and ``checks`` re-runs from the initial
        pose all seen reaches, :meth:`seen_reach`) or ``max_cycles`` cycles are done."""
        if not (isinstance(checks, int) and not isinstance(checks, bool) and checks >= 0):
            raise ValueError(f"checks must be a whole number >= 0, got {checks!r}")
        babble_moves = self.babble()
        run_moves = reset_moves = check_moves = 0
        history: list[CycleRecord] = []
        program_text = None
        done = False
        for cycle in range(max_cycles):
            world = self.world()
            run = evolve(Simulator(world, self.limits, self.semantics), self.config, seed=np.random.SeedSequence([self.seed, cycle]))
            program = run.best_solution if run.best_solution is not None else run.best_program
            program_text = to_sexpr(program)
            before = self.robot.steps
            outcome = self.run(program)
            run_moves += self.robot.steps - before
            moves_now = babble_moves + run_moves + reset_moves
            seen = self.seen_reach(outcome)
            done = seen
            records: list[CheckRecord] = []
            spent_checks = 0
            if seen:
                for _ in range(checks):
                    spent = self.return_home()
                    before = self.robot.steps
                    again = self.run(program)
                    ran = self.robot.steps - before
                    reset_moves += spent
                    run_moves += ran
                    spent_checks += spent + ran
                    ok = self.seen_reach(again)
                    records.append(CheckRecord(moves=babble_moves + run_moves + reset_moves, robot_reached=again.reached, contacts=again.contacts, seen_reach=ok, robot_moves=again.moves))
                    if not ok:
                        done = False
                        break
            check_moves += spent_checks
            known = int(self.known.sum())
            spent = 0 if done else self.return_home()
            reset_moves += spent
            history.append(
                CycleRecord(
                    cycle=cycle,
                    moves=moves_now,
                    reset_moves=spent,
                    poses_known=known,
                    sim_solved=run.solved,
                    robot_reached=outcome.reached,
                    seen_reach=seen,
                    accepted=done,
                    program=program_text,
                    robot_moves=outcome.moves,
                    contacts=outcome.contacts,
                    check_moves=spent_checks,
                    checks=tuple(records),
                )
            )
            verdict = "accepted" if done else ("seen reach, a check failed" if seen else ("reached with contact" if outcome.reached else "missed"))
            self.log(f"cycle {cycle}: {moves_now} moves, {known} poses known, sim {'solved' if run.solved else 'unsolved'}, robot {verdict}")
            if done:
                break
        return OnlineResult(
            seed=self.seed,
            cycles=len(history),
            babble_moves=babble_moves,
            run_moves=run_moves,
            reset_moves=reset_moves,
            fallback_resets=self.fallback_resets,
            fallback_moves=self._fallback_moves,
            poses_known=int(self.known.sum()),
            program=program_text,
            reached=done,
            checks=checks,
            solution=self.semantics.solution,
            check_moves=check_moves,
            history=history,
            table=self.table(),
        )


def learn_online(
    robot: Robot,
    *,
    seed: int = 0,
    max_cycles: int = 20,
    checks: int = DEFAULT_CHECKS,
    babble_steps: int = 4,
    config: GPConfig = GPConfig(),
    semantics: Semantics = DEFAULT,
    log: Callable[[str], None] = lambda message: None,
) -> OnlineResult:
    """Learn on ``robot`` (standing at its initial pose) from an empty table, stopping on the robot's own
    reports (vision and contacts; see the module docstring's stopping rule). The robot is all it is given."""
    learner = OnlineLearner(robot, seed=seed, babble_steps=babble_steps, config=config, semantics=semantics, log=log)
    return learner.learn(max_cycles=max_cycles, checks=checks)
