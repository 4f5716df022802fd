"""The compile warm-up beside the sweep: started by table_for only when it sweeps, a process that compiles and
ends, and one that stop() ends at once."""

import numpy as np

import handeye.study.rig as rig_module
from handeye.lab.scene import load_scene
from handeye.study.rig import Rig, table_for
from handeye.study.warmup import Warmup, synthetic_world


def test_table_for_calls_on_sweep_only_when_it_sweeps(lab_table, monkeypatch):
    table, _ = lab_table
    swept = []
    monkeypatch.setattr(rig_module, "calibrate", lambda *args, **kwargs: swept.append("calibrate") or table)
    calls = []
    _, _, built = table_for(load_scene("problem1"), Rig(), on_sweep=lambda: calls.append(list(swept)))
    assert built and calls == [[]] and swept == ["calibrate"]  # called once, before the sweep
    _, _, built = table_for(load_scene("problem1"), Rig(), on_sweep=lambda: calls.append("again"))
    assert not built and calls == [[]]  # from the cache: no sweep, no call


def test_the_warm_up_process_compiles_and_ends():
    warmup = Warmup()
    warmup.start()
    warmup.start()  # a second start is the same process
    warmup.wait()
    assert warmup._process.exitcode == 0


def test_stop_ends_a_warm_up_at_once():
    warmup = Warmup()
    warmup.start()
    warmup.stop()
    assert not warmup._process.is_alive()
    Warmup().stop()  # never started: nothing to stop


def test_the_synthetic_world_is_a_world_a_gp_run_solves_in():
    from handeye.gp.evolve import GPConfig, evolve
    from handeye.simulator.execute import Simulator

    world = synthetic_world()
    assert world.collide.any() and not world.collide[world.initial] and np.isfinite(world.initial_distance)
    result = evolve(Simulator(world), GPConfig(population=20, generations=2, elite=4, crossover=8, addition=4, extension=4), seed=0)
    assert len(result.generations) == 2
