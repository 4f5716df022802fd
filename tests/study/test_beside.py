"""The stages `reproduce` runs beside its main line (the ideal-robot gap, the planners, the accuracy
figures): on a pool they run while the main line goes on, each stored under the key `_stored` gives it,
and reloaded, not run again; without a pool they run at once, as a lap of the main line's clock."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

from handeye.study.database import Results
from handeye.study.reproduce import _Beside, _Clock, _stored

CALLS: list[tuple] = []


def _square(x, *, plus=0):
    CALLS.append((x, plus))
    return {"value": x * x + plus}


class _Threads:
    """A pool's ``call`` on threads; ``gate`` holds the work back until the test lets it go."""

    def __init__(self):
        self.executor = ThreadPoolExecutor(2)
        self.gate = threading.Event()

    def call(self, fn, *args):
        def run():
            self.gate.wait(10)
            return fn(*args)

        return self.executor.submit(run)


@pytest.fixture
def db(tmp_path):
    results = Results(tmp_path / "results.sqlite")
    yield results
    results.close()


def test_on_a_pool_the_stages_run_while_the_main_line_goes_on_and_are_stored_as_stored_stages(db):
    CALLS.clear()
    pool = _Threads()
    clock = _Clock(lambda m: None)
    beside = _Beside(db, pool, clock)
    beside.start("a", "square", _square, 3, plus=1)
    beside.start("b", "square", _square, 4)
    assert set(beside.pending) == {"a", "b"} and CALLS == []  # started, not finished: the main line was not held up
    pool.gate.set()
    done = beside.collect()
    assert done == {"a": {"value": 10}, "b": {"value": 16}} and not beside.pending
    assert list(beside.seconds) == ["a", "b"] and all(v >= 0 for v in beside.seconds.values())  # in the order started
    assert clock.timings == {}  # their time is their own, not a lap of the main line
    # stored as `_stored` stores the same call: that reloads it without running it
    CALLS.clear()
    assert _stored(db, "square", _square)(3, plus=1) == {"value": 10} and CALLS == []


def test_a_stored_stage_is_reloaded_not_run_again(db):
    _stored(db, "square", _square)(5)
    CALLS.clear()
    pool = _Threads()
    pool.gate.set()
    beside = _Beside(db, pool, _Clock(lambda m: None))
    beside.start("c", "square", _square, 5)
    assert not beside.pending and beside.collect() == {"c": {"value": 25}} and CALLS == [] and beside.seconds == {}


def test_without_a_pool_a_stage_runs_at_once_as_a_lap_of_the_main_line(db):
    CALLS.clear()
    clock = _Clock(lambda m: None)
    beside = _Beside(db, None, clock)
    beside.start("d", "square", _square, 2)
    assert CALLS == [(2, 0)] and "d" in clock.timings and beside.collect() == {"d": {"value": 4}}


def test_a_stage_that_fails_beside_fails_the_collection(db):
    pool = _Threads()
    pool.gate.set()
    beside = _Beside(db, pool, _Clock(lambda m: None))
    beside.start("e", "square", _square, "x")  # str * str: TypeError in the worker
    with pytest.raises(TypeError):
        beside.collect()
