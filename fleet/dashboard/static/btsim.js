// The studio's debug mode: a small behavior-tree interpreter in the browser, with the same semantics as
// btfleet's runtime (robot_agent/bt) for the nodes it ships. Every Action and Condition that is not a
// built-in returns the status the designer set for it (default SUCCESS); twins share one status.
//
// Node ids are the depth-first order of the built tree, SubTrees expanded, exactly as the Python
// runtime numbers them, so a tick here and a tick of `btfleet bt simulate` can be compared node by node.
// As there, a composite records how far it got in a tick, and `snapshot()` rebuilds {id: status} for
// the nodes the last tick reached (a twin group one of whose members was reached shows on all).

import { BUILTIN_KINDS, FAILURE, IDLE, RUNNING, SUCCESS, canonical } from "./btdraw.js";

export class SimError extends Error {}

class RNode {
  constructor(spec) { this.spec = spec; this.children = []; this.id = -1; }
  halt() {}
  collect(status, out) { out.set(this.id, status); }
}

class Chain extends RNode {
  // Sequence family (passing = SUCCESS) and Fallback family (passing = FAILURE).
  constructor(spec, passing, { reactive = false, memory = false } = {}) {
    super(spec);
    Object.assign(this, { passing, reactive, memory, idx: 0, running: false, run: -1, first: 0, last: -1 });
  }
  tick() {
    const kids = this.children, n = kids.length, pass = this.passing;
    const start = this.reactive ? 0 : this.idx;
    let k = start, s = pass;
    for (; k < n; k++) { s = kids[k].tick(); if (s !== pass) break; }
    this.first = start;
    if (k === n) { this.last = n - 1; this.idx = 0; this.running = false; this.run = -1; return pass; }
    this.last = k;
    if (this.reactive) {
      if (this.run > k) kids[this.run].halt();
      this.run = s === RUNNING ? k : -1;
      return s;
    }
    if (s === RUNNING) { this.idx = k; this.running = true; return RUNNING; }
    this.idx = this.memory ? k : 0;  // SequenceWithMemory: the failed child is where the next tick starts
    this.running = false;
    return s;
  }
  halt() {
    if (this.reactive) {
      if (this.run >= 0) { this.children[this.run].halt(); this.run = -1; }
      return;
    }
    if (this.running) { this.running = false; this.children[this.idx].halt(); }
    if (!this.memory) this.idx = 0;
  }
  collect(status, out) {
    out.set(this.id, status);
    for (let k = this.first; k < this.last; k++) this.children[k].collect(this.passing, out);
    if (this.last >= this.first) this.children[this.last].collect(status, out);
  }
}

class Parallel extends RNode {
  constructor(spec) {
    super(spec);
    this.successCount = intPort(spec, "success_count", -1);
    this.failureCount = intPort(spec, "failure_count", 1);
  }
  ready() {
    const n = this.children.length, s = this.successCount, f = this.failureCount;
    this.needS = s < 0 ? n + s + 1 : s;
    this.needF = f < 0 ? n + f + 1 : f;
    if (!(this.needS >= 0 && this.needS <= n) || !(this.needF >= 0 && this.needF <= n)) {
      throw new SimError(`Parallel "${this.spec.name || "Parallel"}": success_count ${s} / failure_count ${f} do not fit ${n} children`);
    }
    this.done = new Array(n).fill(false);
    this.stat = new Array(n).fill(-1);
    this.succ = 0; this.fail = 0;
  }
  tick() {
    const n = this.children.length;
    for (let i = 0; i < n; i++) {
      if (this.done[i]) { this.stat[i] = -1; continue; }
      const s = this.children[i].tick();
      this.stat[i] = s;
      if (s === SUCCESS) { this.done[i] = true; this.succ++; }
      else if (s === FAILURE) { this.done[i] = true; this.fail++; }
      if (this.succ >= this.needS) { this.finish(i); return SUCCESS; }
      if (n - this.fail < this.needS || this.fail >= this.needF) { this.finish(i); return FAILURE; }
    }
    return RUNNING;
  }
  finish(last) {
    for (let j = last + 1; j < this.children.length; j++) this.stat[j] = -1;
    this.reset();
  }
  reset() {
    this.children.forEach((c, j) => { if (!this.done[j]) c.halt(); this.done[j] = false; });
    this.succ = 0; this.fail = 0;
  }
  halt() { this.reset(); }
  collect(status, out) {
    out.set(this.id, status);
    this.stat.forEach((s, i) => { if (s >= 0) this.children[i].collect(s, out); });
  }
}

class Decorator extends RNode {
  constructor(spec, fn) { super(spec); this.fn = fn; this.childStatus = -1; }
  get child() { return this.children[0]; }
  tick() {
    const s = this.child.tick();
    this.childStatus = s;
    return s === RUNNING ? RUNNING : this.fn(s);
  }
  halt() { this.child.halt(); }
  collect(status, out) {
    out.set(this.id, status);
    if (this.childStatus >= 0) this.child.collect(this.childStatus, out);
  }
}

class Loop extends Decorator {
  // Repeat (until = SUCCESS counts cycles) and RetryUntilSuccessful (until = FAILURE counts attempts).
  constructor(spec, counted, portName) {
    super(spec, null);
    this.counted = counted;
    this.limit = intPort(spec, portName, 1);
    this.count = 0;
  }
  tick() {
    const other = this.counted === SUCCESS ? FAILURE : SUCCESS;
    const finished = this.counted === SUCCESS ? SUCCESS : FAILURE;
    if (this.limit !== -1 && this.count >= this.limit) { this.childStatus = -1; this.count = 0; return finished; }
    for (;;) {
      const s = this.child.tick();
      this.childStatus = s;
      if (s === this.counted) {
        this.count++;
        if (this.limit === -1) return RUNNING;
        if (this.count >= this.limit) { this.count = 0; return finished; }
      } else if (s === other) { this.count = 0; return other; }
      else return RUNNING;
    }
  }
  halt() { this.count = 0; this.child.halt(); }
}

class Timeout extends Decorator {
  constructor(spec, clock) {
    super(spec, null);
    this.limit = intPort(spec, "msec", 1000) / 1000;
    this.clock = clock; this.started = false; this.t0 = 0;
  }
  tick() {
    const now = this.clock();
    if (!this.started) { this.started = true; this.t0 = now; }
    else if (now - this.t0 >= this.limit) {
      this.started = false; this.childStatus = -1; this.child.halt(); return FAILURE;
    }
    const s = this.child.tick();
    this.childStatus = s;
    if (s === RUNNING) return RUNNING;
    this.started = false;
    return s;
  }
  halt() { this.started = false; this.child.halt(); }
}

class SubTreeNode extends RNode {
  tick() { return this.children[0].tick(); }
  halt() { this.children[0].halt(); }
  collect(status, out) { out.set(this.id, status); this.children[0].collect(status, out); }
}

class Leaf extends RNode {
  constructor(spec, impl) { super(spec); this.impl = impl; }
  tick() { const s = this.impl.tick(); if (this.group) this.group.status = s; return s; }
}

function scripted(values, key, kind) {
  return { key, kind, tick() {
    const s = values.get(key) ?? SUCCESS;
    if (kind === "Condition" && s === RUNNING) throw new SimError(`Condition with key ${key} cannot be RUNNING`);
    return s;
  } };
}
function flipper() { return { next: SUCCESS, tick() { const s = this.next; this.next = 5 - s; return s; } }; }
const always = s => ({ tick: () => s });

function intPort(spec, name, fallback) {
  const text = (spec.ports || {})[name];
  if (text === undefined || /^\s*\{.*\}\s*$/.test(text)) return fallback;  // blackboard refs: not simulated
  const v = Number.parseInt(text, 10);
  if (!Number.isFinite(v)) throw new SimError(`port ${name}: "${text}" is not an integer`);
  return v;
}

// Build a runnable tree from the studio's JSON node (`{id, name, ports, twin, subtree, children, uid}`).
// `trees` maps tree IDs to their JSON roots (for SubTree nodes), `kinds` gives custom IDs' kinds,
// `values` is the Map of leaf statuses the designer sets (keys from `leafKey`).
export class Runtime {
  constructor(rootSpec, { trees = {}, kinds = {}, values = new Map(), clock = null } = {}) {
    this.values = values;
    this.time = 0;
    this.clock = clock || (() => this.time);
    this.kinds = kinds;
    this.trees = trees;
    this.groups = new Map();
    this.nodes = [];
    this.leafKeys = new Map();  // runtime id -> value key, for scriptable leaves
    this.root = this.build(rootSpec, [], 0);
    const walk = n => { n.id = this.nodes.length; this.nodes.push(n); n.children.forEach(walk); };
    walk(this.root);
    for (const n of this.nodes) if (n instanceof Parallel) n.ready();
    for (const n of this.nodes) if (n instanceof Leaf && n.impl.key) this.leafKeys.set(n.id, n.impl.key);
    this.tickCount = 0;
    this.status = IDLE;
  }

  kindOf(id) { return BUILTIN_KINDS[id] || this.kinds[id] || null; }

  build(spec, stack, depth) {
    if (depth > 500) throw new SimError("the tree is too deep (a subtree cycle?)");
    const id = canonical(spec.id);
    const kids = spec.children || [];
    if (spec.subtree) {
      const sub = this.trees[id];
      if (!sub) throw new SimError(`missing subtree "${id}"`);
      if (stack.includes(id)) throw new SimError(`subtree cycle: ${[...stack, id].join(" -> ")}`);
      const node = new SubTreeNode(spec);
      node.children = [this.build(sub, [...stack, id], depth + 1)];
      return node;
    }
    const kind = this.kindOf(id);
    if (!kind) throw new SimError(`unknown node ID "${id}": declare it as an Action or a Condition`);
    let node;
    if (kind === "Action" || kind === "Condition") {
      if (kids.length) throw new SimError(`"${spec.name || id}" is a ${kind} (a leaf): it cannot have children`);
      node = this.leaf(spec, id, kind);
    } else if (kind === "Control") {
      if (!kids.length) throw new SimError(`control node "${spec.name || id}" needs at least one child`);
      node = {
        Sequence: () => new Chain(spec, SUCCESS),
        ReactiveSequence: () => new Chain(spec, SUCCESS, { reactive: true }),
        SequenceWithMemory: () => new Chain(spec, SUCCESS, { memory: true }),
        Fallback: () => new Chain(spec, FAILURE),
        ReactiveFallback: () => new Chain(spec, FAILURE, { reactive: true }),
        Parallel: () => new Parallel(spec),
      }[id]?.();
      if (!node) throw new SimError(`the studio cannot simulate the custom control node "${id}"`);
    } else if (kind === "Decorator") {
      if (kids.length !== 1) throw new SimError(`decorator "${spec.name || id}" must have exactly one child, it has ${kids.length}`);
      node = {
        Inverter: () => new Decorator(spec, s => (s === SUCCESS ? FAILURE : SUCCESS)),
        ForceSuccess: () => new Decorator(spec, () => SUCCESS),
        ForceFailure: () => new Decorator(spec, () => FAILURE),
        Repeat: () => new Loop(spec, SUCCESS, "num_cycles"),
        RetryUntilSuccessful: () => new Loop(spec, FAILURE, "num_attempts"),
        Timeout: () => new Timeout(spec, () => this.clock()),
      }[id]?.();
      if (!node) throw new SimError(`the studio cannot simulate the custom decorator "${id}"`);
    } else throw new SimError(`"${id}" is a ${kind}`);
    node.children = kids.map(k => this.build(k, stack, depth + 1));
    return node;
  }

  leaf(spec, id, kind) {
    const make = () => {
      if (id === "AlwaysSuccess") return always(SUCCESS);
      if (id === "AlwaysFailure") return always(FAILURE);
      if (id === "Flipper") return flipper();
      return scripted(this.values, leafKey(spec), kind);
    };
    if (!spec.twin) return new Leaf(spec, make());
    let group = this.groups.get(spec.twin);
    if (!group) { group = { impl: make(), members: [], status: IDLE, id }; this.groups.set(spec.twin, group); }
    else if (group.id !== id) throw new SimError(`twin group "${spec.twin}" mixes ${group.id} and ${id}`);
    const node = new Leaf(spec, group.impl);
    node.group = group;
    group.members.push(node);
    return node;
  }

  tick() {
    const s = this.root.tick();
    this.tickCount++;
    this.status = s;
    return s;
  }

  advance(seconds) { this.time += seconds; }

  reached() {
    const out = new Map();
    if (this.tickCount) this.root.collect(this.status, out);
    return out;
  }

  snapshot() {
    const out = this.reached();
    for (const group of this.groups.values()) {
      if (group.members.some(m => out.has(m.id))) for (const m of group.members) out.set(m.id, group.status);
    }
    return out;
  }
}

// The key under which the designer's status for a leaf is kept: twins share theirs.
export function leafKey(spec) { return spec.twin ? `twin:${spec.twin}` : `leaf:${spec.uid ?? spec._path ?? spec.id}`; }

// For tests and tools: run a JSON document with a script like `btfleet bt simulate --script`.
// script = {default, initial: {name: status}, changes: {tick: {name: status}}}; names are leaf names.
export function simulateDocument(doc, script = {}, ticks = 10, intervalMs = 100) {
  const trees = Object.fromEntries(doc.trees.map(t => [t.id, t.root]));
  const kinds = Object.fromEntries((doc.models || []).map(m => [m.id, m.kind]));
  let path = 0;
  const number = n => { n._path = path++; (n.children || []).forEach(number); };
  doc.trees.forEach(t => t.root && number(t.root));
  const values = new Map();
  const rt = new Runtime(trees[doc.main || doc.trees[0].id], { trees, kinds, values });
  const byName = new Map();
  for (const n of rt.nodes) {
    const key = rt.leafKeys.get(n.id);
    if (key === undefined) continue;
    const name = n.spec.name || canonical(n.spec.id);
    if (!byName.has(name)) byName.set(name, new Set());
    byName.get(name).add(key);
    values.set(key, script.default ?? SUCCESS);
  }
  const apply = assignments => {
    for (const [name, status] of Object.entries(assignments || {})) {
      for (const key of byName.get(name) || []) values.set(key, status);
    }
  };
  apply(script.initial);
  const out = [];
  for (let t = 1; t <= ticks; t++) {
    apply((script.changes || {})[t]);
    const root = rt.tick();
    out.push({ tick: t, root, nodes: Object.fromEntries(rt.snapshot()) });
    rt.advance(intervalMs / 1000);
  }
  return out;
}
