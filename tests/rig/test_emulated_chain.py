"""The whole chain on the emulated rig, with real I/O (pyserial on the emulator's pseudo-terminal, cv2.VideoCapture on
its MJPEG camera file): the sweep of a coarse lattice (tests/rig/bench.toml: 6 x 6 x 6 poses, 3 repeats), the world
from the rig's camera, an evolve, and the transfer of its best program; against the same chain on the LabRobot directly.

Two references. *The same arm, directly*: one LabRobot swept through the Robot interface with the moves the
emulated controller makes (one arm for the whole sweep; a chunk entered by a step), so that only the I/O
(pyserial, the camera file's JPEG) and the noise draws differ: the tables know the same poses, their
fingertips agree within 0.4 px on average and 1.2 px at worst, and their errors against the lab's ground truth
within 0.15 px. *The lab's own sweep* (a fresh robot for each shoulder angle, each entered by a reset that
approaches every joint anticlockwise, so its shoulder's backlash never alternates between repeats): the rig's
table is no worse against ground truth (it is better: on one arm the backlash averages out over the repeats),
and they agree within 1.0 px on average. The worlds, the rig's (its camera and table) against the lab's: the
initial fingertip and the target's centre within 0.5 px, the target's radius within 0.3 px, the obstacle's
pixels within 5%; the GP solves the problem in both; the rig's best program reaches the target on the emulated
robot (by its vision) and on a lab robot (by ground truth), as the lab's own does.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from handeye.gp.evolve import GPConfig, evolve
from handeye.kinematics.table import calibrate
from handeye.lab.arm import ServoParams
from handeye.lab.camera import Camera
from handeye.lab.robot import LabRobot
from handeye.program import parse, to_sexpr
from handeye.robot import Joint, RobotProxy
from handeye.simulator.execute import Simulator
from handeye.grading.groundtruth import kinematics_error, lattice_truth
from handeye.study.rig import Rig, open_rig, table_for
from handeye.study.transfer import transfer
from handeye.study.worlds import prepare
from handeye.vision import observe
from rig_helpers import BENCH

CONFIG = GPConfig(**{**GPConfig.scaled(100).__dict__, "generations": 5})


class OneArm(RobotProxy):
    """The lab's arm moved as the emulated controller moves it: one arm for the whole sweep, a reset one step away
    made as that step (the emulator's rule), so that it differs from the rig only in its I/O (pyserial, the camera
    file's JPEG) and its noise draws."""

    def reset(self, pose) -> None:
        change = [a - b for a, b in zip(pose, self.robot.commanded)]
        moved = [j for j, d in enumerate(change) if abs(d) > 1e-9]
        if len(moved) == 1 and abs(abs(change[moved[0]]) - 5.0) < 1e-9:
            self.robot.step(Joint(moved[0]), 1 if change[moved[0]] > 0 else -1)
        elif moved:
            self.robot.reset(pose)


def _table_figures(table, reference, truth) -> dict:
    both = table.known & reference.known
    gap = np.linalg.norm(table.points[both][:, 2] - reference.points[both][:, 2], axis=-1)
    error = kinematics_error(reference.all_joints(), both, truth, 320, 240)
    return {"known": int(both.sum()), "fingertip_gap_mean_px": round(float(gap.mean()), 3), "fingertip_gap_max_px": round(float(gap.max()), 3),
            "error_mean_px": round(error["mean_px"], 3), "error_max_px": round(error["max_px"], 3)}


@pytest.mark.slow
def test_emulated_chain_matches_the_lab(bench, rig_cache, emulate, tmp_path, monkeypatch):
    cache, rig_table, sweep_seconds = rig_cache
    truth = lattice_truth(bench, Camera(), ServoParams())
    same_arm = calibrate(lambda seed=None, arm=OneArm(LabRobot(bench.cleared(), seed=0)): arm, bench.arm.ranges, repeats=3)
    lab_table, _, _ = table_for(bench, Rig(), repeats=3, workers=1)
    rig_error = kinematics_error(rig_table.all_joints(), rig_table.known, truth, 320, 240)
    figures: dict = {"sweep_seconds": round(sweep_seconds, 1), "moves": rig_table.moves,
                     "rig_table": {"known": int(rig_table.known.sum()), "error_mean_px": round(rig_error["mean_px"], 3), "error_max_px": round(rig_error["max_px"], 3)},
                     "same_arm_directly": _table_figures(rig_table, same_arm, truth), "lab_sweep": _table_figures(rig_table, lab_table, truth)}

    # the tables
    assert rig_table.shape == lab_table.shape == (6, 6, 6) and rig_table.moves == same_arm.moves == lab_table.moves == 3 * 6 * (36 - 1) + 17
    assert (rig_table.known == same_arm.known).all() and (rig_table.known == lab_table.known).all()
    same, lab_sweep = figures["same_arm_directly"], figures["lab_sweep"]
    assert same["fingertip_gap_mean_px"] <= 0.4 and same["fingertip_gap_max_px"] <= 1.2, figures
    assert abs(rig_error["mean_px"] - same["error_mean_px"]) <= 0.15, figures
    assert rig_error["mean_px"] <= lab_sweep["error_mean_px"] and lab_sweep["fingertip_gap_mean_px"] <= 1.0, figures

    # the worlds: the lab's from its own camera, the rig's from the emulated camera, each on its own table
    lab = prepare(str(BENCH), rig=Rig())
    monkeypatch.setenv("HANDEYE_CACHE", str(cache))
    emulator = emulate(bench, seed=0)
    path = emulator.write_rig(tmp_path / "rig.toml", name="bench")
    with open_rig(str(path)) as rig:
        ours = prepare("bench", rig=rig)
        assert ours.table.content_hash() == rig_table.content_hash()
        seen_lab, seen_rig = observe(lab.image), observe(ours.image)
        w_lab, w_rig = lab.world, ours.world
        figures["worlds"] = {
            "initial_tip_gap_px": round(float(np.linalg.norm(w_lab.tip[w_lab.initial] - w_rig.tip[w_rig.initial])), 3),
            "target_centre_gap_px": round(float(np.linalg.norm(seen_lab.target_center - seen_rig.target_center)), 3),
            "target_radius_px": [round(seen_lab.target_radius, 3), round(seen_rig.target_radius, 3)],
            "obstacle_pixels": [int(seen_lab.obstacle_mask.sum()), int(seen_rig.obstacle_mask.sum())],
            "poses_on_the_target": [int(w_lab.reached.sum()), int(w_rig.reached.sum())],
            "poses_in_collision": [int(w_lab.collide.sum()), int(w_rig.collide.sum())],
        }
        assert w_lab.initial == w_rig.initial and figures["worlds"]["initial_tip_gap_px"] <= 0.5, figures
        assert figures["worlds"]["target_centre_gap_px"] <= 0.5 and abs(seen_lab.target_radius - seen_rig.target_radius) <= 0.3, figures
        assert abs(int(seen_lab.obstacle_mask.sum()) - int(seen_rig.obstacle_mask.sum())) <= 0.05 * seen_lab.obstacle_mask.sum(), figures

        # an evolve in each, and the transfer of the best programs
        runs = {name: evolve(Simulator(p.world), CONFIG, seed=1) for name, p in (("lab", lab), ("rig", ours))}
        figures["evolve"] = {name: {"solved_generation": r.solved_generation, "best_cost": round(r.best_cost, 1), "size": int(len(r.best_program))} for name, r in runs.items()}
        assert all(r.solved for r in runs.values()), figures
        best = to_sexpr(runs["rig"].best_solution)  # a solution in the rig's simulator (reached, no contact)
        on_rig = transfer(bench, [(0, best)], rig, seed=0, trials=1)["per_program"][0]["first"]
    on_lab = transfer(bench, [(0, best)], Rig(), seed=0, trials=1)["per_program"][0]["first"]
    lab_on_lab = transfer(bench, [(0, to_sexpr(runs["lab"].best_solution))], Rig(), seed=0, trials=1)["per_program"][0]["first"]
    figures["transfer"] = {"rig_program_on_the_rig": {k: on_rig[k] for k in ("success", "graded", "moves", "contacts")},
                           "rig_program_on_a_lab_robot": {k: on_lab[k] for k in ("success", "robot_reached", "moves", "contacts")} | {"miss_mm": round(on_lab["miss_mm"], 2)},
                           "lab_program_on_a_lab_robot": {k: lab_on_lab[k] for k in ("success", "moves")} | {"miss_mm": round(lab_on_lab["miss_mm"], 2)}}
    print("\nemulated chain against the lab's:", json.dumps(figures))
    # the fingertip ends on the target on the rig (by its vision) and on lab robots (by ground truth); a contact the
    # simulator did not predict (the reality gap) makes a run no solution under strict semantics, on either side alike
    assert on_rig["robot_reached"] and on_rig["graded"].startswith("vision"), figures
    assert on_rig["success"] == (on_rig["contacts"] == 0), figures
    assert on_lab["reached_mm"] and lab_on_lab["reached_mm"], figures
    assert Simulator(ours.world).run(parse(best)).reached
