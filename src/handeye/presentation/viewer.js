// The report's viewer (handeye.study.viewer): plain JavaScript over the JSON
// embedded in the page; no library, no network.
(function () {
  "use strict";
  const DATA = JSON.parse(document.getElementById("viewer-data").textContent);
  const SVG = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);
  const state = { problem: 0, run: 0, program: null, frame: 0, playing: false, timer: null, images: {} };

  // -- helpers ---------------------------------------------------------------
  function el(tag, attrs, parent) {
    const node = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }
  function option(select, value, text) {
    const o = document.createElement("option");
    o.value = String(value);
    o.textContent = text;
    select.appendChild(o);
  }
  function problem() { return DATA.problems[state.problem]; }
  function run() { return problem().runs[state.run]; }

  // The program shown: a generation's best, or the program that went to the robot.
  function programs() {
    const r = run();
    const list = r.generations.map((g) => ({ key: "g" + g.g, label: "best of generation " + g.g + (g.solutions ? " (solved)" : ""), sim: g.sim, generation: g.g, robot: null }));
    if (r.robot) list.push({ key: "robot", label: "sent to the robot: best solution of generation " + r.robot.generation, sim: r.robot.sim, generation: r.robot.generation, robot: r.robot });
    return list;
  }
  function current() {
    const list = programs();
    return list.find((p) => p.key === state.program) || list[list.length - 1];
  }
  function simFrames(p) {
    const pb = problem();
    const sim = pb.sims[p.sim];
    return sim.path.map((id) => pb.poses.slice(id * 8, id * 8 + 8).map((v) => v / 10));
  }
  function robotFor(p) {
    // the robot ran one program per run: show it beside any generation whose best is that program
    const r = run();
    if (!r.robot) return null;
    return p.sim === r.robot.sim ? r.robot : null;
  }
  function frameCount() {
    const p = current();
    const robot = robotFor(p);
    return Math.max(simFrames(p).length, robot ? robot.frames.length : 0);
  }

  // -- the arm ---------------------------------------------------------------
  function image(pb) {
    if (!state.images[pb.name]) {
      const img = new Image();
      img.onload = () => draw();
      img.src = pb.image;
      state.images[pb.name] = img;
    }
    return state.images[pb.name];
  }
  function paint(canvas, frames, contacts, colour, k) {
    const pb = problem();
    const ctx = canvas.getContext("2d");
    const sx = canvas.width / pb.width, sy = canvas.height / pb.height;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    const img = image(pb);
    if (img.complete && img.naturalWidth) {
      ctx.globalAlpha = 0.65;
      ctx.drawImage(img, 0, 0, canvas.width, canvas.height);
      ctx.globalAlpha = 1;
    }
    ctx.setTransform(sx, 0, 0, sy, 0, 0);
    const [tx, ty, tr] = pb.target;
    ctx.strokeStyle = "#c00";
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.arc(tx, ty, tr, 0, 2 * Math.PI);
    ctx.stroke();
    if (!frames || !frames.length) return;
    const i = Math.min(k, frames.length - 1);
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 1.2;
    ctx.beginPath();
    for (let j = 0; j <= i; j++) {
      const f = frames[j];
      if (j === 0) ctx.moveTo(f[6], f[7]); else ctx.lineTo(f[6], f[7]);
    }
    ctx.stroke();
    const f = frames[i];
    ctx.strokeStyle = colour;
    ctx.lineWidth = 3;
    ctx.lineCap = "round";
    ctx.beginPath();
    ctx.moveTo(f[0], f[1]);
    for (let j = 1; j < 4; j++) ctx.lineTo(f[2 * j], f[2 * j + 1]);
    ctx.stroke();
    const hit = contacts && contacts[i] > 0;
    ctx.fillStyle = hit ? "#e00" : "#222";
    for (let j = 0; j < 4; j++) {
      ctx.beginPath();
      ctx.arc(f[2 * j], f[2 * j + 1], hit ? 3 : 2, 0, 2 * Math.PI);
      ctx.fill();
    }
  }
  function draw() {
    const p = current();
    const pb = problem();
    const sim = pb.sims[p.sim];
    const frames = simFrames(p);
    const robot = robotFor(p);
    const n = frameCount();
    state.frame = Math.min(state.frame, Math.max(0, n - 1));
    paint($("v-sim"), frames, null, "#b03ad0", state.frame);
    paint($("v-robot"), robot ? robot.frames : null, robot ? robot.contacts : null, "#3cc83c", state.frame);
    $("v-sim-caption").textContent = "simulator: " + (sim.reached ? "reaches the target" : sim.dead ? "dies" : "does not reach the target") +
      " in " + sim.moves + " moves" + (sim.truncated ? " (first " + frames.length + " frames shown)" : "");
    $("v-robot-caption").textContent = robot
      ? "robot: " + (robot.success ? "succeeds" : "fails") + (robot.miss_mm === null ? " (a real rig: no ground truth; its own vision " : " (fingertip " + robot.miss_mm + " mm from the target's centre; its own vision ") +
        (robot.robot_reached ? "saw it reach" : "did not see it reach") + "), " + (robot.frames.length - 1) + " moves, " + robot.contacts_total + " contacts"
      : "robot: this program was not run on the robot (choose the program sent to the robot)";
    const scrub = $("v-scrub");
    scrub.max = String(Math.max(0, n - 1));
    scrub.value = String(state.frame);
    $("v-frame").textContent = "frame " + state.frame + " / " + Math.max(0, n - 1);
    document.body.dataset.frame = String(state.frame);
  }

  // -- charts ----------------------------------------------------------------
  function chart(svg, series, opts) {
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    const W = +svg.getAttribute("width"), H = +svg.getAttribute("height");
    const m = { l: 58, r: opts.right ? 58 : 12, t: 12, b: 36 };
    const xs = series.flatMap((s) => s.xs);
    const x0 = Math.min(...xs), x1 = Math.max(...xs, x0 + 1);
    const X = (x) => m.l + (x - x0) / (x1 - x0) * (W - m.l - m.r);
    const axis = (values) => {
      const v = values.filter((y) => y !== null && isFinite(y));
      const lo = Math.min(0, ...v), hi = Math.max(...v, lo + 1);
      return [lo, hi];
    };
    const left = axis(series.filter((s) => !s.right).flatMap((s) => s.ys));
    const right = axis(series.filter((s) => s.right).flatMap((s) => s.ys));
    const Y = (y, r) => { const [lo, hi] = r ? right : left; return H - m.b - (y - lo) / (hi - lo) * (H - m.t - m.b); };
    el("line", { x1: m.l, y1: H - m.b, x2: W - m.r, y2: H - m.b, stroke: "#444" }, svg);
    el("line", { x1: m.l, y1: m.t, x2: m.l, y2: H - m.b, stroke: "#444" }, svg);
    for (let x = Math.ceil(x0); x <= x1; x++) {
      el("line", { x1: X(x), y1: H - m.b, x2: X(x), y2: H - m.b + 4, stroke: "#444" }, svg);
      el("text", { x: X(x), y: H - m.b + 15, "text-anchor": "middle", "font-size": 10 }, svg).textContent = x;
    }
    const ticks = (r, side) => {
      for (let k = 0; k <= 4; k++) {
        const y = r[0] + (r[1] - r[0]) * k / 4;
        const t = el("text", { x: side ? W - m.r + 4 : m.l - 4, y: Y(y, side) + 3, "text-anchor": side ? "start" : "end", "font-size": 10 }, svg);
        t.textContent = Math.abs(y) >= 1000 ? Math.round(y / 100) / 10 + "k" : Math.abs(y) >= 10 ? Math.round(y) : Math.round(y * 100) / 100;
      }
    };
    ticks(left, false);
    if (opts.right) ticks(right, true);
    el("text", { x: (W + m.l - m.r) / 2, y: H - 4, "text-anchor": "middle", "font-size": 11 }, svg).textContent = opts.xlabel;
    el("text", { x: 12, y: m.t + 6, "font-size": 11, transform: "rotate(-90 12 " + (m.t + 6) + ")", "text-anchor": "end" }, svg).textContent = opts.ylabel;
    if (opts.right) el("text", { x: W - 4, y: m.t + 6, "font-size": 11, transform: "rotate(-90 " + (W - 4) + " " + (m.t + 6) + ")", "text-anchor": "end" }, svg).textContent = opts.right;
    if (opts.marker !== undefined && opts.marker !== null) {  // under the points, and never in the way of a click
      el("line", { x1: X(opts.marker), y1: m.t, x2: X(opts.marker), y2: H - m.b, stroke: "#999", "stroke-dasharray": "3 3", "pointer-events": "none" }, svg);
    }
    series.forEach((s, n) => {
      const pts = s.xs.map((x, i) => [x, s.ys[i]]).filter((p) => p[1] !== null && isFinite(p[1]));
      if (pts.length) el("polyline", { points: pts.map((p) => X(p[0]) + "," + Y(p[1], s.right)).join(" "), fill: "none", stroke: s.colour, "stroke-width": 2, "stroke-dasharray": s.dash || "" }, svg);
      pts.forEach((p) => {
        const c = el("circle", { cx: X(p[0]), cy: Y(p[1], s.right), r: opts.selected === p[0] ? 6 : 3.5, fill: s.colour, class: "v-point", "data-x": p[0] }, svg);
        if (opts.onClick) { c.style.cursor = "pointer"; c.addEventListener("click", () => opts.onClick(p[0])); }
      });
      el("text", { x: m.l + 8, y: m.t + 12 + 13 * n, "font-size": 10, fill: s.colour }, svg).textContent = s.name;
    });
  }
  function learning() {
    const r = run();
    const p = current();
    chart($("v-learning"), [
      { name: "best cost", xs: r.generations.map((g) => g.g), ys: r.generations.map((g) => g.best), colour: "#1f77b4" },
      { name: "mean cost of the best 40", xs: r.generations.map((g) => g.g), ys: r.generations.map((g) => g.mean), colour: "#ff7f0e", dash: "5 3" },
    ], { xlabel: "generation (click one)", ylabel: "cost", selected: p.generation, marker: r.solved_generation, onClick: (g) => { state.program = "g" + g; select(); } });
  }
  function performance() {
    const perf = problem().performance;
    chart($("v-performance"), [
      { name: "P(M,i): share of runs solved", xs: perf.generation, ys: perf.p_success, colour: "#1f77b4" },
      { name: "I(M,i,z): individuals to process (Koza)", xs: perf.generation, ys: perf.i_koza, colour: "#d62728", dash: "5 3", right: true },
    ], { xlabel: "generation i (" + perf.solved + " of " + perf.runs + " runs solved)", ylabel: "P(M,i)", right: "I(M,i,z)" });
  }

  // -- the program -----------------------------------------------------------
  function parse(text) {
    const tokens = text.replace(/\(/g, " ( ").replace(/\)/g, " ) ").trim().split(/\s+/);
    let i = 0;
    function node() {
      const t = tokens[i++];
      if (t !== "(") return { name: t, children: [] };
      const name = tokens[i++];
      const children = [];
      while (tokens[i] !== ")") children.push(node());
      i++;
      return { name, children };
    }
    return node();
  }
  function tree(text) {
    const svg = $("v-tree");
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    const root = parse(text);
    let leaves = 0, depth = 0;
    (function layout(n, d) {
      n.depth = d;
      depth = Math.max(depth, d);
      if (!n.children.length) { n.x = leaves++; return; }
      n.children.forEach((c) => layout(c, d + 1));
      n.x = (n.children[0].x + n.children[n.children.length - 1].x) / 2;
    })(root, 0);
    const dx = 34, dy = 44, pad = 20;
    svg.setAttribute("width", pad * 2 + Math.max(1, leaves) * dx);
    svg.setAttribute("height", pad * 2 + depth * dy + 10);
    const P = (n) => [pad + n.x * dx + dx / 2, pad + n.depth * dy];
    (function edges(n) {
      const [x, y] = P(n);
      n.children.forEach((c) => { const [cx, cy] = P(c); el("line", { x1: x, y1: y, x2: cx, y2: cy, stroke: "#aaa" }, svg); edges(c); });
    })(root);
    let count = 0;
    (function nodes(n) {
      count++;
      const [x, y] = P(n);
      const fn = n.children.length > 0, sensor = !fn && n.name.endsWith("?");
      el(fn ? "rect" : "circle", fn ? { x: x - 16, y: y - 8, width: 32, height: 16, rx: 4, fill: "#dde7f5", stroke: "#557" } : { cx: x, cy: y, r: 10, fill: sensor ? "#fdf0c8" : "#d8f0d8", stroke: sensor ? "#a80" : "#383" }, svg);
      el("text", { x, y: y + 3.5, "text-anchor": "middle", "font-size": fn ? 8 : 9 }, svg).textContent = n.name;
      n.children.forEach(nodes);
    })(root);
    return count;
  }
  function showProgram() {
    const p = current();
    const pb = problem();
    const text = pb.programs[pb.sims[p.sim].program];
    const size = tree(text);
    $("v-program-title").textContent = "Program: " + p.label + ", " + size + " symbols";
    $("v-sexpr").textContent = text;
  }

  // -- choosing --------------------------------------------------------------
  function fillRuns() {
    const sel = $("v-run");
    sel.innerHTML = "";
    problem().runs.forEach((r, i) => option(sel, i, "run " + r.run + ": " + (r.solved_generation === null ? "not solved" : "solved in generation " + r.solved_generation) + (r.robot ? (r.robot.success ? ", robot succeeds" : ", robot fails") : "")));
    const first = problem().runs.findIndex((r) => r.robot);
    state.run = first >= 0 ? first : 0;
    sel.value = String(state.run);
  }
  function fillPrograms() {
    const sel = $("v-program");
    sel.innerHTML = "";
    const list = programs();
    list.forEach((p) => option(sel, p.key, p.label));
    state.program = list[list.length - 1].key;
    sel.value = state.program;
  }
  function select() {
    $("v-program").value = state.program;
    state.frame = 0;
    stop();
    draw();
    learning();
    showProgram();
  }
  function stop() {
    state.playing = false;
    if (state.timer) clearInterval(state.timer);
    state.timer = null;
    $("v-play").textContent = "play";
  }
  function play() {
    if (state.playing) { stop(); return; }
    if (state.frame >= frameCount() - 1) state.frame = 0;
    state.playing = true;
    $("v-play").textContent = "pause";
    const fps = +$("v-speed").value;
    state.timer = setInterval(() => {
      if (state.frame >= frameCount() - 1) { stop(); draw(); return; }
      state.frame += 1;
      draw();
    }, 1000 / fps);
  }

  DATA.problems.forEach((pb, i) => option($("v-problem"), i, pb.name));
  $("v-problem").addEventListener("change", (e) => { state.problem = +e.target.value; fillRuns(); fillPrograms(); performance(); select(); });
  $("v-run").addEventListener("change", (e) => { state.run = +e.target.value; fillPrograms(); select(); });
  $("v-program").addEventListener("change", (e) => { state.program = e.target.value; select(); });
  $("v-play").addEventListener("click", play);
  $("v-back").addEventListener("click", () => { stop(); state.frame = Math.max(0, state.frame - 1); draw(); });
  $("v-forward").addEventListener("click", () => { stop(); state.frame = Math.min(frameCount() - 1, state.frame + 1); draw(); });
  $("v-scrub").addEventListener("input", (e) => { stop(); state.frame = +e.target.value; draw(); });
  $("v-speed").addEventListener("change", () => { if (state.playing) { stop(); play(); } });
  if (DATA.problems.length) {
    fillRuns();
    fillPrograms();
    performance();
    select();
  }
})();
