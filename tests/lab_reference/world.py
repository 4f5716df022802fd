# Reference copy of src/handeye/lab/world.py as of commit 12b42e5, before the speed work
# (issue 15). Do not edit: tests/lab/test_lab_fast_path.py holds the fast path
# bit-equal to it. Only the imports of the other reference modules differ.
"""Ground-truth contact geometry of the lab: links as capsules against polygons.

Physics of the lab (issue: "the arm cannot pass through an obstacle"): a link
touches an obstacle when the distance from its centre line to the polygon is
below half the link's width. Links lie in stacked planes, so they never touch
each other.
"""

from __future__ import annotations

import numpy as np
import shapely

from handeye.robot import LINK_NAMES, Contact


def obstacle_geometries(polygons: list[np.ndarray]) -> np.ndarray:
    """Shapely polygons for a scene's obstacles (prepared for repeated queries)."""
    geoms = np.array([shapely.Polygon(p) for p in polygons], dtype=object)
    shapely.prepare(geoms)
    return geoms


def link_segments(joints: np.ndarray) -> np.ndarray:
    """(..., 3) shapely LineStrings of the three links from (..., 4, 2) joint positions."""
    joints = np.asarray(joints, dtype=np.float64)
    starts = joints[..., :3, :]
    ends = joints[..., 1:, :]
    coords = np.stack([starts, ends], axis=-2)  # (..., 3, 2, 2)
    flat = coords.reshape(-1, 2, 2)
    lines = shapely.linestrings(flat)
    return lines.reshape(joints.shape[:-2] + (3,))


def contacts(joints: np.ndarray, obstacles: np.ndarray, half_width: float) -> tuple[Contact, ...]:
    """Every (link, obstacle) pair in contact for one arm configuration."""
    if len(obstacles) == 0:
        return ()
    lines = link_segments(joints)  # (3,)
    hits = shapely.dwithin(lines[:, None], obstacles[None, :], half_width)
    return tuple(Contact(LINK_NAMES[i], int(k)) for i, k in zip(*np.nonzero(hits)))


def colliding(joints: np.ndarray, obstacles: np.ndarray, half_width: float) -> np.ndarray:
    """Boolean (...) array: does any link touch any obstacle, for many configurations."""
    joints = np.asarray(joints, dtype=np.float64)
    shape = joints.shape[:-2]
    if len(obstacles) == 0:
        return np.zeros(shape, dtype=bool)
    lines = link_segments(joints).reshape(-1)
    hit = np.zeros(lines.shape[0], dtype=bool)
    for obstacle in obstacles:
        hit |= shapely.dwithin(lines, obstacle, half_width)
    return hit.reshape(shape + (3,)).any(axis=-1)
