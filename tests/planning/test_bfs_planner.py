"""The lattice planner (handeye.planning.bfs) on small worlds worked out by hand,
and against an independent shortest-path computation on random worlds.

The hand-made worlds are (5, 5, 5) lattices as in tests/gp/test_semantics.py:
the fingertip of pose (s, e, w) sits at (10 s, 10 e) px, so it does not depend
on the wrist, and the target is a disc of radius 1 px.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path as csgraph_shortest_path

from handeye.lattice import distances, shortest_path
from handeye.planning import plan
from handeye.planning.bfs import plan_bfs, replay, step_refusal
from handeye.program import parse
from handeye.simulator.execute import Simulator
from handeye.simulator.world import SimWorld

STEP = 5.0


def world(target=(40.0, 20.0), radius=1.0, start=(0, 2, 2), collide=(), out=(), blocked=(), shape=(5, 5, 5)) -> SimWorld:
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1)
    tip = np.stack([10.0 * grid[..., 0], 10.0 * grid[..., 1]], -1)
    distance = np.hypot(tip[..., 0] - target[0], tip[..., 1] - target[1])
    collide_mask = np.zeros(shape, bool)
    for idx in collide:
        collide_mask[idx] = True
    out_mask = np.zeros(shape, bool)
    for idx in out:
        out_mask[idx] = True
    edges = np.zeros((3,) + shape, bool)
    for axis, idx in blocked:
        edges[(axis,) + idx] = True
    return SimWorld(
        known=np.ones(shape, bool), collide=collide_mask, out=out_mask, see=np.ones(shape, bool), tip=tip, distance=distance,
        reached=(distance <= radius) & ~collide_mask & ~out_mask, blocked_edge=edges, initial=start,
        ranges=tuple((0.0, STEP * (n - 1)) for n in shape), step=STEP,
        target_center=target, target_radius=radius, half_width=2.0, kinematics="table", source_hash="test",
    )


def plane(s, exclude=()):
    """Every pose with shoulder index ``s`` except those whose elbow index is in ``exclude``."""
    return [(s, e, w) for e in range(5) for w in range(5) if e not in exclude]


def indices(w: SimWorld, result) -> list[tuple[int, int, int]]:
    return [w.index(p) for p in result.path]


# motion terminal for (axis, index change): '+' turns clockwise, the angle (index) decreases
MOVE = {(0, -1): "s+", (0, 1): "s-", (1, -1): "e+", (1, 1): "e-", (2, -1): "w+", (2, 1): "w-"}


def as_program(path) -> str:
    """A program that makes exactly the path's moves in its first evaluation (motion terminals return true,
    so every ``if-and`` runs its first three arguments)."""
    moves = []
    for a, b in zip(path, path[1:]):
        axis = next(k for k in range(3) if a[k] != b[k])
        moves.append(MOVE[(axis, b[axis] - a[axis])])

    def chain(ms):
        if len(ms) == 1:
            return ms[0]
        rest = chain(ms[2:]) if len(ms) > 2 else "hit?"
        return f"(if-and {ms[0]} {ms[1]} {rest} hit?)"

    return chain(moves) if moves else "hit?"


def assert_simulator_takes(w: SimWorld, path) -> None:
    """The simulator, running the path as a program, moves exactly along it and stops on the target."""
    outcome = Simulator(w).run(parse(as_program(path)))
    assert outcome.reached
    assert outcome.moves == len(path) - 1
    assert list(outcome.trajectory) == [w.pose(p) for p in path]


def test_straight_corridor():
    """Nothing in the way: the target at s = 4 is 4 shoulder moves from s = 0, straight."""
    w = world()
    result = plan_bfs(w)
    assert result.found and result.path_steps == 4
    assert indices(w, result) == [(0, 2, 2), (1, 2, 2), (2, 2, 2), (3, 2, 2), (4, 2, 2)]
    assert result.path_px == pytest.approx(40.0)
    assert result.valid
    assert_simulator_takes(w, indices(w, result))


def test_wall_forces_a_detour_of_known_length():
    """A wall at s = 2 open only at e = 4: up the elbow 2, across the shoulder 4, back down 2: 8 moves."""
    w = world(collide=plane(2, exclude=(4,)))
    result = plan_bfs(w)
    assert result.found and result.path_steps == 8
    path = indices(w, result)
    assert (2, 4, 2) in path and path[-1][:2] == (4, 2)
    assert_simulator_takes(w, path)


def test_out_of_bound_poses_are_walls_too():
    """The same wall made of poses out of the camera's view gives the same detour."""
    w = world(out=plane(2, exclude=(4,)))
    assert plan_bfs(w).path_steps == 8


def test_blocked_edges_between_free_poses_force_a_detour():
    """Every pose is free, but the shoulder step between s = 1 and s = 2 is blocked except at e = 3:
    1 elbow move, 4 shoulder moves, 1 elbow move back: 6, where 4 would do without the blocked edges."""
    blocked = [(0, (1, e, w)) for e in range(5) for w in range(5) if e != 3]
    w = world(blocked=blocked)
    result = plan_bfs(w)
    assert result.found and result.path_steps == 6
    path = indices(w, result)
    assert ((1, 3, 2), (2, 3, 2)) in list(zip(path, path[1:]))
    assert_simulator_takes(w, path)


def test_blocked_edges_block_both_ways():
    """The same edges, crossed downwards: from s = 4 to a target at s = 0, again 6 moves."""
    blocked = [(0, (1, e, w)) for e in range(5) for w in range(5) if e != 3]
    w = world(blocked=blocked, start=(4, 2, 2), target=(0.0, 20.0))
    result = plan_bfs(w)
    assert result.path_steps == 6
    assert_simulator_takes(w, indices(w, result))


def test_blocked_edge_closing_the_only_gap():
    """The wall's one gap at e = 4 with its edges into the wall blocked: no path."""
    blocked = [(0, (1, 4, w)) for w in range(5)]
    result = plan_bfs(world(collide=plane(2, exclude=(4,)), blocked=blocked))
    assert not result.found and result.path == () and result.path_steps is None
    assert result.to_json()["path"] == [] and result.to_json()["found"] is False


def test_unreachable_goal():
    """A full wall at s = 2: the target cannot be reached."""
    result = plan_bfs(world(collide=plane(2)))
    data = result.to_json()
    assert data["found"] is False and data["path"] == [] and data["path_steps"] is None
    assert result.expanded == 2 * 25  # the poses at s = 0 and 1


def test_start_on_the_goal():
    """A start already on the target: a path of one pose, 0 moves."""
    w = world(start=(4, 2, 2))
    result = plan_bfs(w)
    assert result.found and result.path_steps == 0 and indices(w, result) == [(4, 2, 2)]
    assert result.valid
    assert_simulator_takes(w, [(4, 2, 2)])


def test_the_nearest_of_several_goal_poses():
    """A target disc covering s = 3 and 4 (radius 6 px round (35, 20)): the first one on the way ends the path."""
    w = world(target=(35.0, 20.0), radius=6.0)
    assert plan_bfs(w).path_steps == 3


def test_json_keys_and_plan_entry_point():
    """`plan("bfs", world)` gives the JSON the command prints: the four keys, path_steps == len(path) - 1."""
    data = plan("bfs", world()).to_json()
    assert {"found", "path_steps", "path", "seconds"} <= set(data)
    assert data["found"] is True and data["path_steps"] == len(data["path"]) - 1
    assert data["path"][0] == [0.0, 10.0, 10.0] and data["path"][-1] == [20.0, 10.0, 10.0]
    with pytest.raises(ValueError, match="'astar'"):
        plan("astar", world())


def test_replay_refuses_illegal_paths():
    """The rule replay refuses a jump, a step into a wall, a blocked edge and a path that stops short."""
    w = world(collide=[(1, 2, 2)], blocked=[(1, (0, 2, 2))])
    assert step_refusal(w, (0, 2, 2), (1, 2, 2)) == "contact"
    assert step_refusal(w, (0, 2, 2), (0, 3, 2)) == "contact"  # the blocked edge
    assert step_refusal(w, (0, 3, 2), (0, 2, 2)) == "contact"  # both ways
    assert step_refusal(w, (0, 2, 2), (0, 2, 3)) is None
    assert step_refusal(w, (0, 2, 2), (0, 2, 4)) == "not a step"
    assert step_refusal(w, (0, 2, 2), (-1, 2, 2)) == "range"
    assert not replay(w, [(0, 2, 2), (0, 2, 3)])  # not on the target


def test_lattice_blocked_default_is_unchanged():
    """`blocked=None` and an all-open edge array give the same distances and path as before."""
    rng = np.random.default_rng(3)
    free = rng.random((4, 5, 6)) < 0.7
    free[0, 0, 0] = True
    goal = free & (rng.random(free.shape) < 0.1)
    open_edges = np.zeros((3,) + free.shape, bool)
    np.testing.assert_array_equal(distances(free, (0, 0, 0)), distances(free, (0, 0, 0), open_edges))
    assert shortest_path(free, (0, 0, 0), goal) == shortest_path(free, (0, 0, 0), goal, open_edges)
    with pytest.raises(ValueError, match="blocked has shape"):
        distances(free, (0, 0, 0), np.zeros((2,) + free.shape, bool))


# -- random worlds against an independent shortest path ------------------------------------------


def independent_distance(free, blocked, start, goal) -> float:
    """Shortest moves from start to any goal pose by scipy's graph search on the move graph built here."""
    shape = free.shape
    n = free.size
    rows, cols = [], []
    for index in np.ndindex(shape):
        if not (free[index] or index == start):
            continue
        for axis in range(3):
            there = list(index)
            there[axis] += 1
            there = tuple(there)
            if there[axis] >= shape[axis] or blocked[(axis,) + index]:
                continue
            a, b = np.ravel_multi_index(index, shape), np.ravel_multi_index(there, shape)
            if free[there]:
                rows.append(a), cols.append(b)  # a move from the lower pose up
            if free[index]:
                rows.append(b), cols.append(a)  # and down (only into a free pose)
    graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    dist = csgraph_shortest_path(graph, directed=True, unweighted=True, indices=np.ravel_multi_index(start, shape))
    reachable = dist.reshape(shape)[goal]
    return float(reachable.min()) if reachable.size else float("inf")


@st.composite
def random_worlds(draw):
    shape = tuple(draw(st.integers(2, 6)) for _ in range(3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    wall = rng.random(shape) < draw(st.floats(0.0, 0.5))
    out = rng.random(shape) < 0.1
    edges = rng.random((3,) + shape) < draw(st.floats(0.0, 0.5))
    start = tuple(int(rng.integers(n)) for n in shape)
    wall[start] = out[start] = False
    goal = rng.random(shape) < draw(st.floats(0.01, 0.15))
    known = np.ones(shape, bool)
    reached = goal & ~wall & ~out
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1).astype(float)
    return SimWorld(
        known=known, collide=wall, out=out, see=np.ones(shape, bool), tip=10.0 * grid[..., :2], distance=np.where(reached, 0.0, 10.0),
        reached=reached, blocked_edge=edges, initial=start, ranges=tuple((0.0, STEP * (n - 1)) for n in shape), step=STEP,
        target_center=(0.0, 0.0), target_radius=1.0, half_width=2.0, kinematics="table", source_hash="random",
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_worlds())
def test_bfs_is_shortest_and_legal_on_random_worlds(w):
    """BFS's length equals scipy's shortest path on the move graph; every step is one the simulator takes."""
    free = w.known & ~w.collide & ~w.out
    expected = independent_distance(free, w.blocked_edge, w.initial, w.reached)
    result = plan_bfs(w)
    if expected == float("inf"):
        assert not result.found and result.path == ()
        return
    assert result.found and result.path_steps == int(expected) == len(result.path) - 1
    path = indices(w, result)
    assert path[0] == w.initial and w.reached[path[-1]]
    for a, b in zip(path, path[1:]):
        axis = [k for k in range(3) if a[k] != b[k]]
        assert len(axis) == 1 and abs(a[axis[0]] - b[axis[0]]) == 1
        low = tuple(min(x, y) for x, y in zip(a, b))
        assert free[b] and not w.blocked_edge[(axis[0],) + low]
        assert not w.reached[a]
    assert result.valid
    assert_simulator_takes(w, path)
