"""numba's compile done once, beside the sweep: a cold start compiles the simulator's and GP's kernels in one
process while the sweep's workers render, so that the run pool's workers load them from numba's cache instead
of each compiling them (about 13 s for GP's and 9 s for the robust runs', twice as long with two compiling at
once).

The warm-up runs tiny GP, random-search and robust runs on a small synthetic world: the kernels are compiled
for their argument types, not their values, so these are the specialisations the real runs use. It changes no
result; if it fails, the workers compile as they did without it."""

from __future__ import annotations

import numpy as np

from handeye.processes import spawn_context


def synthetic_world():
    """A world from a synthetic 120 x 160 image: a block of obstacle pixels, a 3-link arm of 40, 30, 15 px."""
    from handeye.simulator.world import build_world
    from handeye.vision import Observation

    height, width = 120, 160
    obstacles = np.zeros((height, width), bool)
    obstacles[20:50, 90:110] = True
    shape = (19, 25, 9)
    s = np.radians(np.arange(shape[0]) * 10.0)[:, None, None]
    e = np.radians(-120 + np.arange(shape[1]) * 10.0)[None, :, None]
    wr = np.radians(-40 + np.arange(shape[2]) * 10.0)[None, None, :]
    joints = np.zeros(shape + (4, 2))
    joints[..., 0, :] = (80.0, 110.0)
    for j, (angle, length) in enumerate(zip((s + 0 * e + 0 * wr, s + e + 0 * wr, s + e + wr), (40.0, 30.0, 15.0))):
        joints[..., j + 1, 0] = joints[..., j, 0] + length * np.cos(angle)
        joints[..., j + 1, 1] = joints[..., j, 1] - length * np.sin(angle)
    known = np.ones(shape, bool)
    observation = Observation(joints=joints[9, 12, 4], target_center=np.array([130.0, 70.0]), target_radius=4.0,
                              target_mask=np.zeros((height, width), bool), obstacle_mask=obstacles, arm_mask=np.zeros((height, width), bool))
    image = np.full((height, width, 3), 200, np.uint8)
    return build_world(image, observation, joints, known, (9, 12, 4), ((0, 180), (-120, 120), (-40, 40)), 10.0, "table", "warm-up")


def compile_kernels() -> None:
    """Compile (or load from numba's cache) the kernels of GP, random-search and robust runs."""
    from handeye.gp.evolve import GPConfig, evolve
    from handeye.gp.random_search import random_search
    from handeye.simulator.execute import Simulator
    from handeye.simulator.perturb import Perturbation

    simulator = Simulator(synthetic_world())
    config = GPConfig(population=20, generations=2, elite=4, crossover=8, addition=4, extension=4)
    evolve(simulator, config, seed=0)
    random_search(simulator, config, seed=0)
    evolve(simulator, config, seed=0, perturbation=Perturbation())


class Warmup:
    """:func:`compile_kernels` in a process of its own, started by :meth:`start` and waited for by :meth:`wait`
    (it ends with its parent, and :meth:`stop` ends it at once)."""

    def __init__(self):
        self._process = None

    def start(self) -> None:
        if self._process is None:
            self._process = spawn_context().Process(target=compile_kernels, name="handeye-warm-up", daemon=True)
            self._process.start()

    def wait(self) -> None:
        if self._process is not None:
            self._process.join()

    def stop(self) -> None:
        if self._process is not None and self._process.is_alive():
            self._process.terminate()
            self._process.join()
