"""Benchmark: how well vision reads the lab's frames saved as JPEG, as a webcam's MJPEG stream gives them.

At random collision-free poses with all joints in view (as ``eye-test`` picks them, camera noise on), each
frame is read as it is (lossless) and after a JPEG round trip at each quality. For each quality: the frames
read, the frames refused by cause (marker count, the fingertip's triangle, a marker at the border, no
target), and the largest and 99th-percentile distance of the joints read from those read in the lossless
frame (so the JPEG's own error, not vision's).

    .venv/bin/python benchmarks/jpeg_frames.py [--poses 1500] [--qualities 90 80 60 40] [--json]
"""

from __future__ import annotations

import argparse
import collections
import json

import cv2
import numpy as np

from handeye.lab.scene import load_scene
from handeye.grading.groundtruth import in_view_poses
from handeye.study.rig import Rig
from handeye.vision import VisionError, locate_joints


def _cause(error: VisionError) -> str:
    text = str(error)
    if "joint markers found" in text or "no joint markers" in text:
        return "marker count"
    if "triangular" in text:
        return "fingertip triangle"
    if "border" in text:
        return "at the border"
    return error.missing


def measure(scene_name: str, poses: int, qualities: list[int], seed: int = 0) -> dict:
    scene = load_scene(scene_name)
    robot = Rig().robot(scene, seed=seed)
    read = collections.Counter()
    causes = {q: collections.Counter() for q in [0, *qualities]}
    errors: dict[int, list[float]] = {q: [] for q in qualities}
    used = 0
    for _ in in_view_poses(scene, robot, poses, seed):
        used += 1
        frame = robot.capture()
        try:
            lossless = locate_joints(frame)
            read[0] += 1
        except VisionError as exc:
            causes[0][_cause(exc)] += 1
            lossless = None
        for q in qualities:
            jpeg = cv2.imdecode(cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, q])[1], cv2.IMREAD_COLOR)
            try:
                joints = locate_joints(jpeg)
                read[q] += 1
                if lossless is not None:
                    errors[q].extend(np.hypot(*(joints - lossless).T).tolist())
            except VisionError as exc:
                causes[q][_cause(exc)] += 1
    out = {"scene": scene_name, "poses": used, "lossless": {"read": read[0], "refused": dict(causes[0])}}
    for q in qualities:
        e = np.asarray(errors[q]) if errors[q] else np.array([np.nan])
        out[f"q{q}"] = {"read": read[q], "refused": dict(causes[q]), "p99_shift_px": round(float(np.percentile(e, 99)), 3), "max_shift_px": round(float(e.max()), 3)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=1500)
    parser.add_argument("--qualities", type=int, nargs="+", default=[90, 80, 60, 40])
    parser.add_argument("--scenes", nargs="+", default=["problem1", "problem2", "problem3"])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = [measure(s, args.poses, args.qualities) for s in args.scenes]
    if args.json:
        print(json.dumps(results, indent=2))
        return
    for r in results:
        print(f"{r['scene']}: {r['poses']} poses; lossless {r['lossless']['read']} read {r['lossless']['refused']}")
        for q in args.qualities:
            x = r[f"q{q}"]
            print(f"  JPEG q{q}: {x['read']} read, refused {x['refused']}, joints moved p99 {x['p99_shift_px']} px, max {x['max_shift_px']} px")


if __name__ == "__main__":
    main()
