"""Benchmark: robot steps with the camera and vision in the loop, as the robot
trials run them (:mod:`handeye.act` on the lab's robot, used by the transfer,
robust-transfer and online studies).

Three figures per built-in problem, all CPU time of this one process
(``time.process_time``, OpenCV held to one thread as in the sweep's workers):

- ``step_us``: one robot step that moved, then a frame captured and the
  joints located in it (``LabRobot.step`` + ``capture`` + ``locate_joints``),
  over a random walk of ``--steps`` motion commands from the scene's initial
  pose; ``window_step_us``: the same walk as the robot trials read it, the
  frame exposed and read only where it matters (``LabRobot.step`` +
  ``exposure`` + ``locate_joints_window``), its readings checked equal to the
  whole frames';
- ``robot_ms``: a fresh lab robot (what every trial starts with), and
  ``observe_ms``: the controller's first look (target, obstacles, joints);
- ``trial_ms``: ``run_on_robot`` of ``--programs`` random programs (40 to 100
  symbols, seeded), each on a fresh robot, construction included, with the
  steps they moved.

``look_us``: where one look's CPU goes (problem 1, ``--steps`` moves of a random walk, each part timed
around its own call): the robot's step; the exposure (the true joints, the gain draw, the arm's outlines,
the box copied from the bench, the four anti-aliased fills, the box's lighting, the noise draws); the window
rendered with its noise; the marker mask; the contours, fills and weighed centres (``_locate``).

``digest`` hashes every reading (joints, trajectories, outcomes): the same
digest before and after a speed-up shows the runs are unchanged.

    .venv/bin/python benchmarks/robot.py [--steps 1000] [--programs 20]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time

import cv2
import numpy as np

from handeye.act import run_on_robot
from handeye.gp.operators import random_program
from handeye.lab.scene import BUILTIN, load_scene
from handeye.robot import MOTIONS
from handeye.study.rig import Rig
from handeye.vision import VisionError, locate_joints, observe


def walk(scene, steps: int, digest) -> dict:
    robot = Rig().robot(scene, seed=np.random.SeedSequence([5, 1]))
    rng = np.random.default_rng(11)
    names = sorted(MOTIONS)
    moved = unreadable = 0
    spent = 0.0
    commands = []
    for _ in range(steps):
        joint, direction = MOTIONS[names[rng.integers(len(names))]]
        commands.append((joint, direction))
        started = time.process_time()
        result = robot.step(joint, direction)
        if result.moved:
            try:
                joints = locate_joints(robot.capture())
            except VisionError:
                joints = None
        spent += time.process_time() - started
        if not result.moved:
            continue
        moved += 1
        if joints is None:
            unreadable += 1
            digest.update(b"unreadable")
        else:
            digest.update(joints.tobytes())
    return {"steps_moved": moved, "unreadable": unreadable, "step_us": round(spent / max(moved, 1) * 1e6, 1)} | window_walk(scene, commands)


def window_walk(scene, commands) -> dict:
    """The walk again on a twin robot read through its exposures (if it has them), each reading checked
    against the whole frame's from a third twin."""
    robot = Rig().robot(scene, seed=np.random.SeedSequence([5, 1]))
    if not getattr(robot, "exposes", False):
        return {}
    from handeye.vision import locate_joints_window, marker_candidates

    twin = Rig().robot(scene, seed=np.random.SeedSequence([5, 1]))
    candidates = marker_candidates(*robot.background_bounds())
    spent = 0.0
    moved = 0
    for joint, direction in commands:
        started = time.process_time()
        result = robot.step(joint, direction)
        if result.moved:
            try:
                joints = locate_joints_window(robot.exposure(), candidates)
            except VisionError as exc:
                joints = str(exc)
        spent += time.process_time() - started
        twin.step(joint, direction)
        if not result.moved:
            continue
        moved += 1
        try:
            whole = locate_joints(twin.capture())
        except VisionError as exc:
            whole = str(exc)
        assert (joints == whole) if isinstance(whole, str) else np.array_equal(joints.view(np.int64), whole.view(np.int64)), "a windowed reading differs"
    return {"window_step_us": round(spent / max(moved, 1) * 1e6, 1)}


def trials(scene, programs: int, digest) -> dict:
    rng = np.random.default_rng(23)
    texts = [random_program(rng) for _ in range(programs)]
    rig = Rig()
    construct = look = total = 0.0
    moves = commands = 0
    for k, program in enumerate(texts):
        started = time.process_time()
        robot = rig.robot(scene, seed=np.random.SeedSequence([7, k]))
        construct += time.process_time() - started
        started = time.process_time()
        first = observe(robot.capture())
        look += time.process_time() - started
        digest.update(first.joints.tobytes() + first.target_center.tobytes() + first.obstacle_mask.tobytes())
        started = time.process_time()
        robot = rig.robot(scene, seed=np.random.SeedSequence([7, k]))
        try:
            run = run_on_robot(robot, program)
        except VisionError as exc:
            digest.update(str(exc).encode())
            total += time.process_time() - started
            continue
        total += time.process_time() - started
        moves += run.moves
        commands += run.commands
        digest.update(json.dumps([run.reached, run.dead, run.evaluations, run.moves, run.commands, run.contacts, run.final_distance, run.trajectory]).encode())
    return {
        "robot_ms": round(construct / programs * 1e3, 2),
        "observe_ms": round(look / programs * 1e3, 2),
        "trial_ms": round(total / programs * 1e3, 1),
        "trial_moves": round(moves / programs, 1),
        "trial_commands": round(commands / programs, 1),
    }


def breakdown(scene, steps: int) -> dict:
    """Microseconds a look, part by part (see the module's text), over a random walk of ``steps`` commands."""
    import cv2 as _cv2

    from handeye.lab.camera import _fill_arm, _level, _offsets
    from handeye.vision import LAB_VISION, WINDOW_MARGIN, _locate, marker_binary

    robot = Rig().robot(scene, seed=np.random.SeedSequence([5, 1]))
    camera, backdrop = robot.camera, robot._backdrop
    rng = np.random.default_rng(3)
    names = sorted(MOTIONS)
    parts = dict.fromkeys(["step", "true_joints", "gain_draw", "outline", "box_copy", "fills", "lighting", "noise_draws", "window", "marker_mask", "locate"], 0.0)
    looks = 0
    draws = np.random.default_rng(99)
    clock = time.perf_counter
    for _ in range(steps):
        joint, direction = MOTIONS[names[rng.integers(len(names))]]
        t0 = clock()
        moved = robot.step(joint, direction).moved
        parts["step"] += clock() - t0
        if not moved:
            continue
        looks += 1
        # the exposure's own steps, as Camera.expose takes them (their draws from a long-lived twin generator, as the
        # robot's is: a fresh generator's first draws cost twice as much)
        t = [clock()]
        joints = robot.true_joints(); t.append(clock())
        level = _level(draws); t.append(clock())
        pixels, (x0, y0, x1, y1), _ = camera._arm_outline(joints, scene.arm, to_box=True); t.append(clock())
        box = backdrop.plain[y0:y1, x0:x1].copy(); t.append(clock())
        _fill_arm(box, [pixels[part] for part in camera._arm_template(scene.arm)[5]]); t.append(clock())
        _cv2.multiply(box, camera._vignette[y0:y1, x0:x1], scale=(1.0 + camera.params.gain_jitter * level / 2.0) / 255); t.append(clock())
        _level(draws), _offsets(draws); t.append(clock())
        exposure = robot.exposure()  # the real one (its draws from the robot's own generator), not timed
        t.append(clock())
        window, corner = exposure.window(WINDOW_MARGIN); t.append(clock())
        binary = marker_binary(window); t.append(clock())
        try:
            _locate(window, corner, exposure.shape, LAB_VISION, binary=binary, binary_corner=corner)
        except Exception:
            pass
        t.append(clock())
        for name, a, b in zip(["true_joints", "gain_draw", "outline", "box_copy", "fills", "lighting", "noise_draws"], t[:7], t[1:8]):
            parts[name] += b - a
        parts["window"] += t[9] - t[8]
        parts["marker_mask"] += t[10] - t[9]
        parts["locate"] += t[11] - t[10]
    return {name: round(value / max(looks, 1) * 1e6, 1) for name, value in parts.items()} | {"looks": looks}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--programs", type=int, default=20)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    digest = hashlib.sha256()
    walk(load_scene("problem1"), 50, hashlib.sha256())  # warm: imports, compiled code
    out = {}
    for name in BUILTIN:
        scene = load_scene(name)
        out[name] = walk(scene, args.steps, digest) | trials(scene, args.programs, digest)
    out["step_us_mean"] = round(float(np.mean([out[n]["step_us"] for n in BUILTIN])), 1)
    if all("window_step_us" in out[n] for n in BUILTIN):
        out["window_step_us_mean"] = round(float(np.mean([out[n]["window_step_us"] for n in BUILTIN])), 1)
    out["look_us"] = breakdown(load_scene("problem1"), args.steps)
    out["digest"] = digest.hexdigest()[:16]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
