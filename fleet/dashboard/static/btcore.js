// The base of the studio's interpreter (btsim.js, btnodes.js): BehaviorTree.CPP's executeTick, haltNode and
// haltChild on every node, pre/post-condition scripts, and the scoped blackboard.

import { FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, canonical } from "./btdraw.js";

export class SimError extends Error {}

const PRE_RESULT = { _failureIf: FAILURE, _successIf: SUCCESS, _skipIf: SKIPPED };
const STATUS_WORDS = { SUCCESS, FAILURE, RUNNING, SKIPPED, IDLE };

// A blackboard scope: remapped keys and (with autoremap) every key not starting with _ live in the parent;
// @key is the root's. Each write bumps the entry's sequence number.
export class Blackboard {
  constructor(parent = null, autoremap = false) {
    this.data = new Map(); this.seq = new Map(); this.remap = {};
    this.parent = parent; this.autoremap = autoremap; this.root = parent ? parent.root : this;
  }
  resolve(key) {
    let scope = this;
    for (;;) {
      if (key.startsWith("@")) return [scope.root, key.slice(1)];
      if (scope.data.has(key) || !scope.parent) return [scope, key];
      if (key in scope.remap) key = scope.remap[key];
      else if (!scope.autoremap || key.startsWith("_")) return [scope, key];
      scope = scope.parent;
    }
  }
  has(key) { const [s, k] = this.resolve(key); return s.data.has(k); }
  get(key) { const [s, k] = this.resolve(key); return s.data.get(k); }
  set(key, value) { const [s, k] = this.resolve(key); s.data.set(k, value); s.seq.set(k, (s.seq.get(k) || 0) + 1); }
  unset(key) { const [s, k] = this.resolve(key); s.data.delete(k); s.seq.delete(k); }
  sequenceId(key) { const [s, k] = this.resolve(key); return s.data.has(k) ? s.seq.get(k) : null; }
}

export const blackboardKey = (text, port) => {
  const m = /^\s*\{(.*)\}\s*$/.exec(text ?? "");
  if (!m || text.trim().length < 3) return null;
  return m[1].trim() === "=" ? port : m[1].trim();
};

// BehaviorTree.CPP's executeTick / haltNode / haltChild, shared by every node.
export class RNode {
  constructor(spec, rt) {
    this.spec = spec; this.rt = rt; this.children = []; this.id = -1; this.status = IDLE;
    this.bb = null; this.pre = null; this.post = null;
  }
  get name() { return this.spec.name || canonical(this.spec.id); }
  env() { return { blackboard: this.bb, enums: this.rt.enums }; }
  port(name, fallback = undefined) {
    const text = (this.spec.ports || {})[name];
    if (text === undefined) return fallback;
    const key = blackboardKey(text, name);
    if (key === null) return text;
    if (!this.bb.has(key)) {
      if (fallback !== undefined) return fallback;
      throw new SimError(`${this.name}: port ${name} refers to {${key}}, which is not on the blackboard`);
    }
    return this.bb.get(key);
  }
  intPort(name, fallback) {
    const v = this.port(name, fallback);
    const n = typeof v === "number" ? v : Number.parseInt(String(v), 10);
    if (!Number.isFinite(n)) throw new SimError(`port ${name}: "${v}" is not an integer`);
    return n;
  }
  boolPort(name, fallback) {
    const v = this.port(name, fallback);
    return typeof v === "string" ? ["true", "1", "yes"].includes(v.trim().toLowerCase()) : Boolean(v);
  }
  statusPort(name, fallback) {
    const v = this.port(name, fallback);
    const s = typeof v === "number" ? v : STATUS_WORDS[String(v).trim().toUpperCase()];
    if (s === undefined) throw new SimError(`port ${name}: "${v}" is not a status`);
    return s;
  }
  output(name, value) {
    const key = blackboardKey((this.spec.ports || {})[name], name);
    if (key === null) throw new SimError(`${this.name}: output port ${name} is not mapped to a {key}`);
    this.bb.set(key, value);
  }
  execute() {
    let result = -1;
    if (this.pre) {
      for (const [name, script] of this.pre) {
        if (this.status === IDLE) {
          if (script.check(this.env())) { if (name !== "_while") { result = PRE_RESULT[name]; break; } }
          else if (name === "_while") { result = SKIPPED; break; }
        } else if (this.status === RUNNING && name === "_while" && !script.check(this.env())) {
          this.haltNode(); this.status = IDLE; result = SKIPPED; break;
        }
      }
    }
    const s = result >= 0 ? result : this.tick();
    if (this.post && (s === SUCCESS || s === FAILURE)) {
      const which = this.post[s === SUCCESS ? "_onSuccess" : "_onFailure"];
      if (which) which.run(this.env());
      if (this.post._post) this.post._post.run(this.env());
    }
    if (s !== SKIPPED) this.status = s;
    this.seenAt = this.rt.tickCount; this.seenStatus = s;
    return s;
  }
  tick() { return SUCCESS; }
  halt() {}
  haltNode() { this.halt(); if (this.post && this.post._onHalted) this.post._onHalted.run(this.env()); }
  haltChild(c) { if (c.status === RUNNING) c.haltNode(); c.status = IDLE; }
  resetChildren() { for (const c of this.children) this.haltChild(c); }
  wakeUp() { this.rt.wake = true; }
}

