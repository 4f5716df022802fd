"""A scene's world is the same whether the world builder skips the samples that cannot matter or reads them
all (tests/simulator/test_world_skipping.py holds the segment tests themselves equal)."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.kinematics.model import fit_model
from handeye.simulator.world import SimWorld, build_world
from handeye.study.rig import Rig
from handeye.vision import observe


@pytest.mark.parametrize("kinematics", ["table", "model"])
def test_a_scene_world_is_the_same_with_and_without_skipping(lab_table, kinematics):
    """problem 3's world from the lab's camera, on the shared table and on the model fitted to it (every
    pose known, as the online learner's worlds): every array equal to the bit."""
    table, _ = lab_table
    rig = Rig()
    image, initial = rig.photograph(rig.scene("problem3"))
    joints, known = (table.all_joints(), table.known) if kinematics == "table" else (fit_model(table).all_joints(), np.ones(table.shape, bool))
    args = (image, observe(image), joints, known, table.index(initial), table.ranges, table.step, kinematics)
    fast, every = build_world(*args), build_world(*args, skip=False)
    for name in SimWorld._ARRAYS:
        a, b = getattr(fast, name), getattr(every, name)
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
