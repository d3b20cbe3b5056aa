// The BT studio: the seed's behavior-tree designer in the browser (section 3.1.2).
//
// Basic: add, link, move and delete nodes; copy, cut and paste; undo and redo. Interface: grid snap and
// auto-arrange (the tidy layout). Integration: open a BehaviorTree.CPP v4 file or a robot's tree, import a
// subtree from another file, save as BehaviorTree.CPP v4 XML, export SVG and TikZ (the server side is the
// studio API, fleet/dashboard/studio). Debug: F5 ticks the tree from the root at the chosen interval, even
// while it is being edited; reached nodes show their status (blue success, green running, red failure)
// and so do the links to them; double-clicking an Action or Condition changes its status, twins follow,
// and a change on a leaf the tick does not reach is discarded at the next tick.
//
// The document is a set of trees; each tree is a graph of nodes with positions and parent links, and a
// node's children are ordered by x, left to right, as they are drawn.

import { BUILTIN_KINDS, COLOURS, FAILURE, RUNNING, STATUS_NAMES, SUCCESS, canonical, drawLink, drawNode,
         drawTwinLink, svg, sizeOf, viewOf } from "./btdraw.js";
import { Runtime, SimError, leafKey } from "./btsim.js";
import { tidyLayout } from "./tidy.js";

const ROOT = "R";
const GRID = 20;
const API = "/studio/api";

export const SHORTCUTS = [
  ["F5", "start / stop ticking (debug mode)"], ["F6", "one tick"], ["F7", "reset the simulation"],
  ["+ / -", "tick faster / slower"], ["double-click leaf", "change its status (twins follow)"],
  ["Ctrl+O", "open a tree XML file"], ["R", "open the selected robot's tree"], ["Ctrl+I", "import a subtree from a file"],
  ["Ctrl+S", "save as BehaviorTree.CPP v4 XML"], ["Ctrl+E", "export SVG"], ["Ctrl+Shift+E", "export TikZ"],
  ["V", "validate (as btfleet bt validate)"], ["Shift+N", "new document"], ["Ctrl+Z", "undo"],
  ["Ctrl+Y, Ctrl+Shift+Z", "redo"], ["Ctrl+C / Ctrl+X / Ctrl+V", "copy / cut / paste"], ["Del, Backspace", "delete"],
  ["Ctrl+A", "select all"], ["N", "add a node (palette search, Enter adds)"],
  ["L", "link: the first selected becomes the parent of the others"], ["U", "unlink from the parent"],
  ["T", "link twins (leaves of one type)"], ["Shift+T", "unlink twins"], ["G", "grid snap on / off"],
  ["A", "auto-arrange"], ["arrows (Shift: ×5)", "move the selection"], ["F2", "rename"],
  ["PageUp / PageDown", "previous / next tree"], ["Home", "fit the view"], ["Esc", "clear the selection"],
  ["?, F1", "this help"],
];

let counter = 0;
const newUid = () => `n${++counter}`;
const clone = o => JSON.parse(JSON.stringify(o));
const seq = n => Number(n.uid.slice(1)) || 0;  // creation order: siblings at one x keep the file's order

function emptyGraph() { return { nodes: { [ROOT]: { uid: ROOT, id: "__root__", x: 300, y: 20 } }, parent: {} }; }

export class Studio {
  constructor({ store, selectedRobot }) {
    this.store = store;
    this.selectedRobot = selectedRobot;
    this.el = document.getElementById("studio-canvas");
    this.builtinPorts = {};
    this.doc = { main: "MainTree", models: [], trees: { MainTree: emptyGraph() } };
    this.current = "MainTree";
    this.fileName = "tree.xml";
    this.selection = [];
    this.undoStack = [];
    this.redoStack = [];
    this.clipboard = null;
    this.snap = true;
    this.view = { x: 0, y: 0, k: 1 };
    this.sim = { ticking: false, timer: null, interval: 500, rt: null, sig: "", values: new Map(), pending: new Map(),
                 statuses: new Map(), reachedKeys: new Set(), ticks: 0, error: null, discarded: [] };
    this.drag = null;
    this.buildToolbar();
    this.bindCanvas();
    this.bindFiles();
    fetch(`${API}/nodes`).then(r => r.json()).then(({ nodes }) => {
      for (const n of nodes) this.builtinPorts[n.id] = n.ports;
      this.drawPalette();
    }).catch(() => this.drawPalette());
    this.drawPalette();
    this.render();
  }

  // ---- document helpers ----------------------------------------------------------------------------------
  get graph() { return this.doc.trees[this.current]; }

  kindOf(node) {
    if (node.uid === ROOT) return "Root";
    if (node.subtree) return "SubTree";
    return BUILTIN_KINDS[node.id] || (this.doc.models.find(m => m.id === node.id) || {}).kind || "Action";
  }

  isLeaf(node) { const k = this.kindOf(node); return k === "Action" || k === "Condition"; }

  scriptable(node) {
    return this.isLeaf(node) && !BUILTIN_KINDS[canonical(node.id)];  // built-in leaves do their own thing
  }

  childrenIndex(graph = this.graph) {
    const index = new Map();
    for (const [child, parent] of Object.entries(graph.parent)) {
      if (!graph.nodes[child] || !graph.nodes[parent]) continue;
      if (!index.has(parent)) index.set(parent, []);
      index.get(parent).push(graph.nodes[child]);
    }
    for (const list of index.values()) list.sort((a, b) => a.x - b.x || seq(a) - seq(b));
    return index;
  }

  nested(graph, uid, index = this.childrenIndex(graph), seen = new Set()) {
    if (seen.has(uid)) return null;
    seen.add(uid);
    const n = graph.nodes[uid];
    return {
      uid, id: n.id, name: n.name || null, ports: { ...(n.ports || {}) }, twin: n.twin || null, subtree: !!n.subtree,
      autoremap: !!n.autoremap, other: { ...(n.other || {}) },
      children: (index.get(uid) || []).map(c => this.nested(graph, c.uid, index, seen)).filter(Boolean),
    };
  }

  treeRoot(graph) {
    const kids = this.childrenIndex(graph).get(ROOT) || [];
    return kids.length ? this.nested(graph, kids[0].uid) : null;
  }

  docJson(main = this.doc.main) {
    return {
      main,
      trees: Object.entries(this.doc.trees).map(([id, g]) => ({ id, root: this.treeRoot(g) })),
      models: clone(this.doc.models),
    };
  }

  loadDocJson(json, fileName) {
    const trees = {};
    for (const t of json.trees) {
      const g = emptyGraph();
      if (t.root) this.addNested(g, t.root, ROOT);
      trees[t.id] = g;
      this.arrange(g);
    }
    this.doc = { main: json.main || json.trees[0].id, models: clone(json.models || []), trees };
    this.current = this.doc.main in trees ? this.doc.main : Object.keys(trees)[0];
    if (fileName) this.fileName = fileName;
    this.selection = [];
    this.resetSim();
    this.fitView();
  }

  fitView() {
    const nodes = Object.values(this.graph.nodes);
    const r = this.el.getBoundingClientRect();
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const n of nodes) {
      const [w, h] = this.size(n);
      x0 = Math.min(x0, n.x - w / 2); x1 = Math.max(x1, n.x + w / 2); y0 = Math.min(y0, n.y); y1 = Math.max(y1, n.y + h);
    }
    if (!Number.isFinite(x0) || !r.width) { this.view = { x: 0, y: 0, k: 1 }; return; }
    const k = Math.max(0.2, Math.min(1, (r.width - 40) / (x1 - x0 + 1), (r.height - 40) / (y1 - y0 + 30)));
    this.view = { k, x: (r.width - (x1 - x0) * k) / 2 - x0 * k, y: 20 - y0 * k };
  }

  addNested(graph, spec, parent) {
    const uid = newUid();
    graph.nodes[uid] = { uid, id: canonical(spec.id), name: spec.name || null, ports: { ...(spec.ports || {}) },
                         twin: spec.twin || null, subtree: !!spec.subtree, autoremap: !!spec.autoremap,
                         other: { ...(spec.other || {}) }, x: 0, y: 0 };
    if (parent) graph.parent[uid] = parent;
    for (const c of spec.children || []) this.addNested(graph, c, uid);
    return uid;
  }

  // ---- undo / redo ---------------------------------------------------------------------------------------
  snapshot() { return JSON.stringify({ doc: this.doc, current: this.current }); }

  mutate(fn) {
    const before = this.snapshot();
    const result = fn();
    if (result === false) { this.render(); return false; }
    this.undoStack.push(before);
    if (this.undoStack.length > 300) this.undoStack.shift();
    this.redoStack = [];
    this.render();
    return true;
  }

  restore(text) {
    const { doc, current } = JSON.parse(text);
    this.doc = doc;
    this.current = current in doc.trees ? current : Object.keys(doc.trees)[0];
    this.selection = this.selection.filter(uid => this.graph.nodes[uid]);
    this.render();
  }

  undo() { if (this.undoStack.length) { this.redoStack.push(this.snapshot()); this.restore(this.undoStack.pop()); } }
  redo() { if (this.redoStack.length) { this.undoStack.push(this.snapshot()); this.restore(this.redoStack.pop()); } }

  // ---- editing -------------------------------------------------------------------------------------------
  snapped(v) { return this.snap ? Math.round(v / GRID) * GRID : v; }

  canAdopt(parent, graph = this.graph) {
    const kind = this.kindOf(parent);
    const count = (this.childrenIndex(graph).get(parent.uid) || []).length;
    if (kind === "Root" || kind === "Decorator") return count === 0 ? "" : `${kind === "Root" ? "∅" : parent.id} already has its one child`;
    if (kind === "Control") return "";
    return `${parent.name || parent.id} is a ${kind === "SubTree" ? "SubTree (it takes no children)" : "leaf"}`;
  }

  isAncestor(graph, a, b) {  // is a an ancestor of (or equal to) b?
    for (let cur = b, i = 0; cur && i < 10000; cur = graph.parent[cur], i++) if (cur === a) return true;
    return false;
  }

  link(parentUid, childUids) {
    const g = this.graph;
    const parent = g.nodes[parentUid];
    const errors = [];
    const ok = this.mutate(() => {
      let linked = 0;
      for (const c of childUids) {
        if (c === ROOT || c === parentUid) { errors.push("∅ cannot be a child"); continue; }
        if (this.isAncestor(g, c, parentUid)) { errors.push("that link would make a cycle"); continue; }
        if (g.parent[c] === parentUid) continue;
        const why = this.canAdopt(parent);
        if (why) { errors.push(why); continue; }
        g.parent[c] = parentUid;
        linked++;
      }
      return linked > 0;
    });
    if (errors.length) this.toast(errors[0]);
    return ok;
  }

  unlink(uids) {
    return this.mutate(() => {
      let n = 0;
      for (const u of uids) if (this.graph.parent[u]) { delete this.graph.parent[u]; n++; }
      return n > 0;
    });
  }

  addNode(spec, opts = {}) {
    const g = this.graph;
    let uid = null;
    this.mutate(() => {
      const sel = this.selection.length === 1 ? g.nodes[this.selection[0]] : null;
      const parent = sel && !this.canAdopt(sel) ? sel : null;
      let x, y;
      if (parent) {
        const kids = this.childrenIndex(g).get(parent.uid) || [];
        const last = kids[kids.length - 1];
        x = last ? last.x + 140 : parent.x;
        y = parent.y + 90;
      } else {
        const r = this.el.getBoundingClientRect();
        x = (r.width / 2 - this.view.x) / this.view.k;
        y = (r.height / 2 - this.view.y) / this.view.k;
      }
      if (opts.x !== undefined) { x = opts.x; y = opts.y; }
      uid = newUid();
      g.nodes[uid] = { uid, id: spec.id, name: spec.name || null, ports: { ...(spec.ports || {}) }, twin: null,
                       subtree: !!spec.subtree, autoremap: false, other: {}, x: this.snapped(x), y: this.snapped(y) };
      if (parent) g.parent[uid] = parent.uid;
      this.selection = [uid];
    });
    return uid;
  }

  addCustom(name, kind) {
    const id = (name || "").trim();
    if (!/^[A-Za-z_][A-Za-z0-9_.-]*$/.test(id)) { this.toast("a node ID is letters, digits, '_', '-' or '.'"); return null; }
    if (BUILTIN_KINDS[id]) return this.addNode({ id });
    const model = this.doc.models.find(m => m.id === id);
    if (model && model.kind !== kind) { this.toast(`${id} is already declared as a ${model.kind}`); return null; }
    if (!model) this.doc.models.push({ id, kind, ports: [] });
    return this.addNode({ id });
  }

  deleteSelection() {
    const sel = this.selection.filter(u => u !== ROOT);
    if (!sel.length) return;
    this.mutate(() => {
      const g = this.graph;
      for (const u of sel) {
        delete g.nodes[u];
        delete g.parent[u];
      }
      for (const [c, p] of Object.entries(g.parent)) if (!g.nodes[p]) delete g.parent[c];
      this.selection = [];
    });
  }

  copy() {
    const g = this.graph;
    const sel = this.selection.filter(u => u !== ROOT && g.nodes[u]);
    if (!sel.length) return false;
    const set = new Set(sel);
    this.clipboard = {
      nodes: sel.map(u => clone(g.nodes[u])),
      links: sel.filter(u => set.has(g.parent[u])).map(u => [u, g.parent[u]]),
      models: this.doc.models.filter(m => sel.some(u => g.nodes[u].id === m.id)).map(clone),
    };
    return true;
  }

  cut() { if (this.copy()) this.deleteSelection(); }

  paste() {
    const clip = this.clipboard;
    if (!clip) return;
    this.mutate(() => {
      const g = this.graph;
      const map = {};
      for (const n of clip.nodes) {
        const uid = newUid();
        map[n.uid] = uid;
        g.nodes[uid] = { ...clone(n), uid, x: n.x + 2 * GRID, y: n.y + 2 * GRID };
      }
      for (const [c, p] of clip.links) g.parent[map[c]] = map[p];
      for (const m of clip.models) if (!this.doc.models.some(x => x.id === m.id)) this.doc.models.push(clone(m));
      const sel = this.selection.length === 1 ? g.nodes[this.selection[0]] : null;
      if (sel) {
        for (const n of clip.nodes) {
          const uid = map[n.uid];
          if (!g.parent[uid] && !this.canAdopt(sel)) g.parent[uid] = sel.uid;
        }
      }
      this.selection = Object.values(map);
      // keep the next paste from landing on this one
      for (const n of clip.nodes) { n.x += 2 * GRID; n.y += 2 * GRID; }
    });
  }

  linkTwins() {
    const g = this.graph;
    const nodes = this.selection.map(u => g.nodes[u]).filter(n => n && n.uid !== ROOT);
    if (nodes.length < 2) { this.toast("select two or more leaves of one type to make them twins"); return; }
    if (!nodes.every(n => this.isLeaf(n))) { this.toast("only leaves (Actions and Conditions) can be twins"); return; }
    if (!nodes.every(n => n.id === nodes[0].id)) { this.toast("twins must be leaves of the same type"); return; }
    const used = new Set(Object.values(this.doc.trees).flatMap(t => Object.values(t.nodes).map(n => n.twin)).filter(Boolean));
    let group = nodes.find(n => n.twin)?.twin;
    if (!group) { group = nodes[0].name || nodes[0].id; let i = 2; while (used.has(group)) group = `${nodes[0].id}_${i++}`; }
    const ports = JSON.stringify(nodes[0].ports || {});
    this.mutate(() => { for (const n of nodes) { n.twin = group; n.ports = JSON.parse(ports); } });
  }

  unlinkTwins() {
    const nodes = this.selection.map(u => this.graph.nodes[u]).filter(n => n && n.twin);
    if (nodes.length) this.mutate(() => { for (const n of nodes) n.twin = null; });
  }

  moveSelection(dx, dy) {
    const nodes = this.selection.map(u => this.graph.nodes[u]).filter(Boolean);
    if (nodes.length) this.mutate(() => { for (const n of nodes) { n.x += dx; n.y += dy; } });
  }

  size(node) { return sizeOf(this.viewNode(node).view, this.kindOf(node)); }

  viewNode(node) {
    const kind = this.kindOf(node);
    const v = { root: node.uid === ROOT, type: node.subtree ? "SubTree" : node.id, tree: node.subtree ? node.id : undefined,
                kind, name: node.name, ports: node.ports };
    v.view = viewOf(v);
    return v;
  }

  arrange(graph = this.graph) {
    const index = this.childrenIndex(graph);
    const kids = n => index.get(n.uid) || [];
    const boxes = tidyLayout(graph.nodes[ROOT], n => this.size(n), kids, { hgap: 20, vgap: 44, margin: 20 });
    let bottom = 0;
    for (const [n, b] of boxes) { n.x = b.x; n.y = b.y; bottom = Math.max(bottom, b.y + b.h); }
    // detached pieces go in a row under the tree
    let left = 20;
    for (const n of Object.values(graph.nodes)) {
      if (n.uid === ROOT || graph.parent[n.uid]) continue;
      const sub = tidyLayout(n, m => this.size(m), kids, { hgap: 20, vgap: 44, margin: 0 });
      let minL = Infinity, maxR = -Infinity;
      for (const b of sub.values()) { minL = Math.min(minL, b.x - b.w / 2); maxR = Math.max(maxR, b.x + b.w / 2); }
      for (const [m, b] of sub) { m.x = b.x - minL + left; m.y = b.y + bottom + 60; }
      left += maxR - minL + 40;
    }
  }

  autoArrange() { this.mutate(() => this.arrange()); }

  // ---- files and the server ------------------------------------------------------------------------------
  async api(path, body) {
    const r = await fetch(`${API}${path}`, { method: "POST", headers: { "Content-Type": "application/json" },
                                             body: JSON.stringify(body) });
    const data = await r.json();
    if (!r.ok) throw new Error(data.error || `${path}: HTTP ${r.status}`);
    return data;
  }

  showProblems(problems, okText) {
    const el = document.getElementById("problems");
    el.innerHTML = "";
    if (!problems.length) { const d = document.createElement("div"); d.className = "ok"; d.textContent = okText; el.appendChild(d); }
    for (const p of problems) { const d = document.createElement("div"); d.textContent = p.text || p.message; el.appendChild(d); }
    el.dataset.count = String(problems.length);
  }

  async openXml(xml, name) {
    const { doc, problems } = await this.api("/parse", { xml, file: name });
    if (!doc) { this.showProblems(problems, ""); return false; }
    this.mutate(() => this.loadDocJson(doc, name));
    this.showProblems(problems, `${name}: opened, no problems`);
    return true;
  }

  async importXml(xml, name) {
    const { doc, problems } = await this.api("/parse", { xml, file: name });
    if (!doc) { this.showProblems(problems, ""); return; }
    const rename = {};
    for (const t of doc.trees) {
      let id = t.id, i = 2;
      while (this.doc.trees[id]) id = `${t.id}_${i++}`;
      rename[t.id] = id;
    }
    const fix = n => { if (n.subtree && rename[n.id]) n.id = rename[n.id]; (n.children || []).forEach(fix); };
    this.mutate(() => {
      for (const t of doc.trees) {
        if (t.root) fix(t.root);
        const g = emptyGraph();
        if (t.root) this.addNested(g, t.root, ROOT);
        this.arrange(g);
        this.doc.trees[rename[t.id]] = g;
      }
      for (const m of doc.models) if (!this.doc.models.some(x => x.id === m.id)) this.doc.models.push(m);
    });
    this.addNode({ id: rename[doc.main], subtree: true });
    this.showProblems(problems, `imported ${doc.main} from ${name} as SubTree ${rename[doc.main]}`);
  }

  async save() {
    const { xml, problems } = await this.api("/xml", { doc: this.docJson(), file: this.fileName });
    this.showProblems(problems, `${this.fileName}: saved, no problems`);
    if (xml) download(this.fileName, xml, "application/xml");
    return { xml, problems };
  }

  async validate() {
    const { problems } = await this.api("/xml", { doc: this.docJson(), file: this.fileName });
    this.showProblems(problems, `${this.fileName}: ok`);
  }

  async exportAs(fmt) {
    const { text, problems } = await this.api(`/export/${fmt}`, { doc: this.docJson(this.current), file: this.fileName });
    this.showProblems(problems, `exported ${fmt.toUpperCase()}`);
    const base = this.fileName.replace(/\.xml$/i, "");
    if (text) download(`${base}.${fmt}`, text, fmt === "svg" ? "image/svg+xml" : "application/x-tex");
  }

  newDocument() {
    this.mutate(() => {
      this.doc = { main: "MainTree", models: [], trees: { MainTree: emptyGraph() } };
      this.current = "MainTree";
      this.fileName = "tree.xml";
      this.selection = [];
      this.resetSim();
    });
  }

  async openRobotTree() {
    const id = this.selectedRobot();
    if (!id) { this.toast("no robot selected"); return; }
    const r = await fetch(`/api/robots/${encodeURIComponent(id)}/tree`);
    if (!r.ok) { this.toast(`${id} has not served its tree`); return; }
    const tree = await r.json();
    await this.openXml(tree.xml, `${id}.xml`);
  }

  // ---- debug mode ----------------------------------------------------------------------------------------
  resetSim() {
    this.sim.rt = null;
    this.sim.sig = "";
    this.sim.values = new Map();
    this.sim.pending = new Map();
    this.sim.statuses = new Map();
    this.sim.reachedKeys = new Set();
    this.sim.ticks = 0;
    this.sim.error = null;
  }

  toggleTicking() {
    const sim = this.sim;
    sim.ticking = !sim.ticking;
    clearInterval(sim.timer);
    if (sim.ticking) { this.tick(); sim.timer = setInterval(() => this.tick(), sim.interval); }
    this.drawToolbarState();
  }

  setInterval(ms) {
    this.sim.interval = Math.max(20, Math.min(10000, Math.round(ms)));
    if (this.sim.ticking) { clearInterval(this.sim.timer); this.sim.timer = setInterval(() => this.tick(), this.sim.interval); }
    this.drawToolbarState();
  }

  tick() {
    const sim = this.sim;
    const json = this.docJson(this.current);
    const sig = JSON.stringify(json.trees.map(t => [t.id, t.root])) + JSON.stringify(json.models);
    try {
      if (sig !== sim.sig || !sim.rt) {
        const root = json.trees.find(t => t.id === this.current).root;
        if (!root) throw new SimError("∅ has no child: link a node under the root");
        const trees = Object.fromEntries(json.trees.map(t => [t.id, t.root]));
        const kinds = Object.fromEntries(json.models.map(m => [m.id, m.kind]));
        sim.rt = new Runtime(root, { trees, kinds, values: sim.values, models: this.doc.models });
        sim.sig = sig;
      }
      const rt = sim.rt;
      rt.tick();
      rt.advance(sim.interval / 1000);
      const snap = rt.snapshot();
      sim.statuses = new Map();
      sim.reachedKeys = new Set();
      for (const [rid, status] of snap) {
        const spec = rt.nodes[rid].spec;
        if (spec.uid) sim.statuses.set(spec.uid, status);
        const key = rt.leafKeys.get(rid);
        if (key) sim.reachedKeys.add(key);
      }
      sim.statuses.set(ROOT, rt.status);
      sim.discarded = [];
      for (const [key, previous] of sim.pending) {
        if (!sim.reachedKeys.has(key)) { sim.values.set(key, previous); sim.discarded.push(key); }
      }
      if (sim.discarded.length) this.toast(`not reached by the tick: ${sim.discarded.length} change(s) discarded`);
      sim.pending.clear();
      sim.ticks++;
      sim.error = null;
    } catch (e) {
      if (!(e instanceof SimError)) throw e;
      sim.error = e.message;
      sim.rt = null;
      sim.statuses = new Map();
    }
    this.render();
  }

  doubleClick(uid) {
    const n = this.graph.nodes[uid];
    if (n && n.subtree && this.doc.trees[n.id]) { this.current = n.id; this.selection = []; this.render(); return; }
    this.toggleLeaf(uid);
  }

  toggleLeaf(uid) {
    const node = this.graph.nodes[uid];
    if (!node || !this.scriptable(node)) return;
    const sim = this.sim;
    const key = leafKey({ uid, twin: node.twin });
    const now = sim.values.get(key) ?? SUCCESS;
    const cycle = this.kindOf(node) === "Condition" ? { [SUCCESS]: FAILURE, [FAILURE]: SUCCESS }
      : { [SUCCESS]: FAILURE, [FAILURE]: RUNNING, [RUNNING]: SUCCESS };
    const next = cycle[now] ?? SUCCESS;
    if (!sim.reachedKeys.has(key) && !sim.pending.has(key)) sim.pending.set(key, now);
    sim.values.set(key, next);
    // the members of a twin group show the new status at once
    for (const n of Object.values(this.graph.nodes)) {
      if (leafKey({ uid: n.uid, twin: n.twin }) === key) sim.statuses.set(n.uid, next);
    }
    this.render();
  }

  // ---- drawing -------------------------------------------------------------------------------------------
  render() {
    const el = this.el;
    el.replaceChildren();
    const g = this.graph;
    const defs = svg("defs", {}, el);
    const pat = svg("pattern", { id: "grid", width: GRID, height: GRID, patternUnits: "userSpaceOnUse" }, defs);
    svg("path", { d: `M ${GRID} 0 L 0 0 0 ${GRID}`, fill: "none", stroke: "#e6eaf0", "stroke-width": 1 }, pat);
    const vp = svg("g", { transform: `translate(${this.view.x} ${this.view.y}) scale(${this.view.k})`, class: "viewport" }, el);
    if (this.snap) svg("rect", { x: -5000, y: -5000, width: 10000, height: 10000, fill: "url(#grid)", class: "bg" }, vp);
    else svg("rect", { x: -5000, y: -5000, width: 10000, height: 10000, fill: "#fff", class: "bg" }, vp);
    const links = svg("g", {}, vp), nodesLayer = svg("g", {}, vp);
    const index = this.childrenIndex(g);
    const boxes = new Map();
    for (const n of Object.values(g.nodes)) {
      const [w, h] = this.size(n);
      boxes.set(n.uid, { x: n.x, y: n.y, w, h });
    }
    const reach = new Set();
    const walk = (u, depth) => { if (reach.has(u) || depth > 10000) return; reach.add(u); for (const c of index.get(u) || []) walk(c.uid, depth + 1); };
    walk(ROOT, 0);
    const st = this.sim.statuses;
    for (const [p, kids] of index) {
      for (const c of kids) drawLink(links, boxes.get(p), boxes.get(c.uid), st.get(c.uid), { "data-from": p, "data-to": c.uid });
    }
    const groups = new Map();
    for (const n of Object.values(g.nodes)) if (n.twin) { if (!groups.has(n.twin)) groups.set(n.twin, []); groups.get(n.twin).push(n); }
    for (const members of groups.values()) {
      members.sort((a, b) => a.x - b.x);
      for (let i = 1; i < members.length; i++) drawTwinLink(links, boxes.get(members[i - 1].uid), boxes.get(members[i].uid));
    }
    for (const n of Object.values(g.nodes)) {
      const v = this.viewNode(n);
      const box = boxes.get(n.uid);
      const key = this.scriptable(n) ? leafKey({ uid: n.uid, twin: n.twin }) : null;
      const classes = ["bt-node"];
      if (this.selection.includes(n.uid)) classes.push("selected");
      if (!reach.has(n.uid)) classes.push("detached");
      if (key && this.sim.pending.has(key)) classes.push("pending");
      const ng = drawNode(nodesLayer, v, box, st.get(n.uid), {
        "data-uid": n.uid, "data-id": n.id, "data-name": n.uid === ROOT ? "∅" : (n.name || n.id), "data-kind": v.kind,
      });
      ng.setAttribute("class", classes.join(" "));
      if (key) ng.dataset.value = STATUS_NAMES[this.sim.values.get(key) ?? SUCCESS].toLowerCase();
      if (n.twin) ng.dataset.twin = n.twin;
      const kind = v.kind;
      if (kind === "Root" || kind === "Control" || kind === "Decorator") {
        svg("circle", { cx: box.x, cy: box.y + box.h + 4, r: 5, class: "handle", "data-handle": n.uid }, ng);
      }
    }
    this.el.dataset.ticks = String(this.sim.ticks);
    this.el.dataset.root = STATUS_NAMES[st.get(ROOT) || 0].toLowerCase();
    this.drawTabs();
    const paletteSig = JSON.stringify([this.current, Object.keys(this.doc.trees), this.doc.models.map(m => m.id)]);
    if (paletteSig !== this.paletteSig) { this.paletteSig = paletteSig; this.drawPalette(); }
    const one = this.selection.length === 1 ? this.graph.nodes[this.selection[0]] : null;
    const propsSig = JSON.stringify([this.selection, one, this.sim.values.get(one ? leafKey({ uid: one.uid, twin: one.twin }) : ""),
                                     this.sim.ticking, this.sim.interval]);
    const editing = document.getElementById("props").contains(document.activeElement);
    if (propsSig !== this.propsSig && !(editing && this.propsSel === JSON.stringify(this.selection))) {
      this.propsSig = propsSig;
      this.propsSel = JSON.stringify(this.selection);
      this.drawProps();
    }
    this.drawToolbarState();
    if (this.sim.error) this.showProblems([{ text: `simulation: ${this.sim.error}` }], "");
  }

  drawTabs() {
    const el = document.getElementById("tree-tabs");
    el.innerHTML = "";
    for (const id of Object.keys(this.doc.trees)) {
      const b = document.createElement("button");
      b.textContent = (id === this.doc.main ? "★ " : "") + id;
      b.className = id === this.current ? "cur" : "";
      b.dataset.tree = id;
      b.onclick = () => { this.current = id; this.selection = []; this.sim.rt = null; this.sim.statuses = new Map(); this.render(); };
      el.appendChild(b);
    }
    const add = document.createElement("button");
    add.textContent = "+ tree";
    add.title = "add a BehaviorTree to this file";
    add.onclick = () => {
      const name = prompt("ID of the new BehaviorTree", "NewTree");
      if (name && /^[A-Za-z_][A-Za-z0-9_.-]*$/.test(name) && !this.doc.trees[name]) {
        this.mutate(() => { this.doc.trees[name] = emptyGraph(); this.current = name; });
      }
    };
    el.appendChild(add);
    const main = document.createElement("button");
    main.textContent = "set main";
    main.title = "main_tree_to_execute";
    main.onclick = () => this.mutate(() => { this.doc.main = this.current; });
    el.appendChild(main);
  }

  drawPalette() {
    const el = document.getElementById("palette");
    el.innerHTML = "";
    const search = document.createElement("input");
    search.id = "palette-search";
    search.placeholder = "add node… (N)";
    el.appendChild(search);
    const sections = [
      ["Control", Object.keys(BUILTIN_KINDS).filter(k => BUILTIN_KINDS[k] === "Control")],
      ["Decorator", Object.keys(BUILTIN_KINDS).filter(k => BUILTIN_KINDS[k] === "Decorator")],
      ["Leaf", Object.keys(BUILTIN_KINDS).filter(k => BUILTIN_KINDS[k] === "Action" || BUILTIN_KINDS[k] === "Condition")],
      ["This file", this.doc.models.filter(m => m.kind === "Action" || m.kind === "Condition").map(m => m.id)],
      ["SubTree", Object.keys(this.doc.trees).filter(t => t !== this.current).map(t => `SubTree:${t}`)],
    ];
    const buttons = [];
    for (const [title, ids] of sections) {
      if (!ids.length) continue;
      const h = document.createElement("h4");
      h.textContent = title;
      el.appendChild(h);
      for (const id of ids) {
        const b = document.createElement("button");
        b.textContent = id.startsWith("SubTree:") ? `⊂ ${id.slice(8)}` : id;
        b.dataset.add = id;
        b.onclick = () => this.addFromPalette(id);
        el.appendChild(b);
        buttons.push(b);
      }
    }
    const h = document.createElement("h4");
    h.textContent = "New leaf";
    el.appendChild(h);
    const name = document.createElement("input");
    name.id = "new-leaf-name";
    name.placeholder = "ID, e.g. IsBatteryLow";
    el.appendChild(name);
    for (const kind of ["Action", "Condition"]) {
      const b = document.createElement("button");
      b.textContent = `+ ${kind}`;
      b.dataset.newLeaf = kind;
      b.onclick = () => { if (this.addCustom(name.value, kind)) { name.value = ""; this.drawPalette(); } };
      el.appendChild(b);
    }
    search.addEventListener("input", () => {
      const q = search.value.toLowerCase();
      for (const b of buttons) b.hidden = q && !b.textContent.toLowerCase().includes(q);
    });
    search.addEventListener("keydown", e => {
      if (e.key === "Enter") {
        const first = buttons.find(b => !b.hidden);
        if (first) first.click();
        search.value = ""; search.dispatchEvent(new Event("input"));
        this.el.focus();
      } else if (e.key === "Escape") { this.el.focus(); }
    });
  }

  addFromPalette(id) {
    if (id.startsWith("SubTree:")) this.addNode({ id: id.slice(8), subtree: true });
    else this.addNode({ id });
  }

  drawProps() {
    const el = document.getElementById("props");
    el.innerHTML = "";
    const g = this.graph;
    if (this.selection.length !== 1 || this.selection[0] === ROOT) {
      el.innerHTML = `<div class="note">${this.selection.length} selected. Select one node to edit it.<br>
        Simulation: ${this.sim.ticking ? "ticking" : "stopped"} every ${this.sim.interval} ms.</div>`;
      return;
    }
    const n = g.nodes[this.selection[0]];
    const kind = this.kindOf(n);
    const field = (label, value, onchange, id) => {
      const l = document.createElement("label");
      l.textContent = label;
      const i = document.createElement("input");
      i.type = "text"; i.value = value ?? ""; if (id) i.id = id;
      i.addEventListener("change", () => onchange(i.value));
      l.appendChild(i);
      el.appendChild(l);
      return i;
    };
    const info = document.createElement("div");
    info.className = "note";
    info.textContent = `${kind} ${n.subtree ? "SubTree " : ""}${n.id}`;
    el.appendChild(info);
    field("name", n.name, v => this.mutate(() => { n.name = v.trim() || null; }), "prop-name");
    if (this.isLeaf(n)) field("twin group", n.twin, v => this.mutate(() => { n.twin = v.trim() || null; }), "prop-twin");
    if (n.subtree) {
      const l = document.createElement("label");
      const c = document.createElement("input");
      c.type = "checkbox"; c.checked = !!n.autoremap;
      c.addEventListener("change", () => this.mutate(() => { n.autoremap = c.checked; }));
      l.append(c, " _autoremap");
      el.appendChild(l);
    }
    const model = this.doc.models.find(m => m.id === n.id);
    const declared = (n.subtree ? model?.ports : (this.builtinPorts[n.id] || model?.ports)) || [];
    const names = [...new Set([...declared.map(p => p.name), ...Object.keys(n.ports || {})])];
    for (const p of names) {
      field(`port ${p}`, (n.ports || {})[p], v => this.mutate(() => {
        if (v === "") delete n.ports[p]; else n.ports = { ...(n.ports || {}), [p]: v };
      }), `prop-port-${p}`);
    }
    if (!BUILTIN_KINDS[n.id] || n.subtree) {
      const add = field("add port (name=value)", "", v => {
        const [k, ...rest] = v.split("=");
        const key = k.trim();
        if (!/^[A-Za-z_][A-Za-z0-9_]*$/.test(key)) { this.toast("a port name is letters, digits and '_'"); return; }
        this.mutate(() => {
          n.ports = { ...(n.ports || {}), [key]: rest.join("=").trim() };
          if (!n.subtree) {
            let m = this.doc.models.find(x => x.id === n.id);
            if (!m) { m = { id: n.id, kind, ports: [] }; this.doc.models.push(m); }
            if (!m.ports.some(x => x.name === key)) m.ports.push({ name: key, direction: "input", type: null, default: null, description: "" });
          }
        });
      }, "prop-add-port");
      add.placeholder = "goal={target}";
    }
    if (this.scriptable(n)) {
      const key = leafKey({ uid: n.uid, twin: n.twin });
      const s = document.createElement("div");
      s.className = "note";
      s.textContent = `debug status: ${STATUS_NAMES[this.sim.values.get(key) ?? SUCCESS]} (double-click to change)`;
      el.appendChild(s);
    }
  }

  // ---- toolbar, canvas and keys --------------------------------------------------------------------------
  buildToolbar() {
    const bar = document.getElementById("studio-bar");
    const items = [
      ["open", "Open", "Ctrl+O", () => document.getElementById("open-file").click()],
      ["robot", "Robot's tree", "R", () => this.openRobotTree()],
      ["import", "Import subtree", "Ctrl+I", () => document.getElementById("import-file").click()],
      ["save", "Save XML", "Ctrl+S", () => this.save()],
      ["svg", "SVG", "Ctrl+E", () => this.exportAs("svg")],
      ["tex", "TikZ", "Ctrl+Shift+E", () => this.exportAs("tex")],
      ["validate", "Validate", "V", () => this.validate()],
      null,
      ["undo", "Undo", "Ctrl+Z", () => this.undo()], ["redo", "Redo", "Ctrl+Y", () => this.redo()],
      ["cut", "Cut", "Ctrl+X", () => this.cut()], ["copy", "Copy", "Ctrl+C", () => this.copy()],
      ["paste", "Paste", "Ctrl+V", () => this.paste()], ["delete", "Delete", "Del", () => this.deleteSelection()],
      null,
      ["link", "Link", "L", () => this.linkSelected()], ["unlink", "Unlink", "U", () => this.unlink(this.selection)],
      ["twins", "Twins", "T", () => this.linkTwins()], ["grid", "Grid", "G", () => { this.snap = !this.snap; this.render(); }],
      ["arrange", "Auto-arrange", "A", () => this.autoArrange()],
      null,
      ["tick", "▶ Tick", "F5", () => this.toggleTicking()], ["step", "Step", "F6", () => this.tick()],
      ["reset", "Reset", "F7", () => { this.resetSim(); this.render(); }],
    ];
    for (const item of items) {
      if (!item) { const s = document.createElement("span"); s.className = "sep"; bar.appendChild(s); continue; }
      const [id, label, key, fn] = item;
      const b = document.createElement("button");
      b.id = `studio-${id}`; b.textContent = label; b.title = `${label} (${key})`;
      b.addEventListener("click", () => { fn(); this.el.focus(); });
      bar.appendChild(b);
    }
    const l = document.createElement("label");
    l.textContent = " every ";
    const i = document.createElement("input");
    i.id = "tick-interval"; i.type = "number"; i.min = "20"; i.step = "50"; i.value = String(this.sim.interval);
    i.style.width = "64px";
    i.addEventListener("change", () => this.setInterval(Number(i.value)));
    l.append(i, " ms");
    bar.appendChild(l);
    const help = document.createElement("button");
    help.textContent = "?"; help.title = "keyboard shortcuts (? or F1)";
    help.onclick = () => this.toggleHelp();
    bar.appendChild(help);
  }

  drawToolbarState() {
    const t = document.getElementById("studio-tick");
    if (t) { t.classList.toggle("on", this.sim.ticking); t.textContent = this.sim.ticking ? "■ Stop" : "▶ Tick"; }
    const g = document.getElementById("studio-grid");
    if (g) g.classList.toggle("on", this.snap);
    const i = document.getElementById("tick-interval");
    if (i && document.activeElement !== i) i.value = String(this.sim.interval);
  }

  toggleHelp(force) {
    const el = document.getElementById("help-overlay");
    const show = force ?? el.hidden;
    el.hidden = !show;
    if (show) el.innerHTML = `<b>BT studio shortcuts</b><table>${SHORTCUTS.map(([k, d]) => `<tr><td><kbd>${k}</kbd></td><td>${d}</td></tr>`).join("")}</table>`;
  }

  linkSelected() {
    if (this.selection.length < 2) { this.toast("select the parent first, then its children (Shift+click), then L"); return; }
    this.link(this.selection[0], this.selection.slice(1));
  }

  toast(text) {
    const el = document.getElementById("toast");
    el.textContent = text;
    el.hidden = false;
    clearTimeout(this.toastTimer);
    this.toastTimer = setTimeout(() => { el.hidden = true; }, 2500);
  }

  point(evt) {
    const r = this.el.getBoundingClientRect();
    return { x: (evt.clientX - r.left - this.view.x) / this.view.k, y: (evt.clientY - r.top - this.view.y) / this.view.k };
  }

  bindCanvas() {
    const el = this.el;
    el.addEventListener("pointerdown", evt => {
      el.focus();
      const target = evt.target;
      const handle = target.closest?.("[data-handle]");
      const nodeEl = target.closest?.("[data-uid]");
      const p = this.point(evt);
      if (handle) {
        this.drag = { kind: "link", from: handle.dataset.handle, start: p };
      } else if (nodeEl) {
        const uid = nodeEl.dataset.uid;
        // a double click, detected here: every click redraws the canvas, so the browser's own
        // dblclick would not find the same element twice
        const now = performance.now();
        const last = this.lastDown;
        this.lastDown = { uid, t: now };
        if (last && last.uid === uid && now - last.t < 450 && !evt.shiftKey) {
          this.lastDown = null;
          this.drag = null;
          this.doubleClick(uid);
          return;
        }
        if (evt.shiftKey || evt.ctrlKey) {
          this.selection = this.selection.includes(uid) ? this.selection.filter(u => u !== uid) : [...this.selection, uid];
        } else if (!this.selection.includes(uid)) this.selection = [uid];
        const g = this.graph;
        this.drag = { kind: "move", start: p, moved: false, before: this.snapshot(),
                      origin: this.selection.map(u => [u, g.nodes[u].x, g.nodes[u].y]) };
        this.render();
      } else {
        this.drag = { kind: "pan", sx: evt.clientX, sy: evt.clientY, vx: this.view.x, vy: this.view.y, moved: false };
      }
      el.setPointerCapture(evt.pointerId);
    });
    el.addEventListener("pointermove", evt => {
      const d = this.drag;
      if (!d) return;
      if (d.kind === "pan") {
        const dx = evt.clientX - d.sx, dy = evt.clientY - d.sy;
        if (Math.abs(dx) + Math.abs(dy) > 3) d.moved = true;
        this.view.x = d.vx + dx; this.view.y = d.vy + dy;
        this.render();
      } else if (d.kind === "move") {
        const p = this.point(evt);
        const dx = p.x - d.start.x, dy = p.y - d.start.y;
        if (Math.abs(dx) + Math.abs(dy) > 2) d.moved = true;
        if (!d.moved) return;
        for (const [u, x, y] of d.origin) {
          const n = this.graph.nodes[u];
          if (n) { n.x = this.snapped(x + dx); n.y = this.snapped(y + dy); }
        }
        this.render();
      } else if (d.kind === "link") {
        const p = this.point(evt);
        this.render();
        const vp = el.querySelector(".viewport");
        const from = this.graph.nodes[d.from];
        const [, h] = this.size(from);
        svg("line", { x1: from.x, y1: from.y + h, x2: p.x, y2: p.y, stroke: "#fb8500", "stroke-width": 2, "stroke-dasharray": "4,3" }, vp);
      }
    });
    el.addEventListener("pointerup", evt => {
      const d = this.drag;
      this.drag = null;
      if (!d) return;
      if (d.kind === "pan" && !d.moved) { this.selection = []; this.render(); }
      if (d.kind === "move" && d.moved) {
        this.undoStack.push(d.before);
        this.redoStack = [];
        this.render();
      }
      if (d.kind === "link") {
        const hit = document.elementsFromPoint(evt.clientX, evt.clientY).map(e => e.closest?.("[data-uid]")).find(Boolean);
        if (hit && hit.dataset.uid !== d.from) this.link(d.from, [hit.dataset.uid]);
        else this.render();
      }
    });
    el.addEventListener("wheel", evt => {
      evt.preventDefault();
      const r = el.getBoundingClientRect();
      const mx = evt.clientX - r.left, my = evt.clientY - r.top;
      const k = Math.max(0.2, Math.min(4, this.view.k * (evt.deltaY < 0 ? 1.1 : 1 / 1.1)));
      this.view.x = mx - ((mx - this.view.x) * k) / this.view.k;
      this.view.y = my - ((my - this.view.y) * k) / this.view.k;
      this.view.k = k;
      this.render();
    }, { passive: false });
  }

  bindFiles() {
    const read = (input, fn) => input.addEventListener("change", async () => {
      const file = input.files[0];
      if (!file) return;
      await fn(await file.text(), file.name);
      input.value = "";
    });
    read(document.getElementById("open-file"), (text, name) => this.openXml(text, name));
    read(document.getElementById("import-file"), (text, name) => this.importXml(text, name));
  }

  // Keys reach the studio only while its tab is shown (app.js routes them here).
  onKey(e) {
    const typing = ["INPUT", "TEXTAREA", "SELECT"].includes(document.activeElement?.tagName);
    const ctrl = e.ctrlKey || e.metaKey;
    const k = e.key;
    const run = fn => { e.preventDefault(); fn(); };
    if (k === "F5") return run(() => this.toggleTicking());
    if (k === "F6") return run(() => this.tick());
    if (k === "F7") return run(() => { this.resetSim(); this.render(); });
    if (k === "F1") return run(() => this.toggleHelp());
    if (k === "F2") return run(() => document.getElementById("prop-name")?.focus());
    if (ctrl && k.toLowerCase() === "s") return run(() => this.save());
    if (ctrl && k.toLowerCase() === "o") return run(() => document.getElementById("open-file").click());
    if (ctrl && k.toLowerCase() === "i") return run(() => document.getElementById("import-file").click());
    if (ctrl && k.toLowerCase() === "e") return run(() => this.exportAs(e.shiftKey ? "tex" : "svg"));
    if (typing) return;
    if (ctrl && k.toLowerCase() === "z") return run(() => (e.shiftKey ? this.redo() : this.undo()));
    if (ctrl && k.toLowerCase() === "y") return run(() => this.redo());
    if (ctrl && k.toLowerCase() === "c") return run(() => this.copy());
    if (ctrl && k.toLowerCase() === "x") return run(() => this.cut());
    if (ctrl && k.toLowerCase() === "v") return run(() => this.paste());
    if (ctrl && k.toLowerCase() === "a") return run(() => { this.selection = Object.keys(this.graph.nodes).filter(u => u !== ROOT); this.render(); });
    if (ctrl || e.altKey) return;
    if (k === "Delete" || k === "Backspace") return run(() => this.deleteSelection());
    if (k === "Escape") return run(() => { this.toggleHelp(false); this.selection = []; this.render(); });
    if (k === "?") return run(() => this.toggleHelp());
    if (k === "+" || k === "=") return run(() => this.setInterval(this.sim.interval / 2));
    if (k === "-") return run(() => this.setInterval(this.sim.interval * 2));
    if (k === "PageUp" || k === "PageDown") {
      return run(() => {
        const ids = Object.keys(this.doc.trees);
        const i = (ids.indexOf(this.current) + (k === "PageDown" ? 1 : ids.length - 1)) % ids.length;
        this.current = ids[i]; this.selection = []; this.render();
      });
    }
    if (k === "Home") return run(() => { this.fitView(); this.render(); });
    const step = (e.shiftKey ? 5 : 1) * GRID;
    const arrows = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (arrows[k]) return run(() => this.moveSelection(...arrows[k]));
    const lower = k.toLowerCase();
    if (lower === "n" && e.shiftKey) return run(() => this.newDocument());
    if (lower === "t" && e.shiftKey) return run(() => this.unlinkTwins());
    if (e.shiftKey && lower !== "?") return;
    const letters = {
      n: () => document.getElementById("palette-search").focus(), l: () => this.linkSelected(),
      u: () => this.unlink(this.selection), t: () => this.linkTwins(), g: () => { this.snap = !this.snap; this.render(); },
      a: () => this.autoArrange(), v: () => this.validate(), r: () => this.openRobotTree(),
    };
    if (letters[lower]) return run(letters[lower]);
  }
}

function download(name, text, type) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

export { COLOURS };
