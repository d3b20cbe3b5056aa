// The studio's debug mode: a behavior-tree interpreter in the browser with BehaviorTree.CPP 4.10's
// semantics, as btfleet's runtime (robot_agent/bt) has them: every built-in node, stored statuses and
// resetChildren, SKIPPED, the pre/post-condition scripts (btscript.js), scoped blackboards, and the
// wake-up signal (a tick re-ticks the root while a node asks, at most MAX_WAKEUPS times). Every Action
// and Condition that is not a built-in returns the status the designer set for it (default SUCCESS);
// twins share one status.
//
// Node ids are the depth-first order of the built tree, SubTrees expanded, exactly as the Python
// runtime numbers them, so a tick here and a tick of `btfleet bt simulate` can be compared node by node.
// `snapshot()` gives {id: status} for the nodes the last tick reached, the last pass of a node winning
// (a twin group one of whose members was reached shows on all).

import { BUILTIN_KINDS, FAILURE, IDLE, RUNNING, SUCCESS, canonical } from "./btdraw.js";
import { Blackboard, RNode, SimError, blackboardKey } from "./btcore.js";
import { Script, ScriptError } from "./btscript.js";
import { CONTROLS, DECORATORS, LEAVES } from "./btnodes.js";

export { SimError };

const MAX_WAKEUPS = 1000;
const PRE = ["_failureIf", "_successIf", "_skipIf", "_while"];

function literal(text) {
  // a literal SubTree port as BehaviorTree.CPP stores it: an int, else a double, else the text
  const t = text.trim();
  if (/^[-+]?\d+$/.test(t)) return Number.parseInt(t, 10);
  if (t !== "" && !Number.isNaN(Number(t)) && !/^[-+]?(inf|nan)/i.test(t)) return Number(t);
  return text;
}

function scripted(values, key, kind) {
  return rt => {
    const n = new RNode({}, rt);
    n.key = key;
    n.tick = () => {
      const s = values.get(key) ?? SUCCESS;
      if (kind === "Condition" && s === RUNNING) throw new SimError(`Condition with key ${key} cannot be RUNNING`);
      return s;
    };
    return n;
  };
}

class TwinLeaf extends RNode {
  constructor(spec, rt, group) { super(spec, rt); this.group = group; }
  get status() { return this.group ? this.group.impl.status : IDLE; }
  set status(v) { if (this.group) this.group.impl.status = v; }
  execute() {
    const s = this.group.impl.execute();
    this.group.status = s;
    this.seenAt = this.rt.tickCount; this.seenStatus = s;
    return s;
  }
  haltNode() { this.group.impl.haltNode(); }
}

// Build a runnable tree from the studio's JSON node (`{id, name, ports, twin, subtree, children, uid}`).
// `trees` maps tree IDs to their JSON roots (for SubTree nodes), `kinds` gives custom IDs' kinds,
// `values` is the Map of leaf statuses the designer sets (keys from `leafKey`), `enums` the scripting
// enums, `models` the document's models (defaults of SubTree ports).
export class Runtime {
  constructor(rootSpec, { trees = {}, kinds = {}, values = new Map(), clock = null, enums = {}, models = [] } = {}) {
    this.values = values;
    this.time = 0;
    this.clock = clock || (() => this.time);
    this.kinds = kinds; this.trees = trees; this.enums = enums;
    this.models = Object.fromEntries(models.map(m => [m.id, m]));
    this.groups = new Map();
    this.nodes = [];
    this.leafKeys = new Map();  // runtime id -> value key, for scriptable leaves
    this.wake = false;
    this.tickCount = 0;
    this.blackboard = new Blackboard();
    this.root = this.build(rootSpec, [], 0, this.blackboard);
    const walk = n => { n.id = this.nodes.length; this.nodes.push(n); n.children.forEach(walk); };
    walk(this.root);
    for (const n of this.nodes) {
      const impl = n.group ? n.group.impl : n;
      if (impl.key) this.leafKeys.set(n.id, impl.key);
    }
    for (const n of this.nodes) if (n.ready) n.ready();
    this.status = IDLE;
  }

  kindOf(id) { return BUILTIN_KINDS[id] || this.kinds[id] || null; }

  scripts(node, spec) {
    const other = spec.other || {};
    try {
      const pre = PRE.filter(k => k in other).map(k => [k, new Script(other[k])]);
      const post = {};
      for (const k of ["_onSuccess", "_onFailure", "_onHalted", "_post"]) if (k in other) post[k] = new Script(other[k]);
      if (pre.length) node.pre = pre;
      if (Object.keys(post).length) node.post = post;
    } catch (e) {
      if (e instanceof ScriptError) throw new SimError(`${node.name}: ${e.message}`);
      throw e;
    }
  }

  build(spec, stack, depth, bb) {
    if (depth > 500) throw new SimError("the tree is too deep (a subtree cycle?)");
    const id = canonical(spec.id);
    const kids = spec.children || [];
    if (spec.subtree) return this.subtree(spec, id, stack, depth, bb);
    const kind = this.kindOf(id);
    if (!kind) throw new SimError(`unknown node ID "${id}": declare it as an Action or a Condition`);
    let node;
    if (kind === "Action" || kind === "Condition") {
      if (kids.length) throw new SimError(`"${spec.name || id}" is a ${kind} (a leaf): it cannot have children`);
      node = this.leaf(spec, id, kind, bb);
    } else {
      const make = (kind === "Control" ? CONTROLS : DECORATORS)[id];
      if (!make) throw new SimError(`the studio cannot simulate the custom ${kind.toLowerCase()} "${id}"`);
      node = make(spec, this);
      const [low, high] = node.arity || (kind === "Decorator" ? [1, 1] : [1, Infinity]);
      if (kids.length < low || kids.length > high) {
        throw new SimError(`"${spec.name || id}" takes ${low === high ? low : `${low} to ${high}`} children, it has ${kids.length}`);
      }
    }
    node.bb = bb;
    this.scripts(node.group ? node.group.impl : node, spec);
    node.children = kids.map(k => this.build(k, stack, depth + 1, bb));
    return node;
  }

  subtree(spec, id, stack, depth, bb) {
    const sub = this.trees[id];
    if (!sub) throw new SimError(`missing subtree "${id}"`);
    if (stack.includes(id)) throw new SimError(`subtree cycle: ${[...stack, id].join(" -> ")}`);
    const auto = spec.autoremap === true;
    const scope = new Blackboard(bb, auto);
    const ports = { ...(spec.ports || {}) };
    if (!auto) for (const p of (this.models[id] || {}).ports || []) if (!(p.name in ports) && p.default != null) ports[p.name] = p.default;
    for (const [port, text] of Object.entries(ports)) {
      const key = blackboardKey(text, port);
      if (key !== null) scope.remap[port] = key; else scope.set(port, literal(text));
    }
    const node = DECORATORS.SubTree(spec, this);
    node.bb = bb;
    this.scripts(node, spec);
    node.children = [this.build(sub, [...stack, id], depth + 1, scope)];
    return node;
  }

  leaf(spec, id, kind, bb) {
    const make = () => {
      const builtin = LEAVES[id];
      const impl = builtin ? builtin(spec, this) : scripted(this.values, leafKey(spec), kind)(this);
      impl.spec = spec; impl.bb = bb;
      return impl;
    };
    if (!spec.twin) return make();
    let group = this.groups.get(spec.twin);
    if (!group) { group = { impl: make(), members: [], status: IDLE, id }; this.groups.set(spec.twin, group); }
    else if (group.id !== id) throw new SimError(`twin group "${spec.twin}" mixes ${group.id} and ${id}`);
    const node = new TwinLeaf(spec, this, group);
    group.members.push(node);
    return node;
  }

  // BehaviorTree.CPP's tickOnce: tick the root again at once while it is RUNNING and a node woke the tree.
  tick() {
    this.tickCount++;
    let s = this.root.execute();
    for (let i = 0; i < MAX_WAKEUPS && s === RUNNING && this.wake; i++) {
      this.wake = false;
      s = this.root.execute();
    }
    if (s === SUCCESS || s === FAILURE) this.root.status = IDLE;
    this.status = s;
    return s;
  }

  advance(seconds) { this.time += seconds; }

  reached() {
    const out = new Map();
    if (!this.tickCount) return out;
    for (const n of this.nodes) if (n.seenAt === this.tickCount) out.set(n.id, n.seenStatus);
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
// script = {default, initial: {name: status}, changes: {tick: {name: status}}}; names are leaf names;
// `blackboard` gives the root blackboard's first entries.
export function simulateDocument(doc, script = {}, ticks = 10, intervalMs = 100, blackboard = {}) {
  const trees = Object.fromEntries(doc.trees.map(t => [t.id, t.root]));
  const kinds = Object.fromEntries((doc.models || []).map(m => [m.id, m.kind]));
  let path = 0;
  const number = n => { n._path = path++; (n.children || []).forEach(number); };
  doc.trees.forEach(t => t.root && number(t.root));
  const values = new Map();
  const rt = new Runtime(trees[doc.main || doc.trees[0].id], { trees, kinds, values, models: doc.models || [] });
  for (const [key, value] of Object.entries(blackboard)) rt.blackboard.set(key, value);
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
