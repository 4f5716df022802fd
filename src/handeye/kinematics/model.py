"""The mathematical model the paper argues against (its reference [15] and
earlier work [16]): planar forward kinematics with link lengths and joint
offsets, seen through a linear (affine) camera, fitted by least squares to the
same vision data as the look-up table.

Section 6: "We found that the run on the actual robot is not the same as the
run in the simulation. This is caused by the discrepancy in position
predicted by the kinematics model and the actual position of the robot arm."
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from handeye.geometry import lattice_axes, planar_chain
from handeye.kinematics.table import LookupTable

NOMINAL_UPPER_ARM = 150.0  # [mm] fixes the scale the affine camera could otherwise trade with the links


@dataclass(frozen=True)
class FittedModel:
    """Image position = A @ chain(pose + offsets; links) + b."""

    links: tuple[float, float, float]  # [mm]
    offsets: tuple[float, float, float]  # [deg] joint zero offsets
    affine: tuple[tuple[float, float, float], tuple[float, float, float]]  # [px/mm | px]
    ranges: tuple[tuple[float, float], ...]
    step: float
    rms_px: float  # residual of the fit

    def predict(self, poses: np.ndarray) -> np.ndarray:
        """(..., 3) poses [deg] to (..., 4, 2) image points [px]."""
        world = planar_chain(np.asarray(poses, dtype=np.float64) + np.asarray(self.offsets), np.asarray(self.links))
        a = np.asarray(self.affine)
        return world @ a[:, :2].T + a[:, 2]

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(len(a) for a in lattice_axes(np.asarray(self.ranges), self.step))  # type: ignore[return-value]

    def all_joints(self) -> np.ndarray:
        """(S, E, W, 4, 2) predicted shoulder, elbow, wrist, fingertip at every lattice pose."""
        grid = np.stack(np.meshgrid(*lattice_axes(np.asarray(self.ranges), self.step), indexing="ij"), axis=-1)
        return self.predict(grid).astype(np.float32)

    def to_json(self) -> str:
        return json.dumps({"links": self.links, "offsets": self.offsets, "affine": self.affine, "ranges": self.ranges, "step": self.step, "rms_px": self.rms_px})


def _unpack(x: np.ndarray):
    links = np.array([NOMINAL_UPPER_ARM, x[0], x[1]])
    offsets = x[2:5]
    affine = x[5:11].reshape(2, 3)
    return links, offsets, affine


def fit_model(table: LookupTable, *, max_poses: int = 20000, seed: int = 0) -> FittedModel:
    """Least-squares fit (scipy) of the model to the table's known poses."""
    from scipy.optimize import least_squares  # imported here: scipy.optimize is slow to import, and only a fit needs it

    known = np.argwhere(table.known)
    if len(known) < 10:
        raise ValueError("the table knows too few poses to fit a model")
    rng = np.random.default_rng(seed)
    if len(known) > max_poses:
        known = known[rng.choice(len(known), max_poses, replace=False)]
    axes = table.axes()
    poses = np.stack([axes[j][known[:, j]] for j in range(3)], axis=1)
    observed = np.concatenate([np.broadcast_to(table.shoulder, (len(known), 1, 2)), table.points[tuple(known.T)].astype(np.float64)], axis=1)

    # initial guess: nominal links, no offsets, an affine camera from the
    # observed points against the nominal chain (linear least squares)
    world0 = planar_chain(poses, np.array([150.0, 120.0, 50.0])).reshape(-1, 2)
    design = np.concatenate([world0, np.ones((len(world0), 1))], axis=1)
    affine0, *_ = np.linalg.lstsq(design, observed.reshape(-1, 2), rcond=None)
    x0 = np.concatenate([[120.0, 50.0], np.zeros(3), affine0.T.ravel()])

    def residuals(x):
        links, offsets, affine = _unpack(x)
        world = planar_chain(poses + offsets, links)
        return (world @ affine[:, :2].T + affine[:, 2] - observed).ravel()

    result = least_squares(residuals, x0, method="lm")
    links, offsets, affine = _unpack(result.x)
    rms = float(np.sqrt(np.mean(result.fun**2)))
    return FittedModel(
        links=tuple(float(v) for v in links),  # type: ignore[arg-type]
        offsets=tuple(float(v) for v in offsets),  # type: ignore[arg-type]
        affine=tuple(tuple(float(v) for v in row) for row in affine),  # type: ignore[arg-type]
        ranges=table.ranges,
        step=table.step,
        rms_px=rms,
    )
