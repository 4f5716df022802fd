"""Building a simulated world (``build_world``: every sensor at every lattice pose, and the clearance of every
edge between neighbouring poses), the three problems on the table and on the model fitted to it (every pose
known, as the online learner's worlds, which it rebuilds every cycle), against another commit's world builder
loaded from git, in one process, alternated; every array asserted equal. Also this code without its skipping
(``skip=False``: every sample read), the control for what the skipping alone gives.

    .venv/bin/python benchmarks/world.py 7abb914 [--pairs 5]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from handeye.kinematics.model import fit_model
from handeye.simulator import world
from handeye.study.rig import Rig
from handeye.study.worlds import prepare
from handeye.vision import observe

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _paired import module_at, paired  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit", help="the commit whose world builder to compare with")
    parser.add_argument("--pairs", type=int, default=5)
    args = parser.parse_args()
    rows = []
    rig = Rig()
    with tempfile.TemporaryDirectory() as folder:
        old = module_at(args.commit, "src/handeye/simulator/world.py", Path(folder))
        for name in ("problem1", "problem2", "problem3"):
            prepared = prepare(name, kinematics="table", rig=rig, log=lambda m: None)
            table, image = prepared.table, prepared.image
            observation = observe(image)
            for kinematics, (joints, known) in (("table", (table.all_joints(), table.known)), ("model", (fit_model(table).all_joints(), np.ones(table.shape, bool)))):
                call = (image, observation, joints, known, prepared.world.initial, table.ranges, table.step, kinematics)
                built = {"new": world.build_world(*call), "old": old.build_world(*call), "every": world.build_world(*call, skip=False)}
                for key in world.SimWorld._ARRAYS:
                    a = getattr(built["new"], key)
                    for other in ("old", "every"):
                        b = getattr(built[other], key)
                        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{name} {kinematics}: {key} differs from {other}'s"
                against_old = paired({"new": lambda: world.build_world(*call), "old": lambda: old.build_world(*call)}, args.pairs)
                against_every = paired({"new": lambda: world.build_world(*call), "old": lambda: world.build_world(*call, skip=False)}, args.pairs)
                rows.append({"problem": name, "kinematics": kinematics, "against_commit": against_old, "against_every_sample": against_every})
                print(json.dumps(rows[-1]), flush=True)
    print(json.dumps({"commit": args.commit, "pairs": args.pairs, "rows": rows}))


if __name__ == "__main__":
    main()
