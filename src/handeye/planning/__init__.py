"""Planning baselines for the GP's task, in the GP's own simulator.

- ``bfs`` (:mod:`handeye.planning.bfs`): breadth-first search over the
  5-degree lattice of poses under the simulator's move rules, the optimum:
  no robot program reaches the target in fewer moves.
- ``rrtconnect`` and ``prm`` (:mod:`handeye.planning.sampling`): OMPL's
  RRT-Connect and PRM in the continuous joint space with the same collision
  check (kinematics interpolated between lattice poses), a fixed time limit.

:func:`plan` runs one of them on a world; :func:`handeye.planning.scenes.plan_scene`
on a prepared scene (:func:`handeye.study.worlds.prepare`).
"""

from __future__ import annotations

import numpy as np

from handeye.planning.bfs import plan_bfs
from handeye.planning.result import METHODS, Plan
from handeye.planning.sampling import DEFAULT_TIME_LIMIT, plan_sampling
from handeye.simulator.world import SimWorld

__all__ = ["METHODS", "DEFAULT_TIME_LIMIT", "Plan", "plan", "plan_bfs"]


def plan(
    method: str,
    world: SimWorld,
    joints: np.ndarray | None = None,
    observation=None,
    *,
    time_limit: float = DEFAULT_TIME_LIMIT,
    seed: int = 1,
) -> Plan:
    """One planner on one world. ``joints`` (S, E, W, 4, 2) (the kinematics the
    world was built from) and ``observation`` (the scene image's
    :class:`handeye.vision.Observation`) are needed by the sampling planners
    only; ``time_limit`` [s] and ``seed`` (>= 1) likewise."""
    if method not in METHODS:
        raise ValueError(f"unknown planning method {method!r}: use one of {', '.join(METHODS)}")
    if method == "bfs":
        return plan_bfs(world)
    if joints is None or observation is None:
        raise ValueError(f"{method} plans in the continuous joint space: it needs the kinematics grid and the scene's observation")
    return plan_sampling(method, world, joints, observation, time_limit=time_limit, seed=seed)
