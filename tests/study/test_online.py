"""The online learner (issue 7, part 2): an empty table filled only where the
robot goes, the simulator rebuilt from it, GP in the loop, on the lab's robot.

No full table is swept here: the learner's whole point is not to need one."""

from collections import defaultdict

import numpy as np
import pytest

from handeye.act import run_on_robot
from handeye.lab.scene import load_scene
from handeye.online import OnlineLearner, learn_online
from handeye.program import parse
from handeye.robot import RobotProxy
from handeye.study.online import online_study, planned_sweep_moves
from handeye.study.rig import Rig
from handeye.vision import VisionError, locate_joints


class Recorder(RobotProxy):
    """A Robot that forwards to another and keeps what it was asked: every step
    command, and at every camera frame the commanded pose and the joints vision
    locates there (None if it cannot read the frame)."""

    def __init__(self, robot):
        super().__init__(robot)
        self.steps = 0
        self.resets = 0
        self.frames = []  # (commanded pose, joints or None)
        self.visited = {tuple(robot.commanded)}

    def reset(self, pose):
        self.resets += 1
        self.robot.reset(pose)
        self.visited.add(tuple(self.robot.commanded))

    def step(self, joint, direction):
        self.steps += 1
        result = self.robot.step(joint, direction)
        if result.moved:
            self.visited.add(tuple(self.robot.commanded))
        return result

    def capture(self):
        frame = self.robot.capture()
        try:
            joints = locate_joints(frame)
        except VisionError:
            joints = None
        self.frames.append((tuple(self.robot.commanded), joints))
        return frame


SEED = 4  # on problem1 this seed needs three cycles (its first programs do not reach on the robot), so resets are in the run


@pytest.fixture(scope="module")
def learned():
    scene = load_scene("problem1")
    lab = Rig().robot(scene, seed=SEED)
    recorder = Recorder(lab)
    learner = OnlineLearner(recorder, seed=SEED)
    empty = learner.table()
    result = learner.learn(max_cycles=6)
    return lab, recorder, learner, empty, result


def test_online_table_starts_empty(learned):
    """Before the learner moves, its table has the robot's lattice and knows nothing: all NaN, readable 0, no moves."""
    lab, _, _, empty, _ = learned
    assert empty.shape == (37, 61, 49)
    assert empty.ranges == tuple(tuple(float(v) for v in r) for r in lab.joint_ranges)
    assert np.isnan(empty.points).all()
    assert not empty.readable.any() and not empty.known.any()
    assert empty.moves == 0


def test_online_known_poses_are_exactly_the_visited_ones(learned):
    """After a run, the table knows exactly the poses where the robot stood and vision read a frame; nothing else."""
    _, recorder, learner, _, result = learned
    table = result.table
    read = {pose for pose, joints in recorder.frames if joints is not None}
    known = {table.pose(index) for index in np.argwhere(table.known)}
    assert known == read
    assert known <= recorder.visited
    assert result.poses_known == len(known) == int(table.known.sum())
    assert len(known) < 0.01 * table.known.size  # a few hundred of 110,593 lattice poses


def test_online_table_entries_are_the_mean_of_what_vision_saw(learned):
    """Each known pose holds the mean of the joints vision located in every frame taken there; a pose visited twice is averaged."""
    _, recorder, learner, _, result = learned
    table = result.table
    initial = learner.initial
    seen = defaultdict(list)
    for pose, joints in recorder.frames:
        if joints is not None:
            seen[pose].append(joints)
    twice = 0
    for pose, reads in seen.items():
        index = table.index(pose)
        if pose == initial:
            # the controller's own first frame of each run is not passed to the learner
            assert table.readable[index] == len(reads) - result.cycles
            continue
        assert table.readable[index] == min(len(reads), 255)
        np.testing.assert_allclose(table.points[index], np.mean(reads, axis=0)[1:], atol=1e-4)
        twice += len(reads) >= 2
    assert twice > 0  # babbling goes out and comes back: poses near the start are visited twice


def test_online_record_averages_a_pose_seen_twice():
    """Two reads of one pose: the entry is their mean and readable counts 2; an unreadable visit is not a read."""
    scene = load_scene("problem1")
    learner = OnlineLearner(Rig().robot(scene, seed=0), seed=0)
    pose = (45.0, 10.0, -20.0)
    a = np.array([[1.0, 2.0], [10.0, 20.0], [30.0, 40.0], [50.0, 60.0]])
    learner.record(pose, a)
    learner.record(pose, a + 2.0)
    learner.record(pose, None)
    table = learner.table()
    index = table.index(pose)
    assert table.readable[index] == 2 and int(table.known.sum()) == 1
    np.testing.assert_allclose(table.points[index], a[1:] + 1.0)
    np.testing.assert_allclose(table.shoulder, a[0] + 1.0)


def test_online_moves_count_every_step_command(learned):
    """The reported moves are the step commands the robot received, babbling, program runs and resets together."""
    lab, recorder, _, _, result = learned
    assert result.fallback_resets == 0 and recorder.resets == 0  # this seed resets by retracing only
    assert result.moves == recorder.steps == lab.moves
    assert result.babble_moves + result.run_moves + result.reset_moves == result.moves
    assert result.babble_moves <= 48 and result.reset_moves > 0
    assert result.history[-1].moves == result.moves  # it stopped on a reach: no reset after the last run
    assert [r.moves for r in result.history] == sorted(r.moves for r in result.history)


def test_online_learner_reaches_problem1(learned):
    """On problem1 the learner finds, within 6 cycles, a program the robot's own vision sees reach the target, for several seeds."""
    _, _, _, _, result = learned
    assert result.reached and result.history[-1].robot_reached and result.cycles <= 6
    assert not any(r.robot_reached for r in result.history[:-1])
    for seed in (0, 1):
        other = learn_online(Rig().robot(load_scene("problem1"), seed=seed), seed=seed, max_cycles=6)
        assert other.reached, f"seed {seed}: not reached in 6 cycles"


def test_online_learner_is_deterministic(learned):
    """Same seed and same robot seed: the same result, move for move."""
    _, _, _, _, result = learned
    again = learn_online(Rig().robot(load_scene("problem1"), seed=SEED), seed=SEED, max_cycles=6)
    assert again.to_json() == result.to_json()
    np.testing.assert_array_equal(again.table.points, result.table.points)


def test_online_contacts_block_edges_in_the_simulator():
    """A step the robot refused by contact is a blocked edge in the next simulated world, unless the robot moved along that edge more often."""
    from handeye.robot import Contact, Joint, StepResult

    scene = load_scene("problem1")
    learner = OnlineLearner(Rig().robot(scene, seed=0), seed=0)
    learner.babble()
    s0, e0, w0 = learner.index(learner.initial)
    before = learner.world()
    fresh = learner.table().pose((s0, e0 + 1, w0))  # babbling stood here, but never moved its wrist here
    travelled = learner.initial  # babbling moved the wrist -1 from here and back: two traversals
    assert not before.blocked_edge[2, s0, e0 + 1, w0 - 1] and not before.blocked_edge[2, s0, e0, w0 - 1]
    contact = (Contact("finger", 0),)
    learner._on_step(fresh, Joint.WRIST, -1, StepResult(moved=False, commanded=fresh, contacts=contact))
    learner._on_step(travelled, Joint.WRIST, -1, StepResult(moved=False, commanded=travelled, contacts=contact))
    after = learner.world()
    assert after.blocked_edge[2, s0, e0 + 1, w0 - 1]
    assert not after.blocked_edge[2, s0, e0, w0 - 1]
    assert (after.blocked_edge & ~before.blocked_edge).sum() == 1


def test_on_pose_hook_does_not_change_run_on_robot():
    """run_on_robot with the on_pose callback gives the same run as without; the callback sees every step that moved,
    steps back from out of view included (with None where vision could not read the frame)."""
    scene = load_scene("problem1")
    program = parse("(if-not hit? s+ e-)")  # on this robot: moves, contacts and steps out of view
    plain_robot = Rig().robot(scene, seed=5)
    plain = run_on_robot(plain_robot, program)
    hooked_robot = Rig().robot(scene, seed=5)
    calls = []
    hooked = run_on_robot(hooked_robot, program, on_pose=lambda pose, joints: calls.append((pose, joints)))
    assert hooked == plain
    np.testing.assert_array_equal(hooked_robot.true_angles, plain_robot.true_angles)
    assert plain.moves > 0 and plain.contacts > 0
    extra = len(calls) - plain.moves  # a step out of view and the controller's step back: two calls, not moves
    assert extra > 0 and extra % 2 == 0
    poses = [pose for pose, _ in calls]
    assert set(plain.trajectory[1:]) <= set(poses)
    assert all(j is None or j.shape == (4, 2) for _, j in calls)


def test_online_study_problem1():
    """The study: robot moves until a program transfers by ground truth, against the full sweep's 331,778."""
    row = online_study("problem1", seed=1, max_cycles=6)
    assert row["transferred"] and row["grades"][-1]["success"]
    assert row["moves_until_transfer"] == row["moves"] < 5000  # problem 1 of version 2 took 2,018 on this seed; the sweep takes 331,778
    assert row["sweep_moves"] == 331_778 and row["sweep_moves_one_repeat"] == 110_592
    assert row["sweep_over_online"] > 100
    assert row["seconds"] > 0
    assert planned_sweep_moves((37, 61, 49), 3) == 331_778
