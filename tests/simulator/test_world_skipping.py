"""The world builder's segment tests skip samples that cannot matter (issue 15: online learning rebuilds its
world every cycle); what they give must be :func:`_segment_clearance`'s and :func:`sight_clear`'s, to the bit,
on any clearance map and any segment."""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handeye.simulator.world import (
    _segment_clearance,
    _segment_least,
    _sight_clear_skipping,
    clearance_slopes,
    sight_clear,
)

H, W = 60, 80


def obstacle_map(rng: np.random.Generator, boxes: int) -> np.ndarray:
    """The clearance map of a few random boxes (as :func:`clearance_map` makes it: a distance transform)."""
    free = np.ones((H, W), np.uint8)
    for _ in range(boxes):
        x, y = rng.integers(0, W), rng.integers(0, H)
        free[y : y + rng.integers(1, 15), x : x + rng.integers(1, 15)] = 0
    return cv2.distanceTransform(free, cv2.DIST_L2, 5).astype(np.float32)


def segments(rng: np.random.Generator, count: int) -> np.ndarray:
    """Segments inside, across and outside the map's edges, some of them points or a pixel long."""
    ends = rng.uniform(-20, max(H, W) + 20, (count, 4))
    ends[: count // 8, 2:] = ends[: count // 8, :2]  # points
    ends[count // 8 : count // 4, 2:] = ends[count // 8 : count // 4, :2] + rng.uniform(-1, 1, (count // 4 - count // 8, 2))
    return ends


def agree(clearance: np.ndarray, ends: np.ndarray) -> None:
    slopes = clearance_slopes(clearance)
    for ax, ay, bx, by in ends:
        assert _segment_least(clearance, ax, ay, bx, by, *slopes) == _segment_clearance(clearance, ax, ay, bx, by), (ax, ay, bx, by)
        assert _sight_clear_skipping(clearance, ax, ay, bx, by, *slopes) == sight_clear(clearance, ax, ay, bx, by), (ax, ay, bx, by)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(0, 6))
def test_skipping_reads_the_least_of_a_distance_transform(seed, boxes):
    """Property: on obstacle maps (none, one, several boxes), every segment's least clearance and sight test
    are those of reading every sample."""
    rng = np.random.default_rng(seed)
    agree(obstacle_map(rng, boxes), segments(rng, 200))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.sampled_from([0.0, 0.5, 3.0, 40.0]))
def test_skipping_reads_the_least_of_any_map(seed, roughness):
    """Property: the bound comes from the map itself, so it holds on maps no distance transform makes: smooth
    ramps with noise of any size, zeros scattered in them, a constant map."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:H, 0:W]
    ramp = rng.uniform(0, 2) * x + rng.uniform(0, 2) * y + rng.uniform(0, 30)
    clearance = (ramp + roughness * rng.random((H, W))).astype(np.float32)
    clearance[rng.random((H, W)) < 0.002] = 0.0
    agree(clearance, segments(rng, 200))
    agree(np.full((H, W), 7.5, np.float32), segments(rng, 50))


def test_a_map_with_nan_or_infinity_skips_nothing():
    """A NaN or an infinity in the map makes the slopes infinite: every sample is read, as before."""
    rng = np.random.default_rng(3)
    clearance = obstacle_map(rng, 3)
    for bad in (np.nan, np.inf):
        broken = clearance.copy()
        broken[10, 10] = bad
        assert clearance_slopes(broken) == (np.inf, np.inf)
        agree(broken, segments(rng, 100))


def test_the_slopes_of_a_map_by_hand():
    """Rows and columns change by at most ``axis``, diagonal neighbours by at most ``diagonal``."""
    clearance = np.array([[0.0, 1.0, 2.0], [1.0, 1.0, 2.0], [2.0, 2.0, 5.0]], np.float32)
    assert clearance_slopes(clearance) == (3.0, 4.0)
    assert clearance_slopes(np.zeros((4, 4), np.float32)) == (0.0, 0.0)
