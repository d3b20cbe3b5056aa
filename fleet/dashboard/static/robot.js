// The robot view: the robot's live behavior tree (its BT_TREE answer, drawn with the tidy layout and
// coloured by its BT_STATUS changes), its blackboard (key and value, from its BT_BLACKBOARD changes), and
// the CID's prediction error on every finished task (actual minus predicted dT and dB, from the robot's
// TaskProgress reports).

import { COLOURS, RUNNING, drawLink, drawNode, drawTwinLink, kindOf, kindsFromXml, svg, sizeOf, viewOf } from "./btdraw.js";
import { Runtime } from "./btsim.js";
import { extent, tidyLayout } from "./tidy.js";

const esc = s => String(s ?? "").replace(/[&<>"]/g, c => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
const shown = v => (v === null || v === undefined ? "–" : Array.isArray(v) ? `[${v.map(shown).join(", ")}]` : String(v));

// Twin groups by runtime node id: the served XML, parsed by the studio API and built like the runtime
// builds it (depth-first, subtrees expanded), gives each node id its _twin attribute.
async function twinGroups(tree) {
  if (!tree.xml || !/_twin=/.test(tree.xml)) return [];
  try {
    const r = await fetch("/studio/api/parse", { method: "POST", body: JSON.stringify({ xml: tree.xml }) });
    const { doc } = await r.json();
    if (!doc) return [];
    const trees = Object.fromEntries(doc.trees.map(t => [t.id, t.root]));
    const kinds = Object.fromEntries(doc.models.map(m => [m.id, m.kind]));
    const rt = new Runtime(trees[doc.main], { trees, kinds });
    if (rt.nodes.length !== tree.nodes.length) return [];
    const groups = new Map();
    for (const n of rt.nodes) {
      if (!n.spec.twin) continue;
      if (!groups.has(n.spec.twin)) groups.set(n.spec.twin, []);
      groups.get(n.spec.twin).push(n.id);
    }
    return [...groups.values()];
  } catch (e) {
    return [];
  }
}

export class RobotView {
  constructor(store, { openInStudio, onShow = () => {} }) {
    this.store = store;
    this.onShow = onShow;
    this.robot = null;
    this.tree = null;       // {robot, xml, nodes}
    this.layout = null;
    this.select = document.getElementById("robot-select");
    this.select.addEventListener("change", () => this.show(this.select.value));
    document.getElementById("robot-refresh").addEventListener("click", () => this.fetchTree(true));
    document.getElementById("robot-to-studio").addEventListener("click", () => {
      if (this.tree && this.tree.xml) openInStudio(this.tree.xml, `${this.robot}.xml`);
    });
  }

  updateRobots() {
    const ids = Object.keys(this.store.robots || {});
    const have = [...this.select.options].map(o => o.value);
    if (ids.join() !== have.join()) {
      this.select.innerHTML = ids.map(id => `<option value="${id}">${id}</option>`).join("");
      if (this.robot) this.select.value = this.robot;
    }
    if (!this.robot && ids.length) this.show(ids[0]);
    this.drawSide();
  }

  show(id) {
    if (!id) return;
    if (id !== this.robot) { this.tree = null; this.layout = null; }
    this.robot = id;
    this.select.value = id;
    this.fetchTree(false);
    this.drawSide();
    this.onShow(id);
  }

  async fetchTree(refresh) {
    const id = this.robot;
    if (!id) return;
    const r = await fetch(`/api/robots/${encodeURIComponent(id)}/tree${refresh ? "?refresh=1" : ""}`);
    const note = document.getElementById("robot-tree-note");
    if (!r.ok) {
      note.textContent = (await r.json()).error || `no tree for ${id}`;
      return;
    }
    if (id !== this.robot) return;
    this.tree = await r.json();
    note.textContent = "";
    this.buildLayout();
    this.layout.twins = await twinGroups(this.tree);
    this.drawTree();
  }

  buildLayout() {
    const kinds = kindsFromXml(this.tree.xml);
    const root = { root: true, id: -1, children: [], kind: "Root" };
    const byId = new Map();
    for (const [id, parent, type, name] of this.tree.nodes) {
      byId.set(id, { id, parent, type, name, kind: kindOf(type, kinds), children: [] });
    }
    for (const node of byId.values()) {
      if (node.type === "SubTree") node.tree = node.name;
      node.view = viewOf(node);
      (node.parent >= 0 ? byId.get(node.parent) : root).children.push(node);
    }
    root.view = viewOf(root);
    const boxes = tidyLayout(root, n => sizeOf(n.view, n.kind), n => n.children);
    this.layout = { root, byId, boxes };
  }

  drawTree() {
    const el = document.getElementById("robot-tree");
    el.replaceChildren();
    if (!this.layout) return;
    const { root, byId, boxes } = this.layout;
    const [w, h] = extent(boxes);
    // scaled to the pane's width (never enlarged), so the whole tree is in view
    el.setAttribute("viewBox", `0 0 ${w} ${h + 24}`);
    el.setAttribute("width", "100%");
    el.style.maxWidth = `${w}px`;
    const live = (this.store.bt || {})[this.robot];
    const statuses = live ? live.statuses : {};
    const st = n => (n.root ? undefined : statuses[String(n.id)]);
    const links = svg("g", {}, el), nodes = svg("g", {}, el);
    const walk = n => {
      for (const c of n.children) {
        drawLink(links, boxes.get(n), boxes.get(c), st(c), { "data-link-to": c.id });
        walk(c);
      }
    };
    walk(root);
    for (const group of this.layout.twins || []) {
      for (let i = 1; i < group.length; i++) drawTwinLink(links, boxes.get(byId.get(group[i - 1])), boxes.get(byId.get(group[i])));
    }
    drawNode(nodes, root, boxes.get(root), undefined, { "data-node-id": "root" });
    for (const n of byId.values()) drawNode(nodes, n, boxes.get(n), st(n), { "data-node-id": n.id, "data-name": n.name });
    const running = Object.values(statuses).filter(s => s === RUNNING).length;
    document.getElementById("robot-summary").textContent = live
      ? `tick ${live.tick} at t = ${live.t.toFixed(1)} s · root ${["idle", "running", "success", "failure"][live.root]} · ${running} running` +
        (live.partial ? " · partial: joined mid-run, waiting for the robot's next keyframe" : "")
      : "no BT_STATUS heard from this robot yet";
    el.dataset.robot = this.robot;
    el.dataset.tick = live ? String(live.tick) : "";
  }

  drawSide() {
    const id = this.robot;
    this.drawBlackboard();
    const points = ((this.store.meta || {}).prediction_errors || {})[id] || [];
    const plot = document.getElementById("robot-cid");
    plot.replaceChildren();
    const note = document.getElementById("robot-cid-note");
    if (!points.length) {
      note.textContent = "No finished task with a prediction yet (the error is actual − predicted, per task).";
      return;
    }
    note.textContent = `${points.length} finished task(s): dT error (min, green) and dB error (%, blue), actual − predicted.`;
    const W = 320, H = 140, pad = 24;
    const ts = points.map(p => p[0]);
    const vs = points.flatMap(p => [p[1], p[2]]);
    const t0 = Math.min(...ts), t1 = Math.max(...ts) || 1;
    const lo = Math.min(0, ...vs), hi = Math.max(0, ...vs) || 1;
    const X = t => pad + ((t - t0) / Math.max(t1 - t0, 1e-9)) * (W - 2 * pad);
    const Yv = v => H - pad - ((v - lo) / Math.max(hi - lo, 1e-9)) * (H - 2 * pad);
    svg("line", { x1: pad, y1: Yv(0), x2: W - pad, y2: Yv(0), stroke: "#8a94a6" }, plot);
    for (const [i, colour] of [[1, COLOURS[RUNNING]], [2, "#1f4fd8"]]) {
      svg("polyline", { points: points.map(p => `${X(p[0])},${Yv(p[i])}`).join(" "), fill: "none", stroke: colour,
                        "stroke-width": 1.5 }, plot);
      for (const p of points) svg("circle", { cx: X(p[0]), cy: Yv(p[i]), r: 2.5, fill: colour }, plot);
    }
    svg("text", { x: 2, y: 12 }, plot).textContent = hi.toFixed(2);
    svg("text", { x: 2, y: H - 4 }, plot).textContent = lo.toFixed(2);
  }

  drawBlackboard() {
    const id = this.robot;
    const bb = ((this.store.blackboard || {})[id]) || null;
    const body = document.querySelector("#robot-blackboard tbody");
    const note = document.getElementById("robot-blackboard-note");
    const table = document.getElementById("robot-blackboard");
    table.dataset.robot = id || "";
    if (!bb) {
      body.replaceChildren();
      note.textContent = id ? `no blackboard heard from ${id} yet` : "";
      return;
    }
    const keys = Object.keys(bb.entries).sort();
    body.innerHTML = keys.map(k => `<tr data-key="${esc(k)}"><td class="key">${esc(k)}</td>` +
      `<td class="val">${esc(shown(bb.entries[k]))}</td></tr>`).join("");
    note.textContent = `${keys.length} entries at t = ${bb.t.toFixed(1)} s (tick ${bb.tick})` +
      (bb.truncated ? ` · ${bb.truncated} more not sent` : "") +
      (bb.partial ? " · partial: joined mid-run, waiting for the robot's next keyframe" : "");
    table.dataset.tick = String(bb.tick);
  }

  update(changed) {
    if (changed.has("robots")) this.updateRobots();
    if (changed.has("trees") && this.robot && !this.tree && (this.store.trees || {})[this.robot]) this.fetchTree(false);
    if (changed.has("bt") && this.layout) this.drawTree();
    if (changed.has("meta")) this.drawSide();
    else if (changed.has("blackboard")) this.drawBlackboard();
  }
}
