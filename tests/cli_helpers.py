"""Helpers for the command-line tests (plain functions; fixtures live in the test files)."""

from __future__ import annotations

import numpy as np

from handeye.simulator.world import SimWorld


def tiny_world(source_hash: str = "tiny", reachable: bool = True) -> SimWorld:
    """A 5 x 5 x 5 lattice world (the semantics tests'): fingertip of pose (s, e, w) at (10 s, 10 e) px; the target at (40, 20),
    reached by s- from the start (0, 2, 2), or (``reachable=False``) nowhere."""
    shape = (5, 5, 5)
    grid = np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1)
    tip = np.stack([10.0 * grid[..., 0], 10.0 * grid[..., 1]], -1)
    distance = np.hypot(tip[..., 0] - 40.0, tip[..., 1] - 20.0)
    return SimWorld(
        known=np.ones(shape, bool), collide=np.zeros(shape, bool), out=np.zeros(shape, bool), see=np.ones(shape, bool), tip=tip,
        distance=distance, reached=(distance <= 1.0) & reachable, blocked_edge=np.zeros((3,) + shape, bool), initial=(0, 2, 2),
        ranges=((0, 20), (0, 20), (0, 20)), step=5.0, target_center=(40.0, 20.0), target_radius=1.0, half_width=2.0,
        kinematics="table", source_hash=source_hash,
    )
