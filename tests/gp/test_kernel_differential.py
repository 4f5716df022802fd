"""Differential tests: the compiled kernel (linear code, cycle shortcut, one workspace per batch) against the
pure-Python reference interpreter in tests/reference.py, on random worlds and random programs, under every reading."""

import itertools
import os
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handeye.gp.operators import initial_population
from handeye.semantics import Semantics
from handeye.simulator.execute import CONTACTS, DEAD, EVALUATIONS, FINAL_DISTANCE, MOVES, PAIN, REACHED, SUM_DISTANCE, Simulator
from handeye.simulator.world import SimWorld

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from reference import reference_run  # noqa: E402

READINGS = [Semantics(termination=t, conditions=c) for t, c in itertools.product(("evaluation", "move"), ("eager", "short-circuit"))]


def random_world(seed: int, size: int = 6) -> SimWorld:
    rng = np.random.default_rng(seed)
    shape = (size, size, size)
    tip = rng.uniform(0, 100, shape + (2,))
    target = rng.uniform(20, 80, 2)
    distance = np.hypot(tip[..., 0] - target[0], tip[..., 1] - target[1])
    return SimWorld(
        known=np.ones(shape, bool), collide=rng.random(shape) < 0.15, out=rng.random(shape) < 0.1, see=rng.random(shape) < 0.6, tip=tip,
        distance=distance, reached=distance <= rng.uniform(5, 20), blocked_edge=rng.random((3,) + shape) < 0.1, initial=tuple(int(v) for v in rng.integers(0, size, 3)),
        ranges=((0, 5 * (size - 1)),) * 3, step=5.0, target_center=tuple(target), target_radius=10.0, half_width=2.0, kinematics="table", source_hash=f"random-{seed}",
    )


def agree(world, programs, semantics):
    batch = Simulator(world, semantics=semantics).run_many(programs)
    for vector, program in zip(batch, programs):
        ref = reference_run(world, program, semantics)
        got = {"reached": bool(vector[REACHED]), "dead": bool(vector[DEAD]), "evaluations": int(vector[EVALUATIONS]), "moves": int(vector[MOVES]),
               "contacts": int(vector[CONTACTS]), "pain": int(vector[PAIN])}
        want = {k: ref[k] for k in got}
        assert got == want, f"{semantics.label()}: {program.tolist()}"
        assert vector[SUM_DISTANCE] == pytest.approx(ref["sum_distance"], rel=1e-12, abs=1e-9)
        assert vector[FINAL_DISTANCE] == pytest.approx(ref["final_distance"], rel=1e-12)


@pytest.mark.parametrize("semantics", READINGS, ids=lambda s: s.label())
def test_differential_kernel_equals_reference_on_random_worlds(semantics):
    """200 random programs (5 to 80 symbols) on each of 6 random worlds, every termination and condition reading."""
    for seed in range(6):
        world = random_world(seed)
        programs = initial_population(np.random.default_rng(seed), 200, 5, 80)
        agree(world, programs, semantics)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), world_seed=st.integers(0, 50), reading=st.sampled_from(READINGS))
def test_differential_kernel_equals_reference_hypothesis(seed, world_seed, reading):
    agree(random_world(world_seed, size=5), initial_population(np.random.default_rng(seed), 10, 1, 120), reading)
