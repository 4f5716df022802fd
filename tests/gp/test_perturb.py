"""The perturbation model of robust evolution (beyond the paper) on small worlds worked out by hand:
perturbed starts, collision margins, slips, vision noise, and the exact run as its special case.

The hand-built worlds are (9, 9, 9) lattices whose fingertip at pose (s, e, w) sits at (10 s + w, 10 e) px,
with explicit obstacle clearances (half width 2 px), so that margins can be followed pose by pose.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handeye.gp.operators import grow_many
from handeye.program import parse
from handeye.simulator.execute import DEAD, EVALUATIONS, MOVES, OUTCOME_SIZE, PAIN, REACHED, Simulator, motion_commands_bound, pack_flags
from handeye.simulator.perturb import Episodes, Perturbation, flags_for_margin, sample_episodes, valid_starts
from handeye.simulator.world import SimWorld, build_world
from handeye.vision import Observation

HALF_WIDTH = 2.0


def grid_world(shape=(9, 9, 9), start=(4, 4, 4), target=(80.0, 40.0), radius=1.0, clearance=None, edge_clearance=None, out=(), known=None) -> SimWorld:
    """A hand-built world; ``clearance`` / ``edge_clearance``: {index: px} (all others 50 px, far from any obstacle)."""
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1)
    tip = np.stack([10.0 * grid[..., 0] + grid[..., 2], 10.0 * grid[..., 1]], -1)
    distance = np.hypot(tip[..., 0] - target[0], tip[..., 1] - target[1])
    known_mask = np.ones(shape, bool) if known is None else known
    pose_clearance = np.full(shape, 50.0, np.float32)
    for idx, value in (clearance or {}).items():
        pose_clearance[idx] = value
    edges = np.full((3,) + shape, 50.0, np.float32)
    for idx, value in (edge_clearance or {}).items():
        edges[idx] = value
    pose_clearance[~known_mask] = np.nan
    out_mask = ~known_mask
    for idx in out:
        out_mask[idx] = True
    collide = known_mask & (pose_clearance <= HALF_WIDTH)
    return SimWorld(
        known=known_mask, collide=collide, out=out_mask, see=np.ones(shape, bool), tip=tip, distance=distance,
        reached=(distance <= radius) & ~out_mask & ~collide, blocked_edge=edges <= HALF_WIDTH, initial=start,
        ranges=tuple((0.0, 5.0 * (n - 1)) for n in shape), step=5.0, target_center=target, target_radius=radius,
        half_width=HALF_WIDTH, kinematics="table", source_hash="test", clearance=pose_clearance, edge_clearance=edges,
    )


def exact(**kwargs) -> Perturbation:
    """A perturbation that changes nothing unless told."""
    values = dict(episodes=4, start_steps=(0, 0), slip=0.0, margin=0.0, distance_noise=0.0, reach_margin=0.0)
    values.update(kwargs)
    return Perturbation(**values)


# -- the perturbation's parameters ------------------------------------------------


@pytest.mark.parametrize(
    "field, value",
    [
        ("episodes", 0), ("episodes", 2.5), ("start_steps", (2, 1)), ("start_steps", (-1, 1)), ("start_steps", (1,)),
        ("slip", -0.1), ("slip", 1.5), ("slip", float("nan")), ("margin", -1.0), ("margin", float("inf")),
        ("distance_noise", -0.3), ("distance_noise", "loud"), ("reach_margin", -0.5), ("reach_margin", float("nan")),
    ],
)
def test_bad_perturbation_values_are_refused_naming_the_field(field, value):
    """Each parameter is checked, and the message names the parameter."""
    with pytest.raises(ValueError, match=field):
        Perturbation(**{field: value})


def test_defaults_are_the_documented_ones():
    """16 episodes, 1 to 2 steps per joint, 5% slips, a margin up to 2 px, 0.3 px distance noise, 1 px inside the rim."""
    p = Perturbation()
    assert (p.episodes, p.start_steps, p.slip, p.margin, p.distance_noise, p.reach_margin) == (16, (1, 2), 0.05, 2.0, 0.3, 1.0)
    assert p.to_json() == {"episodes": 16, "start_steps": [1, 2], "slip": 0.05, "margin": 2.0, "distance_noise": 0.3, "reach_margin": 1.0, "ranking": "solved"}
    assert (p.ranking, p.exact_generations) == ("solved", 0)


# -- starts ----------------------------------------------------------------------------


def test_starts_lie_one_or_two_steps_off_per_joint_and_are_valid():
    """Every start is 1 or 2 steps from the initial pose on each joint, in range, known, in view, clear
    (margin 0) and not on the target; the invalid poses near the start are never drawn; every valid one is."""
    initial = (4, 4, 4)
    bad = {(5, 5, 5): "collide", (3, 2, 6): "out", (2, 6, 3): "unknown", (6, 6, 6): "reached"}
    known = np.ones((9, 9, 9), bool)
    known[2, 6, 3] = False
    w = grid_world(start=initial, target=(66.0, 60.0), radius=0.5, clearance={(5, 5, 5): 1.5}, out=[(3, 2, 6)], known=known)
    assert w.reached[6, 6, 6] and w.collide[5, 5, 5]
    starts = sample_episodes(w, Perturbation(episodes=4000), np.random.default_rng(0)).starts
    offsets = np.abs(starts - np.array(initial))
    assert offsets.min() >= 1 and offsets.max() <= 2
    seen = {tuple(int(v) for v in p) for p in starts}
    assert not seen & set(bad)
    assert seen == {tuple(int(v) for v in p) for p in valid_starts(w, Perturbation())}
    assert len(seen) == 4**3 - 4
    assert {tuple(np.sign(p - np.array(initial))) for p in starts} == {(a, b, c) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)}


def test_starts_near_the_lattice_edge_stay_inside():
    """From a corner only the offsets that stay in the lattice are drawn."""
    w = grid_world(start=(0, 1, 8))
    starts = sample_episodes(w, Perturbation(episodes=500), np.random.default_rng(1)).starts
    assert set(starts[:, 0]) == {1, 2} and set(starts[:, 1]) == {0, 2, 3} and set(starts[:, 2]) == {6, 7}


def test_no_valid_start_falls_back_to_the_initial_pose():
    """When every candidate start collides, every episode starts at the initial pose, whatever the seed."""
    clearance = {}
    for d in [(a, b, c) for a in (-2, -1, 1, 2) for b in (-2, -1, 1, 2) for c in (-2, -1, 1, 2)]:
        clearance[tuple(4 + np.array(d))] = 0.5
    w = grid_world(clearance=clearance)
    assert valid_starts(w, Perturbation()).shape == (0, 3)
    for seed in (0, 1):
        episodes = sample_episodes(w, Perturbation(), np.random.default_rng(seed))
        assert (episodes.starts == np.array([4, 4, 4])).all()


def test_episodes_are_the_same_for_the_same_seed_and_differ_for_another():
    """Starts, margins, slips and noise all come from the generator."""
    w = grid_world()
    a = sample_episodes(w, Perturbation(), np.random.default_rng(5), commands=300)
    b = sample_episodes(w, Perturbation(), np.random.default_rng(5), commands=300)
    c = sample_episodes(w, Perturbation(), np.random.default_rng(6), commands=300)
    for name in ("starts", "margins", "slips", "noise"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
        assert not np.array_equal(getattr(a, name), getattr(c, name))
    assert a.slips.shape == (16, 300) and a.noise.shape == (16, 301)
    assert (a.margins >= 0).all() and (a.margins <= 2.0).all()
    assert 0.0 < a.slips.mean() < 0.1  # about 5%


def test_streams_exist_only_when_asked_for():
    """No slip, no noise: empty streams (the deterministic interpreter, cycle skipping on)."""
    episodes = sample_episodes(grid_world(), exact(margin=1.0), np.random.default_rng(0))
    assert episodes.slips.shape == (4, 0) and episodes.noise.shape == (4, 0) and not episodes.stochastic
    assert episodes.commands is None


# -- margins -------------------------------------------------------------------------


def test_margin_zero_flags_are_the_exact_flags():
    """At margin 0 the flags are pack_flags' bit for bit; clearances just inside the half width collide."""
    w = grid_world(clearance={(1, 2, 3): 2.0, (2, 2, 2): 1.0, (3, 3, 3): 2.0001}, edge_clearance={(0, 1, 1, 1): 2.0, (2, 4, 4, 4): 2.5})
    assert np.array_equal(flags_for_margin(w, 0.0), pack_flags(w))
    assert w.collide[1, 2, 3] and w.collide[2, 2, 2] and not w.collide[3, 3, 3]


def test_a_pose_just_clear_collides_at_a_1px_margin_but_not_at_0():
    """A pose 0.5 px clearer than the half width, and an edge 0.9 px clearer: free at margin 0, in contact at margin 1 px;
    the margin only adds contacts."""
    from handeye.simulator.execute import COLLIDE_BIT, EDGE_SHIFT

    w = grid_world(clearance={(5, 4, 4): 2.5}, edge_clearance={(1, 4, 4, 4): 2.9})
    f0, f1, f3 = flags_for_margin(w, 0.0), flags_for_margin(w, 1.0), flags_for_margin(w, 3.0)
    assert not f0[5, 4, 4] & COLLIDE_BIT and f1[5, 4, 4] & COLLIDE_BIT
    assert not (f0[4, 4, 4] >> (EDGE_SHIFT + 1)) & 1 and (f1[4, 4, 4] >> (EDGE_SHIFT + 1)) & 1
    assert np.array_equal(f0 & ~f1, np.zeros_like(f0)) and np.array_equal(f1 & ~f3, np.zeros_like(f1))
    # in a run: s- from (4,4,4) is a contact at margin 1 px, a move at 0
    sim = Simulator(w)
    program = parse("s-")
    for margin, moved in ((0.0, True), (1.0, False)):
        episode = Episodes([[4, 4, 4]], [margin], np.zeros((1, 0), bool), np.zeros((1, 0)))
        outcome = sim.run(program, episode=episode)
        assert (outcome.moves > 0) == moved
        assert outcome.trajectory[1:2] == (((25.0, 20.0, 20.0),) if moved else ())
    # e- from (4,4,4) crosses the edge (axis 1, kept at its lower end (4,4,4)): a move at 0, a contact at 1 px
    # (PAIN 5 each evaluation, stuck after 10)
    for margin, moves, pain in ((0.0, 4, 0), (1.0, 0, 50)):
        episode = Episodes([[4, 4, 4]], [margin], np.zeros((1, 0), bool), np.zeros((1, 0)))
        outcome = sim.run(parse("e-"), episode=episode)
        assert (outcome.moves, outcome.pain) == (moves, pain)


def test_unknown_poses_never_collide_at_any_margin():
    """An unknown pose is out of bound; its clearance is NaN and no margin makes it a contact."""
    from handeye.simulator.execute import COLLIDE_BIT, OUT_BIT

    known = np.ones((9, 9, 9), bool)
    known[0, 0, 0] = False
    w = grid_world(known=known)
    flags = flags_for_margin(w, 100.0)
    assert flags[0, 0, 0] & OUT_BIT and not flags[0, 0, 0] & COLLIDE_BIT


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), margin=st.floats(0.0, 4.0), reach_margin=st.sampled_from([0.0, 0.3, 1.0, 2.5]))
def test_the_simulators_compiled_margin_flags_are_the_reference_flags(seed, margin, reach_margin):
    """Simulator.flags_for_margin (execute.MarginFlags, one compiled pass) equals perturb.flags_for_margin bit for bit,
    on worlds with clearances near every limit, NaN (unknown) poses and a target several poses wide."""
    rng = np.random.default_rng(seed)
    shape = (5, 6, 7)
    known = rng.random(shape) > 0.1
    near = HALF_WIDTH + rng.choice([0.0, margin, 0.5, 1.0, 2.0, 4.0], size=shape) + rng.choice([-1e-6, 0.0, 1e-6], size=shape)
    clearance = {tuple(int(v) for v in idx): float(near[tuple(idx)]) for idx in np.argwhere(rng.random(shape) < 0.5)}
    edges = {(axis,) + tuple(int(v) for v in idx): float(near[tuple(idx)] + 0.25 * axis) for axis in range(3) for idx in np.argwhere(rng.random(shape) < 0.3)}
    w = grid_world(shape=shape, start=(2, 3, 3), target=(25.0, 30.0), radius=12.0, clearance=clearance, edge_clearance=edges, known=known)
    assert np.array_equal(Simulator(w).flags_for_margin(margin, reach_margin), flags_for_margin(w, margin, reach_margin))


# -- slips and noise -------------------------------------------------------------------


def test_slip_one_never_moves():
    """With every step slipping the arm never moves, gets no PAIN, and dies stuck after 10 evaluations."""
    w = grid_world()
    episodes = sample_episodes(w, exact(slip=1.0), np.random.default_rng(0), commands=1000)
    sim = Simulator(w)
    for text in ("s-", "(if-and s- e- w- s+)", "(if-not dec? s- e-)"):
        outcomes = sim.run_episodes([parse(text)], episodes)
        assert (outcomes[..., MOVES] == 0).all() and (outcomes[..., PAIN] == 0).all()
        assert (outcomes[..., DEAD] == 1).all() and (outcomes[..., EVALUATIONS] == 10).all()


def test_a_slip_is_one_command_lost():
    """s- from (4,4,4) toward the target at s=8 with command 1 slipping: 5 evaluations instead of 4, 4 moves."""
    w = grid_world(target=(84.0, 40.0))
    slips = np.zeros((1, 100), bool)
    slips[0, 1] = True
    outcome = Simulator(w).run(parse("s-"), episode=Episodes([[4, 4, 4]], [0.0], slips, np.zeros((1, 0))))
    assert outcome.reached and outcome.evaluations == 5 and outcome.moves == 4 and outcome.pain == 0
    assert outcome.trajectory[:3] == ((20.0, 20.0, 20.0), (25.0, 20.0, 20.0), (30.0, 20.0, 20.0))


def test_large_distance_noise_changes_what_inc_and_dec_report():
    """(if-not inc? s- s+) climbs straight to the target without noise (every step brings it closer, so inc? stays false).
    With 100 px of noise on each read inc? is often true and the arm wanders: outcomes differ in some episodes."""
    w = grid_world(start=(0, 4, 0), target=(80.0, 40.0))
    program = parse("(if-not inc? s- s+)")
    sim = Simulator(w)
    assert sim.run(program).reached and sim.run(program).moves == 8
    quiet = sim.run_episodes([program], Episodes.exact(w, 16))
    assert (quiet[0, :, REACHED] == 1).all() and (quiet[0, :, MOVES] == 8).all()
    noisy = sim.run_episodes([program], sample_episodes(w, exact(episodes=16, distance_noise=100.0), np.random.default_rng(3), commands=200))
    assert (noisy[0, :, MOVES] != 8).any()
    # noise of 0.3 px is far below the 10 px a shoulder step changes the distance by: nothing changes
    small = sim.run_episodes([program], sample_episodes(w, exact(episodes=16, distance_noise=0.3), np.random.default_rng(3), commands=200))
    assert np.array_equal(small, quiet)


def test_noise_flips_a_small_distance_change():
    """A wrist step moves the fingertip 1 px: with 5 px noise dec? after w- toward the target is sometimes false."""
    w = grid_world(start=(4, 4, 0), target=(48.0, 40.0), radius=0.5)
    program = parse("(if-not dec? s+ w-)")  # the first move is s+ (dec? false before any move)
    sim = Simulator(w)
    baseline = sim.run(program, trace=False)
    episodes = sample_episodes(w, exact(episodes=32, distance_noise=5.0), np.random.default_rng(0), commands=200)
    noisy = sim.run_episodes([program], episodes)[0]
    assert (noisy[:, MOVES] != baseline.moves).any() or (noisy[:, REACHED] != baseline.reached).any()


def test_streams_too_short_for_a_program_are_refused():
    """A program that may issue more motion commands than the episodes' streams hold is refused, with the length needed."""
    w = grid_world()
    episodes = sample_episodes(w, Perturbation(), np.random.default_rng(0), commands=50)
    with pytest.raises(ValueError, match="commands >= 100"):
        Simulator(w).run_episodes([parse("s-")], episodes)
    assert motion_commands_bound([parse("s-"), parse("(if-and s- e- w- hit?)")]) == 300


def test_starts_off_the_lattice_are_refused():
    w = grid_world()
    with pytest.raises(ValueError, match="lattice"):
        Simulator(w).run_episodes([parse("s-")], Episodes([[9, 0, 0]], [0.0], np.zeros((1, 0), bool), np.zeros((1, 0))))


def test_run_takes_a_start_or_an_episode_not_both():
    w = grid_world()
    episodes = Episodes.exact(w, 2)
    with pytest.raises(ValueError, match="not both"):
        Simulator(w).run(parse("s-"), start=(1, 1, 1), episode=episodes[0])
    with pytest.raises(ValueError, match="one episode"):
        Simulator(w).run(parse("s-"), episode=episodes)


# -- the exact run as a special case, and traced runs against batch runs --------------------------


def obstacle_world() -> SimWorld:
    clearance = {(5, 4, 4): 1.0, (4, 5, 4): 2.5, (3, 4, 5): 2.2, (5, 5, 4): 3.5, (6, 3, 4): 1.9}
    edges = {(0, 4, 3, 4): 2.4, (1, 4, 3, 4): 1.5, (2, 4, 4, 3): 3.0}
    return grid_world(target=(70.0, 30.0), radius=3.0, clearance=clearance, edge_clearance=edges, out=[(2, 4, 4)])


PROGRAMS = st.integers(0, 2**32 - 1).map(lambda seed: grow_many(np.random.default_rng(seed), 20, 3, 80))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(PROGRAMS)
def test_the_unperturbed_episode_is_the_exact_run(programs):
    """Slip 0, margin 0, noise 0, start at the initial pose: run_episodes gives run_many's outcomes bit for bit."""
    w = obstacle_world()
    sim = Simulator(w)
    episodes = sample_episodes(w, exact(episodes=3), np.random.default_rng(0))
    assert (episodes.starts == np.array(w.initial)).all()
    batch = sim.run_many(programs)
    robust = sim.run_episodes(programs, episodes)
    assert robust.shape == (20, 3, OUTCOME_SIZE)
    for k in range(3):
        assert np.array_equal(robust[:, k], batch)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(PROGRAMS, st.integers(0, 1000))
def test_traced_episode_runs_agree_with_batch_episode_runs(programs, seed):
    """With slips and noise on, the batch interpreter (which skips cycles only when runs are deterministic) gives the
    same outcomes as a traced run of each episode (which never skips): the shortcut is off when it would be wrong."""
    w = obstacle_world()
    sim = Simulator(w)
    perturbation = Perturbation(episodes=3, slip=0.3, margin=2.0, distance_noise=2.0)
    episodes = sample_episodes(w, perturbation, np.random.default_rng(seed), commands=motion_commands_bound(programs))
    batch = sim.run_episodes(programs, episodes)
    for i, program in enumerate(programs):
        for k in range(3):
            traced = sim.run(program, episode=episodes[k])
            vector = batch[i, k]
            assert (traced.reached, traced.dead, traced.evaluations, traced.moves, traced.pain) == (
                bool(vector[REACHED]), bool(vector[DEAD]), int(vector[EVALUATIONS]), int(vector[MOVES]), int(vector[PAIN]))
            assert len(traced.trajectory) == traced.moves + 1


def test_perturbed_starts_change_where_runs_start():
    """A traced episode starts at its own start."""
    w = obstacle_world()
    episodes = sample_episodes(w, Perturbation(episodes=5), np.random.default_rng(2), commands=200)
    for k in range(5):
        outcome = Simulator(w).run(parse("(if-not hit? s- e-)"), episode=episodes[k])
        assert outcome.trajectory[0] == w.pose(episodes.starts[k])


# -- a world built from an image: its clearance arrays -------------------------------------


def built_world():
    """A world from a synthetic 120 x 160 image: a block of obstacle pixels, a 3-link arm of 40, 30, 15 px."""
    height, width = 120, 160
    obstacles = np.zeros((height, width), bool)
    obstacles[20:50, 90:110] = True
    shape = (19, 25, 9)
    s = np.radians(np.arange(shape[0]) * 10.0)[:, None, None]
    e = np.radians(-120 + np.arange(shape[1]) * 10.0)[None, :, None]
    wr = np.radians(-40 + np.arange(shape[2]) * 10.0)[None, None, :]
    base = np.array([80.0, 110.0])
    angles = [s + 0 * e + 0 * wr, s + e + 0 * wr, s + e + wr]
    joints = np.zeros(shape + (4, 2))
    joints[..., 0, :] = base
    for j, (angle, length) in enumerate(zip(angles, (40.0, 30.0, 15.0))):
        joints[..., j + 1, 0] = joints[..., j, 0] + length * np.cos(angle)
        joints[..., j + 1, 1] = joints[..., j, 1] - length * np.sin(angle)
    known = np.ones(shape, bool)
    known[0, :3, :] = False
    joints[~known] = np.nan
    observation = Observation(
        joints=joints[9, 12, 4], target_center=np.array([130.0, 70.0]), target_radius=4.0,
        target_mask=np.zeros((height, width), bool), obstacle_mask=obstacles, arm_mask=np.zeros((height, width), bool),
    )
    image = np.full((height, width, 3), 200, np.uint8)
    return build_world(image, observation, joints, known, (9, 12, 4), ((0, 180), (-120, 120), (-40, 40)), 10.0, "table", "synthetic")


def test_a_built_world_keeps_its_clearances_behind_its_collisions(tmp_path):
    """collide is exactly clearance <= half width at known poses, blocked_edge exactly edge_clearance <= half width;
    both arrays are float32 and survive the cache; margin 0 flags are the exact flags."""
    w = built_world()
    assert w.clearance.dtype == np.float32 and w.edge_clearance.dtype == np.float32
    assert w.collide.any() and (~w.collide & w.known).any() and w.blocked_edge.any()
    with np.errstate(invalid="ignore"):
        assert np.array_equal(w.collide, w.known & (w.clearance.astype(float) <= w.half_width))
        assert np.array_equal(w.blocked_edge, w.edge_clearance.astype(float) <= w.half_width)
    assert np.isnan(w.clearance[~w.known]).all() and np.isfinite(w.clearance[w.known]).all()
    assert np.isnan(w.edge_clearance[0, -1]).all()  # no +1 shoulder edge from the last shoulder index
    assert np.array_equal(flags_for_margin(w, 0.0), pack_flags(w))
    more = flags_for_margin(w, 3.0)
    assert np.count_nonzero(more & 2) > np.count_nonzero(pack_flags(w) & 2)
    loaded = SimWorld.load(w.save(tmp_path / "world.npz"))
    assert np.array_equal(loaded.clearance, w.clearance, equal_nan=True)
    assert np.array_equal(loaded.edge_clearance, w.edge_clearance, equal_nan=True)


def test_a_world_cache_of_the_old_format_is_not_loaded(tmp_path):
    """Format 1 worlds had no clearance arrays: they are rebuilt, not loaded."""
    import json

    path = grid_world().save(tmp_path / "world.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(bytes(arrays["meta"]).decode())
    meta["format"] = 1
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(tmp_path / "old.npz", **arrays)
    assert SimWorld.load(tmp_path / "old.npz") is None
    assert SimWorld.load(path) is not None


def test_a_hand_built_world_without_clearances_gets_consistent_ones():
    """Without clearance arrays a world gets -inf where it collides and +inf elsewhere: no margin changes it."""
    from test_semantics import world

    w = world(collide=[(1, 3, 2)], blocked=[(0, (1, 2, 2))])
    assert w.clearance[1, 3, 2] == -np.inf and w.clearance[0, 0, 0] == np.inf
    assert np.array_equal(flags_for_margin(w, 10.0), pack_flags(w))


# -- the reach margin -----------------------------------------------------------------


def test_the_reach_margin_moves_the_goal_inside_the_rim():
    """Hand-worked: target at (80, 40), radius 3 px; from (8, 4, 5) (tip (85, 40), 5 px off) w+ walks the
    tip 1 px nearer per move. The exact rule stops at 3 px (2 moves); 1.5 px inside the rim, at 1 px
    (4 moves); a margin wider than the target never reaches (the walk ends at the joint's limit)."""
    from handeye.simulator.execute import REACHED_BIT

    w = grid_world(start=(8, 4, 5), radius=3.0)
    assert np.array_equal(flags_for_margin(w, 0.0, 0.0), pack_flags(w))
    ring = flags_for_margin(w, 0.0, 1.5)
    assert ring[8, 4, 1] & REACHED_BIT and not ring[8, 4, 2] & REACHED_BIT and pack_flags(w)[8, 4, 2] & REACHED_BIT
    sim = Simulator(w)
    for reach_margin, reached, moves in ((0.0, True, 2), (1.5, True, 4), (3.5, False, 5)):
        episode = Episodes([[8, 4, 5]], [0.0], np.zeros((1, 0), bool), np.zeros((1, 0)), reach_margin)
        outcome = sim.run(parse("w+"), episode=episode)
        assert (outcome.reached, outcome.moves) == (reached, moves), reach_margin
        assert outcome.final_distance == 5.0 - moves
    batch = sim.run_episodes([parse("w+")], Episodes([[8, 4, 5]] * 2, [0.0, 0.0], np.zeros((2, 0), bool), np.zeros((2, 0)), 1.5))
    assert batch[:, :, MOVES].tolist() == [[4.0, 4.0]]


def test_sampled_episodes_carry_the_perturbation_reach_margin():
    w = grid_world(start=(4, 4, 4))
    episodes = sample_episodes(w, exact(reach_margin=0.75), np.random.default_rng(0))
    assert episodes.reach_margin == 0.75 and episodes[1].reach_margin == 0.75
    assert Episodes.exact(w).reach_margin == 0.0
    with pytest.raises(ValueError, match="reach_margin"):  # checked where the episodes' settings are made
        exact(reach_margin=-1.0)
