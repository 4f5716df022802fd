"""The sampling planners (OMPL's RRT-Connect and PRM, handeye.planning.sampling) on a
small scene made by hand: a planar 3-link chain drawn straight into a 200 x 200
image (no camera), one wall, one target disc.

The arm's shoulder is at (100, 185) px, its links 50, 40 and 14 px; angles as in
the lab (shoulder from +x, elbow and wrist relative, anticlockwise positive; the
image's y grows downwards). It starts on the left (shoulder 150 deg, straight);
the target is on the right. A wall hangs from the top of the image above the
shoulder: ending 85 px above it the arm can fold under it, ending 35 px above it
(shorter than the upper arm) the two sides are apart and no path exists.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box

from handeye.geometry import lattice_axes, planar_chain
from handeye.planning import plan
from handeye.planning.bfs import plan_bfs
from handeye.planning.sampling import ContinuousWorld, joint_travel_steps
from handeye.simulator.world import build_world
from handeye.vision import Observation

SIZE = 200
SHOULDER = np.array([100.0, 185.0])
LINKS = np.array([50.0, 40.0, 14.0])
RANGES = ((0.0, 180.0), (-150.0, 150.0), (-90.0, 90.0))
STEP = 5.0
START = (150.0, 0.0, 0.0)
TARGET = (169.0, 145.0)
RADIUS = 6.0
HALF_WIDTH = 4.0  # build_world's default when the image shows no link pixels


def pixels(poses) -> np.ndarray:
    """(..., 4, 2) image positions of the chain at ``poses`` [deg]."""
    chain = planar_chain(np.asarray(poses, dtype=np.float64), LINKS)
    return np.stack([SHOULDER[0] + chain[..., 0], SHOULDER[1] - chain[..., 1]], axis=-1)


def scene(wall_bottom: float):
    """(world, joints grid, observation, wall polygon) with a wall x in [92, 108] from y = 0 to ``wall_bottom``."""
    wall = (92, 0, 108, wall_bottom)
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    obstacle = (xx >= wall[0]) & (xx <= wall[2]) & (yy >= wall[1]) & (yy <= wall[3])
    target = np.hypot(xx - TARGET[0], yy - TARGET[1]) <= RADIUS
    axes = lattice_axes(np.array(RANGES), STEP)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    joints = pixels(grid).astype(np.float32)  # float32, as the look-up table keeps them
    known = np.ones(joints.shape[:3], bool)
    initial = tuple(int(round((a - r[0]) / STEP)) for a, r in zip(START, RANGES))
    observation = Observation(
        joints=joints[initial].astype(np.float64), target_center=np.array(TARGET), target_radius=RADIUS,
        target_mask=target, obstacle_mask=obstacle, arm_mask=np.zeros_like(obstacle),
    )
    image = np.full((SIZE, SIZE, 3), 200, np.uint8)
    world = build_world(image, observation, joints, known, initial, RANGES, STEP, "table")
    return world, joints, observation, box(*wall)


@pytest.fixture(scope="module")
def open_scene():
    return scene(wall_bottom=100.0)


@pytest.fixture(scope="module")
def closed_scene():
    return scene(wall_bottom=150.0)


def assert_geometrically_clear(path, wall, tolerance=1.0):
    """Independent of the planner's checker: the analytic chain, every 0.25 deg along the path, keeps
    its links more than half their width (less a pixel for the interpolation) off the wall polygon and
    its joints in view; the path ends on the target."""
    path = np.asarray(path)
    for a, b in zip(path, path[1:]):
        count = max(1, int(np.ceil(np.abs(b - a).max() / 0.25)))
        for t in np.linspace(0.0, 1.0, count + 1):
            points = pixels(a + t * (b - a))
            assert (points >= 6.0 - tolerance).all() and (points <= SIZE - 7.0 + tolerance).all()
            for j in range(3):
                assert LineString([points[j], points[j + 1]]).distance(wall) > HALF_WIDTH - tolerance
    assert Point(pixels(path[-1])[3]).distance(Point(TARGET)) <= RADIUS + tolerance


def test_the_scene_is_as_described(open_scene, closed_scene):
    """The lattice optimum exists with the short wall and not with the long one."""
    world, *_ = open_scene
    assert world.half_width == HALF_WIDTH
    assert not world.collide[world.initial] and not world.out[world.initial]
    assert world.reached.any()
    assert plan_bfs(world).found
    closed, *_ = closed_scene
    assert closed.reached.any() and not plan_bfs(closed).found


def test_continuous_check_agrees_with_the_world_on_lattice_poses(open_scene):
    """On a lattice pose the interpolation is the grid's entry, so the check is the simulator's."""
    world, joints, observation, _ = open_scene
    cw = ContinuousWorld(world, joints, observation)
    rng = np.random.default_rng(0)
    for index in zip(*(rng.integers(0, n, 400) for n in world.shape)):
        pose = world.pose(index)
        assert cw.valid(pose) == bool(~world.collide[index] & ~world.out[index]), index
        np.testing.assert_allclose(cw.joints_at(pose), joints[index], atol=1e-4)


def test_interpolation_between_lattice_poses(open_scene):
    """Between lattice poses the interpolated joints are within half a pixel of the analytic chain's;
    outside the ranges a pose is invalid."""
    world, joints, observation, _ = open_scene
    cw = ContinuousWorld(world, joints, observation)
    rng = np.random.default_rng(1)
    lows, highs = np.array([r[0] for r in RANGES]), np.array([r[1] for r in RANGES])
    for pose in lows + rng.random((200, 3)) * (highs - lows):
        assert np.abs(cw.joints_at(pose) - pixels(pose)).max() < 0.5
    assert cw.joints_at((-1.0, 0.0, 0.0)) is None and not cw.valid((181.0, 0.0, 0.0))


def test_dense_check_refuses_a_path_through_the_wall(open_scene):
    """A straight shoulder sweep from left to right with the arm stretched out crosses the wall."""
    world, joints, observation, _ = open_scene
    cw = ContinuousWorld(world, joints, observation)
    ok, _ = cw.check_path([START, (30.0, 0.0, 0.0)])
    assert not ok
    ok, length = cw.check_path([START, (140.0, 0.0, 0.0)])
    assert ok and length == pytest.approx(np.radians(10.0) * LINKS.sum(), rel=0.02)


@pytest.mark.parametrize("method", ["rrtconnect", "prm"])
def test_sampling_planner_finds_a_valid_path(open_scene, method):
    """Both planners find a path that their dense re-check and an analytic check of the geometry accept,
    from the initial pose to a pose on the target; path_steps is the L1 joint travel over 5 degrees."""
    world, joints, observation, wall = open_scene
    result = plan(method, world, joints, observation, time_limit=10.0, seed=3)
    assert result.found, result.detail
    assert result.valid
    assert result.path[0] == pytest.approx(START)
    assert_geometrically_clear(result.path, wall)
    assert isinstance(result.path_steps, float)
    assert result.path_steps == pytest.approx(joint_travel_steps(result.path, STEP))
    assert result.path_steps >= plan_bfs(world).path_steps * 0.5  # no teleporting past the optimum
    data = result.to_json()
    assert data["found"] is True and data["method"] == method and len(data["path"]) == len(result.path)
    assert set(data) >= {"found", "path_steps", "path", "seconds", "valid", "path_px"}


@pytest.mark.parametrize("method", ["rrtconnect", "prm"])
def test_sampling_planner_reports_a_walled_off_goal(closed_scene, method):
    """With the two sides apart, each planner gives up at its time limit and reports no path."""
    world, joints, observation, _ = closed_scene
    started = time.perf_counter()
    result = plan(method, world, joints, observation, time_limit=0.5, seed=3)
    elapsed = time.perf_counter() - started
    assert not result.found and result.path == () and result.path_steps is None
    assert result.to_json()["path"] == []
    assert result.detail["goal_states"] > 0  # the goal poses exist; they are just out of reach
    assert elapsed < 5.0


def test_bad_arguments(open_scene):
    """An unknown method, a missing kinematics grid, a bad seed or time limit: a ValueError naming it."""
    world, joints, observation, _ = open_scene
    with pytest.raises(ValueError, match="'rrt'"):
        plan("rrt", world, joints, observation)
    with pytest.raises(ValueError, match="kinematics grid"):
        plan("prm", world)
    with pytest.raises(ValueError, match="seed"):
        plan("prm", world, joints, observation, seed=0)
    with pytest.raises(ValueError, match="time limit"):
        plan("rrtconnect", world, joints, observation, time_limit=0.0)


@pytest.mark.parametrize("method, time_limit", [("rrtconnect", 60.0), ("prm", 1.0)])
def test_ctrl_c_while_ompl_plans_is_a_keyboard_interrupt_after_it_stops(closed_scene, method, time_limit, monkeypatch, capsys):
    """A SIGINT while a plan that cannot succeed is under way: KeyboardInterrupt once OMPL has stopped (RRT-Connect at
    once, long before its time limit; PRM at its time limit, saying so), not a Ctrl-C inside OMPL's callbacks, which
    aborted the process from PRM's roadmap thread ("terminate called without an active exception"). SIGINT's handler
    is Python's own again after.

    The SIGINT is sent from OMPL's first validity check made once the planner's handler is in place (the planner's
    own call, not a timer's guess of when planning starts, which a loaded machine made wrong), so the test waits on
    that event, not on the clock; the only times measured are the ones the planners promise: stopping before the
    time limit, or not before it."""
    import os
    import signal
    import threading

    from handeye.planning import sampling

    world, joints, observation, _ = closed_scene
    # Ctrl-C as a user's shell leaves it, Python's own handler: the planner takes SIGINT over only from that one (a test
    # run before this one in the same process, or the test runner, may have left another in place)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    before = signal.default_int_handler
    sent = threading.Event()
    sent_at = []
    real = sampling._pose_valid

    def checked(*args):  # OMPL's state validity check (PRM calls it from its roadmap thread)
        if not sent.is_set() and signal.getsignal(signal.SIGINT) is not before:  # the planner's handler is in place: planning
            sent.set()
            sent_at.append(time.perf_counter())
            os.kill(os.getpid(), signal.SIGINT)
        return real(*args)

    monkeypatch.setattr(sampling, "_pose_valid", checked)
    started = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            plan(method, world, joints, observation, time_limit=time_limit, seed=3)
        ended = time.perf_counter()
        after = signal.getsignal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert sent.is_set()  # the interrupt came while OMPL planned
    if method == "prm":
        assert ended - started >= time_limit  # PRM plans to its time limit before it can stop
        assert "PRM plans to its time limit" in capsys.readouterr().err
    else:
        assert ended - sent_at[0] < time_limit  # RRT-Connect stops at once: its 60 s limit is never reached
    assert after is before
