"""From a prepared scene (:class:`handeye.study.worlds.PreparedScene`) to the
planners' inputs. Duck-typed on the prepared scene so that planning does not
import the study layer."""

from __future__ import annotations

import numpy as np

from handeye.planning.result import Plan
from handeye.vision import Observation, observe


def scene_inputs(prepared) -> tuple[np.ndarray, Observation]:
    """The kinematics grid (S, E, W, 4, 2) the scene's world was built from
    (the look-up table's, or the model fitted to it for a ``model`` world) and
    the observation of the scene's camera image."""
    if prepared.world.kinematics == "model":
        from handeye.kinematics.model import fit_model

        joints = fit_model(prepared.table).all_joints()
    else:
        joints = prepared.table.all_joints()
    return np.asarray(joints, dtype=np.float64), observe(prepared.image)


def plan_scene(method: str, prepared, *, time_limit: float | None = None, seed: int = 1) -> Plan:
    """:func:`handeye.planning.plan` on a prepared scene (which checks ``method``)."""
    from handeye.planning import DEFAULT_TIME_LIMIT, plan

    if method == "bfs":
        return plan(method, prepared.world)
    joints, observation = scene_inputs(prepared)
    return plan(method, prepared.world, joints, observation, time_limit=DEFAULT_TIME_LIMIT if time_limit is None else time_limit, seed=seed)
