"""A pure-Python reference interpreter of the robot program semantics
(docs/semantics.md), written straight from the text, for differential tests
of the compiled kernel (handeye.simulator.execute) and for its benchmark.

It reads the SimWorld's own arrays (not the kernel's packed flags), walks the
tree recursively, stops a run by an exception, and never skips a cycle: it
plays every evaluation. It is slow on purpose-free grounds: clarity first.
"""

from __future__ import annotations

import math

import numpy as np

from handeye.program import ARITY, FIRST_FUNCTION, IF_AND, IF_OR, SYMBOLS
from handeye.semantics import DEFAULT, Semantics
from handeye.simulator.execute import RunLimits
from handeye.simulator.world import SimWorld

MOTION = {"s+": (0, -1), "s-": (0, +1), "e+": (1, -1), "e-": (1, +1), "w+": (2, -1), "w-": (2, +1)}


class _Stop(Exception):
    pass


def reference_run(world: SimWorld, program: np.ndarray, semantics: Semantics = DEFAULT, limits: RunLimits = RunLimits()) -> dict:
    program = [int(c) for c in program]
    ends = [0] * len(program)
    for i in range(len(program) - 1, -1, -1):
        j = i + 1
        for _ in range(ARITY[program[i]]):
            j = ends[j]
        ends[i] = j
    shape = world.shape
    pose = tuple(int(v) for v in world.initial)
    state = {"pose": pose, "pain": 0, "inc": False, "dec": False, "out": False, "moves": 0, "contacts": 0, "sum": 0.0, "reached": False, "dead": False}

    def on_target(p):
        return bool(world.reached[p])

    def check():
        if on_target(state["pose"]):
            state["reached"] = True
            raise _Stop
        if state["pain"] > limits.max_pain:
            state["dead"] = True
            raise _Stop

    def motion(name):
        axis, direction = MOTION[name]
        here = state["pose"]
        there = list(here)
        there[axis] += direction
        there = tuple(there)
        state["inc"] = state["dec"] = False
        hit = False
        low = here if direction > 0 else there  # the edge is kept at its lower end
        if not all(0 <= there[k] < shape[k] for k in range(3)):
            state["out"] = True
        elif world.collide[there] or world.blocked_edge[(axis,) + low]:  # contact first, even into a pose out of view
            state["out"] = False
            hit = True
            state["contacts"] += 1
        elif world.out[there]:
            state["out"] = True
        else:
            state["out"] = False
            a, b = world.tip[here], world.tip[there]
            state["sum"] += math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2)
            d0, d1 = world.distance[here], world.distance[there]
            state["inc"], state["dec"] = d1 > d0, d1 < d0
            state["pose"] = there
            state["moves"] += 1
        state["pain"] = state["pain"] + limits.pain_hit if hit else max(0, state["pain"] - limits.pain_relief)
        if semantics.every_move:
            check()
        return True

    def evaluate(i):
        code = program[i]
        if code < FIRST_FUNCTION:
            name = SYMBOLS[code]
            if name in MOTION:
                return motion(name)
            if name == "hit?":
                return state["pain"] != 0
            if name == "see?":
                return bool(world.see[state["pose"]])
            if name == "inc?":
                return state["inc"]
            if name == "dec?":
                return state["dec"]
            return state["out"]
        a = i + 1
        b = ends[a]
        c = ends[b]
        if code in (IF_AND, IF_OR):
            d = ends[c]
            first = evaluate(a)
            if semantics.eager:
                second = evaluate(b)
                test = (first and second) if code == IF_AND else (first or second)
            elif code == IF_AND:
                test = first and evaluate(b)
            else:
                test = first or evaluate(b)
            return evaluate(c) if test else evaluate(d)
        return evaluate(c) if evaluate(a) else evaluate(b)  # if-not: the second argument when the first is false

    evaluations = 0
    stuck = 0
    if on_target(pose):
        state["reached"] = True
    else:
        try:
            while evaluations < limits.max_evaluations:
                evaluations += 1
                before = state["pose"]
                evaluate(0)
                if not semantics.every_move:
                    check()
                if state["pose"] == before:
                    stuck += 1
                    if stuck >= limits.stuck:
                        state["dead"] = True
                        break
                else:
                    stuck = 0
        except _Stop:
            pass
    final = state["pose"]
    return {
        "reached": state["reached"], "dead": state["dead"], "evaluations": evaluations, "moves": state["moves"], "contacts": state["contacts"],
        "pain": state["pain"], "sum_distance": state["sum"], "final_distance": float(world.distance[final]), "not_see": not bool(world.see[final]), "final": final,
    }
