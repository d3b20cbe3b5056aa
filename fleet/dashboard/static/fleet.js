// The fleet view: the map drawn from the world's occupancy grid, stations and docks, dynamic obstacles,
// robots (each in its own colour) with heading, battery and state, each robot's planned path in its
// colour, task start and goal markers, help calls and alerts, a time slider over the dashboard's recorded
// history, and the robots / tasks / help tables.

import { svg } from "./btdraw.js";

const fmt = (v, d = 1) => (v === null || v === undefined ? "–" : typeof v === "number" ? v.toFixed(d) : String(v));
// One colour per robot, the same on every page and run: r1 the first, r2 the second, ...; other ids by hash.
const PALETTE = ["#4e79a7", "#f28e2b", "#59a14f", "#b07aa1", "#76b7b2", "#edc948", "#9c755f", "#ff9da7", "#17becf", "#8c564b"];
export function robotColour(id) {
  const m = /(\d+)$/.exec(id);
  let n = m ? Number(m[1]) - 1 : 0;
  if (!m) for (const c of id) n = (n * 31 + c.charCodeAt(0)) >>> 0;
  return PALETTE[((n % PALETTE.length) + PALETTE.length) % PALETTE.length];
}
const UNHELD = "#8a94a6";  // a task nobody holds yet
const esc = s => String(s ?? "").replace(/[&<>"]/g, c => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);

export class FleetView {
  constructor(store, { onSelectRobot }) {
    this.store = store;
    this.onSelectRobot = onSelectRobot;
    this.el = document.getElementById("map");
    this.layers = {};
    for (const name of ["grid", "stations", "tasks", "paths", "obstacles", "alerts", "robots", "help", "labels"]) {
      this.layers[name] = svg("g", { class: `layer-${name}` }, this.el);
    }
    this.bounds = null;
    this.live = true;
    this.history = { frames: [], fetched: 0 };
    this.selected = null;
    this.slider = document.getElementById("slider");
    this.slider.addEventListener("input", () => this.scrub());
    document.getElementById("live").addEventListener("click", () => this.setLive(true));
  }

  // ---- coordinates: map metres (y up) -> SVG units (y down) -----------------------------------------------
  Y(y) { return this.bounds.top - y; }

  setBounds(x0, y0, x1, y1) {
    const pad = 1;
    this.bounds = { x0, y0, x1, y1, top: y1, pad };
    this.el.setAttribute("viewBox", `${x0 - pad} ${-pad} ${x1 - x0 + 2 * pad} ${y1 - y0 + 2 * pad}`);
    this.scale = Math.max(x1 - x0, y1 - y0) / 50;  // marker size relative to the seed's 50 m map
  }

  ensureBounds() {
    if (this.bounds) return;
    const pts = [];
    const w = this.store.world || {};
    for (const s of w.stations || []) pts.push([s.pose.x, s.pose.y]);
    for (const r of Object.values(w.robots || {})) pts.push([r.x, r.y]);
    if (!pts.length) pts.push([0, 0], [50, 50]);
    const xs = pts.map(p => p[0]), ys = pts.map(p => p[1]);
    this.setBounds(Math.min(0, ...xs), Math.min(0, ...ys), Math.max(10, ...xs) + 2, Math.max(10, ...ys) + 2);
    this.provisional = true;
  }

  // ---- static layers -------------------------------------------------------------------------------------
  drawMap(map) {
    const { width, height, resolution, origin } = map;
    this.setBounds(origin.x, origin.y, origin.x + width * resolution, origin.y + height * resolution);
    this.provisional = false;
    const cells = Uint8Array.from(atob(map.data), c => c.charCodeAt(0));
    const canvas = document.createElement("canvas");
    canvas.width = width; canvas.height = height;
    const ctx = canvas.getContext("2d");
    const img = ctx.createImageData(width, height);
    let occupied = 0;
    for (let row = 0; row < height; row++) {
      const out = (height - 1 - row) * width;  // grid row 0 is the bottom row
      for (let col = 0; col < width; col++) {
        const v = (cells[row * width + col] << 24) >> 24;  // int8
        const shade = v < 0 ? 200 : v >= 65 ? 58 : 255 - Math.round(v * 1.9);
        if (v >= 65) occupied++;
        const i = 4 * (out + col);
        img.data[i] = img.data[i + 1] = img.data[i + 2] = shade;
        img.data[i + 3] = 255;
      }
    }
    ctx.putImageData(img, 0, 0);
    const layer = this.layers.grid;
    layer.replaceChildren();
    svg("image", { href: canvas.toDataURL(), x: origin.x, y: this.Y(origin.y + height * resolution),
                   width: width * resolution, height: height * resolution, preserveAspectRatio: "none",
                   style: "image-rendering: pixelated", class: "grid-image" }, layer);
    this.el.dataset.cells = String(width * height);
    this.el.dataset.occupied = String(occupied);
    this.drawStations();
  }

  drawStations() {
    const layer = this.layers.stations;
    layer.replaceChildren();
    const sites = (this.store.map && this.store.map.stations) || (this.store.world || {}).stations || [];
    const s = this.scale || 1;
    for (const st of sites) {
      const g = svg("g", { class: "station", "data-station": st.id }, layer);
      svg("rect", { x: st.pose.x - 0.5 * s, y: this.Y(st.pose.y) - 0.5 * s, width: s, height: s }, g);
      for (const d of st.docks || []) svg("circle", { cx: d.x, cy: this.Y(d.y), r: 0.3 * s, class: "dock" }, g);
    }
    this.placeLabels();
  }

  // ---- dynamic layers ------------------------------------------------------------------------------------
  drawWorld(frame) {
    this.ensureBounds();
    const s = this.scale || 1;
    const robots = this.layers.robots, obstacles = this.layers.obstacles;
    robots.replaceChildren();
    obstacles.replaceChildren();
    for (const [id, x, y, r] of frame.obstacles || []) {
      svg("circle", { cx: x, cy: this.Y(y), r, class: "obstacle", "data-obstacle": id }, obstacles);
    }
    const table = this.store.robots || {};
    for (const [id, p] of Object.entries(frame.robots || {})) {
      const row = table[id] || {};
      const deg = -(p.theta * 180) / Math.PI;
      const g = svg("g", {
        class: `robot${id === this.selected ? " sel" : ""}`, "data-robot": id, "data-x": p.x, "data-y": p.y,
        "data-theta": p.theta, "data-state": row.state || "", transform: `translate(${p.x} ${this.Y(p.y)})`,
      }, robots);
      const body = svg("g", { transform: `rotate(${deg})` }, g);
      const rad = 0.8 * s;
      svg("circle", { r: rad, class: "body", style: `fill: ${robotColour(id)}` }, body);
      svg("path", { d: `M ${rad * 1.5} 0 L ${rad * 0.3} ${-rad * 0.55} L ${rad * 0.3} ${rad * 0.55} Z`, class: "heading" }, body);
      const battery = p.battery ?? row.battery;
      if (battery !== undefined && battery !== null) {
        svg("rect", { x: -rad, y: rad * 1.3, width: 2 * rad, height: 0.25 * s, class: "battery-bg" }, g);
        svg("rect", { x: -rad, y: rad * 1.3, width: (2 * rad * battery) / 100, height: 0.25 * s, class: "battery",
                      fill: battery < 20 ? "#d62828" : "#1a9a3a" }, g);
      }
      g.addEventListener("click", () => this.onSelectRobot(id));
    }
    this.el.dataset.robots = String(Object.keys(frame.robots || {}).length);
    this.frame = frame;
    this.placeLabels();
  }

  // Each robot's planned path (its PlannedPath), from where it was planned to the goal, in the robot's
  // colour. Only live: the recorded history has no paths.
  drawPaths() {
    const layer = this.layers.paths;
    layer.replaceChildren();
    if (!this.bounds || !this.live) return;
    const s = this.scale || 1;
    const table = this.store.robots || {};
    for (const [id, p] of Object.entries(this.store.paths || {})) {
      const pts = p.points || [];
      // A robot without a task (idle, charging, offline) drives nowhere: its last plan is history.
      if (pts.length < 4 || !(table[id] || {}).task) continue;
      const xy = [];
      for (let i = 0; i + 1 < pts.length; i += 2) xy.push(`${pts[i]},${this.Y(pts[i + 1])}`);
      const colour = robotColour(id);
      const g = svg("g", { class: `path${id === this.selected ? " sel" : ""}`, "data-robot": id, "data-seq": p.seq,
                            "data-points": String(pts.length / 2), "data-goal": p.goal ? p.goal.join(",") : "" }, layer);
      svg("polyline", { points: xy.join(" "), class: "path-line", stroke: colour, "stroke-width": 0.2 * s }, g);
      const n = pts.length;
      svg("circle", { cx: pts[n - 2], cy: this.Y(pts[n - 1]), r: 0.3 * s, class: "path-goal", stroke: colour,
                      "stroke-width": 0.1 * s }, g);
    }
    this.el.dataset.paths = String(layer.childElementCount);
  }

  drawTasks() {
    const layer = this.layers.tasks;
    layer.replaceChildren();
    const s = this.scale || 1;
    if (!this.bounds) return;
    for (const t of Object.values(this.store.tasks || {})) {
      if (!t.start || !t.goal) continue;
      const done = t.state === "completed" || t.state === "failed";
      // In its holder's colour, so the map shows who does what; grey while nobody holds it.
      const colour = t.robot ? robotColour(t.robot) : UNHELD;
      const g = svg("g", { class: `task${done ? " done" : ""}`, "data-task": t.id, "data-state": t.state,
                            "data-colour": colour }, layer);
      svg("line", { x1: t.start[0], y1: this.Y(t.start[1]), x2: t.goal[0], y2: this.Y(t.goal[1]), class: "task-line",
                    style: `stroke: ${colour}` }, g);
      svg("rect", { x: t.start[0] - 0.3 * s, y: this.Y(t.start[1]) - 0.3 * s, width: 0.6 * s, height: 0.6 * s,
                    class: "task-start", style: `fill: ${colour}` }, g);
      svg("circle", { cx: t.goal[0], cy: this.Y(t.goal[1]), r: 0.4 * s, class: "task-goal", style: `stroke: ${colour}` }, g);
    }
    this.placeLabels();
  }

  // ---- labels: placed last, around what they name, clear of robots, docks and each other, inside the map --
  labelSpecs() {
    const s = this.scale || 1;
    const specs = [];
    const sites = (this.store.map && this.store.map.stations) || (this.store.world || {}).stations || [];
    for (const st of sites) {
      // away from its docks: they sit in front of the station
      const docks = st.docks || [];
      const dx = docks.length ? docks.reduce((a, d) => a + d.x, 0) / docks.length - st.pose.x : 0;
      const dy = docks.length ? docks.reduce((a, d) => a + d.y, 0) / docks.length - st.pose.y : 0;
      const order = Math.abs(dx) >= Math.abs(dy) ? (dx > 0 ? ["left", "above", "below", "right"] : ["right", "above", "below", "left"])
        : (dy > 0 ? ["below", "left", "right", "above"] : ["above", "left", "right", "below"]);
      specs.push({ key: `station:${st.id}`, text: st.id, x: st.pose.x, y: st.pose.y, r: 0.6 * s, size: 0.9 * s, order });
    }
    const table = this.store.robots || {};
    for (const [id, p] of Object.entries((this.frame || {}).robots || {})) {
      const state = (table[id] || {}).state || "";
      specs.push({ key: `robot:${id}`, text: `${id} ${state}`.trim(), x: p.x, y: p.y, r: 0.9 * s, size: 1.0 * s });
    }
    for (const t of Object.values(this.store.tasks || {})) {
      if (!t.goal) continue;
      const done = t.state === "completed" || t.state === "failed";
      specs.push({ key: `task:${t.id}`, text: t.id, x: t.goal[0], y: t.goal[1], r: 0.45 * s, size: 0.8 * s,
                   cls: done ? "done" : "", colour: t.robot ? robotColour(t.robot) : UNHELD });
    }
    return specs;
  }

  // What labels must not cover: robot bodies, station squares and docks (SVG units, y down).
  occupied() {
    const s = this.scale || 1;
    const boxes = [];
    const around = (x, y, r) => boxes.push([x - r, this.Y(y) - r, x + r, this.Y(y) + r]);
    for (const p of Object.values((this.frame || {}).robots || {})) around(p.x, p.y, 0.9 * s);
    const sites = (this.store.map && this.store.map.stations) || (this.store.world || {}).stations || [];
    for (const st of sites) {
      around(st.pose.x, st.pose.y, 0.5 * s);
      for (const d of st.docks || []) around(d.x, d.y, 0.3 * s);
    }
    return boxes;
  }

  placeLabels() {
    const layer = this.layers.labels;
    layer.replaceChildren();
    if (!this.bounds) return;
    const { x0, x1, y0, y1, pad } = this.bounds;
    const view = [x0 - pad, this.Y(y1) - pad, x1 + pad, this.Y(y0) + pad];
    const taken = this.occupied();
    const overlap = (a, b) => Math.max(0, Math.min(a[2], b[2]) - Math.max(a[0], b[0])) *
                              Math.max(0, Math.min(a[3], b[3]) - Math.max(a[1], b[1]));
    for (const spec of this.labelSpecs()) {
      const el = svg("text", { class: `label ${spec.cls || ""}`.trim(), "data-label": spec.key,
                               style: `font-size: ${spec.size}px${spec.colour ? `; fill: ${spec.colour}` : ""}` }, layer);
      el.textContent = spec.text;
      // measured at the origin when the map is shown (the box's top is -ascent); estimated while its tab is
      // hidden (the tab places them again when shown)
      el.setAttribute("x", 0);
      el.setAttribute("y", 0);
      const m = el.getBBox();
      const w = m.width || spec.text.length * spec.size * 0.6;
      const h = m.height || 1.2 * spec.size;
      const ascent = m.height ? -m.y : 0.95 * spec.size;
      const ax = spec.x, ay = this.Y(spec.y), gap = spec.r + 0.15 * spec.size;
      const spots = {
        right: [ax + gap, ay - h / 2], left: [ax - gap - w, ay - h / 2],
        above: [ax - w / 2, ay - gap - h], below: [ax - w / 2, ay + gap],
        "above-right": [ax + 0.7 * gap, ay - 0.7 * gap - h], "below-right": [ax + 0.7 * gap, ay + 0.7 * gap],
        "above-left": [ax - 0.7 * gap - w, ay - 0.7 * gap - h], "below-left": [ax - 0.7 * gap - w, ay + 0.7 * gap],
      };
      const order = [...(spec.order || []), "above-right", "right", "below-right", "above-left", "left", "below-left",
                     "above", "below"];
      let best = null;
      for (const name of order) {
        let [bx, by] = spots[name];
        // keep the label inside the map's view, whatever the spot
        bx = Math.min(Math.max(bx, view[0]), view[2] - w);
        by = Math.min(Math.max(by, view[1]), view[3] - h);
        const box = [bx, by, bx + w, by + h];
        const cost = taken.reduce((a, b) => a + overlap(box, b), 0);
        if (!best || cost < best.cost) best = { box, cost };
        if (cost === 0) break;
      }
      el.setAttribute("x", best.box[0] - (m.width ? m.x : 0));
      el.setAttribute("y", best.box[1] + ascent);  // the baseline
      taken.push(best.box);
    }
  }

  drawHelp() {
    const help = this.store.help || { calls: [], alerts: [] };
    const s = this.scale || 1;
    const calls = this.layers.help, alerts = this.layers.alerts;
    calls.replaceChildren();
    alerts.replaceChildren();
    if (!this.bounds) return;
    for (const c of help.calls) {
      if (c.resolved) continue;
      svg("circle", { cx: c.x, cy: this.Y(c.y), r: 1.2 * s, class: "help-marker", "data-robot": c.robot,
                      "data-reason": c.reason }, calls);
    }
    for (const a of help.alerts.slice(0, 20)) {
      if (a.x === null || a.x === undefined) continue;
      svg("circle", { cx: a.x, cy: this.Y(a.y), r: 0.25 * s, class: "alert-marker", "data-kind": a.kind }, alerts);
    }
  }

  // ---- time slider ---------------------------------------------------------------------------------------
  setLive(on) {
    this.live = on;
    document.getElementById("live").classList.toggle("on", on);
    this.drawPaths();
    if (on) this.redrawLive();
  }

  async scrub() {
    this.setLive(false);
    const t = Number(this.slider.value);
    if (performance.now() - this.history.fetched > 2000) {
      const r = await fetch("/api/history");
      this.history = { frames: (await r.json()).frames, fetched: performance.now() };
    }
    const frames = this.history.frames;
    let best = null;
    for (const f of frames) { if (f.t <= t) best = f; else break; }
    if (!best && frames.length) best = frames[0];
    if (!best) return;
    const robots = {};
    for (const [id, x, y, theta, battery] of best.robots) robots[id] = { x, y, theta, battery };
    this.drawWorld({ robots, obstacles: best.obstacles });
    document.getElementById("slider-t").textContent = `t = ${best.t.toFixed(1)} s (replay)`;
  }

  updateSlider() {
    const clock = this.store.clock;
    if (!clock) return;
    this.slider.max = String(clock.t);
    if (this.live) {
      this.slider.value = String(clock.t);
      document.getElementById("slider-t").textContent = `t = ${clock.t.toFixed(1)} s`;
    }
    document.getElementById("speed").textContent = `×${fmt(clock.speed, 1)} ${clock.mode}`;
  }

  redrawLive() {
    if (this.live && this.store.world) this.drawWorld(this.store.world);
  }

  // ---- tables --------------------------------------------------------------------------------------------
  drawRobotsTable() {
    const body = document.querySelector("#robots-table tbody");
    const rows = Object.values(this.store.robots || {});
    if (!rows.length) { body.innerHTML = `<tr class="empty"><td colspan="8" class="muted">no robot heard yet</td></tr>`; return; }
    body.innerHTML = rows.map(r => {
      const pct = r.battery ?? 0;
      const bar = r.battery === null ? "–" :
        `<span class="bar${pct < 20 ? " low" : ""}"><i style="width:${pct}%"></i></span>${fmt(r.battery, 0)} %`;
      return `<tr data-robot="${esc(r.id)}" class="${r.id === this.selected ? "sel" : ""}${r.help ? " alert" : ""}">
        <td><span class="swatch" style="background:${robotColour(r.id)}"></span>${esc(r.id)}</td><td class="state-${esc(r.state)}">${esc(r.state)}</td><td>${bar}</td>
        <td>${esc(r.task ?? "–")}</td><td>${fmt(r.distance, 1)} m</td>
        <td>${esc(r.last_bid ?? "–")}${r.last_bid_task ? ` <span class="muted">${esc(r.last_bid_task)}</span>` : ""}</td>
        <td>${esc(r.cid_rows ?? "–")}</td><td>${r.cid_trained_at === null ? "–" : fmt(r.cid_trained_at, 0) + " s"}</td></tr>`;
    }).join("");
    for (const tr of body.querySelectorAll("tr")) tr.addEventListener("click", () => this.onSelectRobot(tr.dataset.robot));
  }

  drawTasksTable() {
    const body = document.querySelector("#tasks-table tbody");
    const pt = p => (p ? `(${fmt(p[0], 1)}, ${fmt(p[1], 1)})` : "–");
    body.innerHTML = Object.values(this.store.tasks || {}).map(t => {
      const done = t.state === "completed" || t.state === "failed";
      return `<tr data-task="${esc(t.id)}" data-state="${esc(t.state)}" class="${done ? "done" : ""}">
        <td>${esc(t.id)}</td><td class="state-${esc(t.state)}">${esc(t.state)}</td><td>${esc(t.robot ?? "–")}</td>
        <td>${pt(t.start)}</td><td>${pt(t.goal)}</td>
        <td class="dT">${fmt(t.dT_pred, 2)} / ${done ? fmt(t.dT_actual, 2) : "–"}</td>
        <td class="dB">${fmt(t.dB_pred, 2)} / ${done ? fmt(t.dB_actual, 2) : "–"}</td></tr>`;
    }).join("");
  }

  drawHelpTable() {
    const help = this.store.help || { calls: [], alerts: [] };
    const body = document.querySelector("#help-table tbody");
    const calls = help.calls.map(c => `<tr class="${c.resolved ? "" : "alert"}" data-robot="${esc(c.robot)}" data-kind="help">
      <td>${fmt(c.t, 1)}</td><td>${esc(c.robot)}</td><td>help${c.resolved ? " (resolved)" : ""}</td>
      <td>${esc(c.reason)}${c.text ? ": " + esc(c.text) : ""}</td><td>(${fmt(c.x, 1)}, ${fmt(c.y, 1)})</td></tr>`);
    const alerts = help.alerts.map(a => `<tr data-robot="${esc(a.robot ?? "")}" data-kind="${esc(a.kind)}">
      <td>${fmt(a.t, 1)}</td><td>${esc(a.robot ?? "–")}</td><td>${esc(a.kind)}</td>
      <td>${esc(a.other)}${a.detail ? " " + esc(a.detail) : ""}</td><td>${a.x === null ? "–" : `(${fmt(a.x, 1)}, ${fmt(a.y, 1)})`}</td></tr>`);
    body.innerHTML = [...calls, ...alerts].join("");
  }

  // ---- one update from the WebSocket ---------------------------------------------------------------------
  update(changed) {
    if (changed.has("map") && this.store.map) {
      this.drawMap(this.store.map);
      changed.add("tasks"); changed.add("help"); changed.add("world"); changed.add("paths");
    }
    if (changed.has("world")) {
      if (!this.store.map && this.layers.stations.childElementCount === 0) { this.ensureBounds(); this.drawStations(); }
      this.redrawLive();
    }
    if (changed.has("clock")) this.updateSlider();
    if (changed.has("robots")) { this.drawRobotsTable(); this.redrawLive(); this.drawPaths(); }
    if (changed.has("tasks")) { this.drawTasks(); this.drawTasksTable(); }
    if (changed.has("paths")) this.drawPaths();
    if (changed.has("help")) { this.drawHelp(); this.drawHelpTable(); }
  }

  select(id) {
    this.selected = id;
    this.drawRobotsTable();
    this.drawPaths();
    this.redrawLive();
  }
}
