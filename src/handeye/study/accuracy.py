"""The vision and look-up-table figures of the documentation, measured inside ``handeye reproduce``.

What ``handeye eye-test problemN`` and ``handeye calibrate --json`` print,
gathered into one JSON block of results.json (``accuracy``) so that the
documentation's tables of both are printed from the release's results snapshot
(:mod:`handeye.presentation.markdown`) and cannot drift from the code:

- ``vision[problem]``: the eye test (:func:`handeye.grading.groundtruth.eye_test`),
  ``poses`` random collision-free in-view poses of the scene on the lab's robot
  of seed ``seed``, camera noise on;
- ``kinematics``: the fingertip error of the look-up table and of the fitted
  model against ground truth (:func:`handeye.grading.groundtruth.kinematics_error`),
  with the table's size and cost.

Ground truth is the lab's: a real rig has none, and this is skipped there.
"""

from __future__ import annotations

import numpy as np

from handeye.kinematics.model import fit_model
from handeye.kinematics.table import LookupTable
from handeye.lab.camera import Camera
from handeye.grading.groundtruth import eye_test, kinematics_error, lattice_truth
from handeye.study.rig import Rig

EYE_TEST_POSES = 2000  # the eye test's poses, as `handeye eye-test` takes by default


def accuracy(problems, table: LookupTable, rig: Rig = Rig(), *, poses: int = EYE_TEST_POSES, seed: int = 0) -> dict:
    """{"vision": {problem: eye test}, "kinematics": {...}} for the scenes ``problems`` and the table swept on the first one's arm."""
    return {"vision": {name: vision_accuracy(name, rig, poses=poses, seed=seed) for name in problems}, "kinematics": table_accuracy(problems[0], table, rig)}


def vision_accuracy(name: str, rig: Rig = Rig(), *, poses: int = EYE_TEST_POSES, seed: int = 0) -> dict:
    """The eye test of one scene (``accuracy``'s ``vision[name]``), on the rig's robot of seed ``seed``."""
    scene = rig.scene(name)
    return eye_test(scene, rig.robot(scene, seed=seed), poses=poses, seed=seed).to_json()


def table_accuracy(name: str, table: LookupTable, rig: Rig = Rig()) -> dict:
    """The fingertip error of ``table`` and of the model fitted to it against ground truth on scene ``name``'s arm
    (``accuracy``'s ``kinematics``), with the table's size and cost."""
    scene = rig.scene(name)
    truth = lattice_truth(scene, Camera(rig.camera), rig.servo)
    known = table.known
    width, height = rig.camera.width, rig.camera.height
    model = fit_model(table)

    def rounded(error: dict) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in error.items() if k != "grid_mean_px"} | {
            "grid_mean_px": [[None if v is None else round(v, 4) for v in row] for row in error["grid_mean_px"]]}

    return {
        "shape": [int(n) for n in table.shape],
        "poses": int(np.prod(table.shape)),
        "known": int(known.sum()),
        "repeats": int(table.repeats),
        "moves": int(table.moves),
        "table": rounded(kinematics_error(table.all_joints(), known, truth, width, height)),
        "model": rounded(kinematics_error(model.all_joints(), known, truth, width, height)),
    }
