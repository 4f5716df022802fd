"""The report's interactive viewer: the data it plays and the HTML it is.

For each problem (programs evolved on the look-up table) and each run, the
viewer has the run's learning curve with every generation's best program, each
program's trajectory in the simulator, and, for the program that went to the
robot, where the real arm went there. It is one ``<section>`` of plain HTML,
SVG and canvas, its JavaScript (``viewer.js`` beside this module) and data
embedded in the page: no server, no network, no build step.

The data is compact: a simulated trajectory is a list of ids into the
problem's table of visited poses (each pose's four joints once, in tenths of
a pixel), and every distinct program is played once.
"""

from __future__ import annotations

import base64
import json
from importlib import resources

import cv2
import numpy as np

from handeye.program import parse
from handeye.simulator.execute import Simulator

MAX_FRAMES = 600  # frames kept per trajectory; a longer run is cut (and says so)


class _Poses:
    """The table of lattice poses the viewer's trajectories pass through."""

    def __init__(self, joints: np.ndarray):
        self.joints = joints
        self.ids: dict[tuple[int, int, int], int] = {}
        self.flat: list[int] = []

    def id(self, index: tuple[int, int, int]) -> int:
        if index not in self.ids:
            self.ids[index] = len(self.ids)
            self.flat.extend(int(v) for v in np.round(np.asarray(self.joints[index], dtype=np.float64).reshape(-1) * 10))
        return self.ids[index]


def _jpeg(image: np.ndarray) -> str:
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 88])
    return "data:image/jpeg;base64," + base64.b64encode(data.tobytes()).decode()


def _last_solved(generations: list[dict]) -> int | None:
    solved = [g["generation"] for g in generations if g["solved"]]
    return solved[-1] if solved else None


def problem_data(name: str, world, image: np.ndarray, joints: np.ndarray, records: list[dict], robot_rows: list[dict], statistics: dict) -> dict:
    """One problem's viewer data.

    ``world``/``joints``: the simulated world and its kinematics grid (S, E, W,
    4, 2); ``records``: the runs as the results database returns them;
    ``robot_rows``: the transfer rows (with their ``film``); ``statistics``:
    the problem's Koza statistics (the performance curves).
    """
    simulator = Simulator(world)
    poses = _Poses(joints)
    programs: list[str] = []
    sims: list[dict] = []
    program_ids: dict[str, int] = {}

    def sim_of(text: str) -> int:
        if text in program_ids:
            return program_ids[text]
        outcome = simulator.run(parse(text), trace=True)
        path = [poses.id(world.index(p)) for p in outcome.trajectory[:MAX_FRAMES]]
        program_ids[text] = len(sims)
        programs.append(text)
        sims.append({"program": len(programs) - 1, "path": path, "reached": outcome.reached, "dead": outcome.dead,
                     "moves": outcome.moves, "evaluations": outcome.evaluations, "final_distance": round(outcome.final_distance, 1),
                     "truncated": len(outcome.trajectory) > MAX_FRAMES})
        return program_ids[text]

    by_run = {row["run"]: row for row in robot_rows}
    runs = []
    for record in records:
        generations = [{"g": g["generation"], "best": round(g["best_cost"], 1), "mean": round(g["mean_cost_top"], 1), "size": g["best_size"],
                        "solutions": g["solutions"], "sim": sim_of(g["best_program"]) if g.get("best_program") else None}
                       for g in record["generations"]]
        robot = None
        row = by_run.get(record["run"])
        if row is not None and row.get("film"):
            robot = {"sim": sim_of(row["program"]), "generation": _last_solved(record["generations"]),
                     "frames": row["film"]["frames"][:MAX_FRAMES], "contacts": row["film"]["contacts"][:MAX_FRAMES],
                     "success": bool(row["success"]), "robot_reached": bool(row["robot_reached"]), "contacts_total": int(row.get("contacts", 0)),
                     "miss_mm": None if row.get("miss_mm") is None else round(float(row["miss_mm"]), 1), "truncated": len(row["film"]["frames"]) > MAX_FRAMES}
        runs.append({"run": record["run"], "solved_generation": record["solved_generation"], "generations": generations, "robot": robot})
    return {
        "name": name,
        "image": _jpeg(image),
        "width": int(image.shape[1]),
        "height": int(image.shape[0]),
        "target": [round(world.target_center[0], 1), round(world.target_center[1], 1), round(world.target_radius, 1)],
        "poses": poses.flat,
        "programs": programs,
        "sims": sims,
        "runs": runs,
        "performance": {"generation": statistics["generation"], "p_success": statistics["p_success"], "i_koza": statistics["i_koza"],
                        "solved": statistics["solved"], "runs": statistics["runs"]},
    }


def section(problems: list[dict]) -> str:
    """The viewer as one HTML section, its script and data inline."""
    script = resources.files("handeye.presentation").joinpath("viewer.js").read_text(encoding="utf-8")
    data = json.dumps({"problems": problems}, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return f"""<section id="viewer"><h2>Viewer: watch the programs</h2>
<p>Choose a problem and a run. Left, the program in the simulator (the arm where the look-up table says it is); right, the same program on the
lab's robot (the arm where the camera really saw it, ground truth), when the run's program went to the robot. Where the two part is the reality gap.
Click a generation on the learning curve to see its best program. The faded arm is the camera image's, at the start; the white line is the fingertip's path;
red joints mark a step the robot refused by contact.</p>
<div class="v-controls">
<label>problem <select id="v-problem"></select></label>
<label>run <select id="v-run"></select></label>
<label>program <select id="v-program"></select></label>
</div>
<div class="v-stage">
<figure><canvas id="v-sim" width="480" height="360"></canvas><figcaption id="v-sim-caption"></figcaption></figure>
<figure><canvas id="v-robot" width="480" height="360"></canvas><figcaption id="v-robot-caption"></figcaption></figure>
</div>
<div class="v-controls">
<button id="v-play" type="button">play</button>
<button id="v-back" type="button" title="one frame back">&#9664;</button>
<button id="v-forward" type="button" title="one frame forward">&#9654;</button>
<input id="v-scrub" type="range" min="0" max="0" value="0" aria-label="frame">
<span id="v-frame">frame 0 / 0</span>
<label>speed <select id="v-speed"><option value="4">slow</option><option value="12" selected>normal</option><option value="40">fast</option></select></label>
</div>
<div class="v-panels">
<div><h3>Learning curve of this run</h3><svg id="v-learning" width="460" height="260" role="img" aria-label="learning curve"></svg></div>
<div><h3>Performance curves of this problem</h3><svg id="v-performance" width="460" height="260" role="img" aria-label="performance curves"></svg></div>
</div>
<h3 id="v-program-title">Program</h3>
<div class="v-tree"><svg id="v-tree" width="10" height="10" role="img" aria-label="program tree"></svg></div>
<pre id="v-sexpr"></pre>
<script type="application/json" id="viewer-data">{data}</script>
<script>{script}</script>
</section>"""


STYLE = """#viewer .v-controls{display:flex;gap:1em;align-items:center;flex-wrap:wrap;margin:.6em 0}
#viewer .v-stage,#viewer .v-panels{display:flex;gap:1em;flex-wrap:wrap}
#viewer figure{margin:0;width:482px}#viewer canvas{border:1px solid #bbb;width:480px;height:360px}
#viewer figcaption{min-height:3em}
#viewer #v-scrub{flex:1;min-width:200px}#viewer .v-tree{overflow:auto;max-height:420px;border:1px solid #ddd}
#viewer pre{white-space:pre-wrap;word-break:break-word;background:#f6f6f6;padding:.6em;font-size:85%}
#viewer svg text{font-family:sans-serif}#viewer h3{margin:.8em 0 .3em}"""
