// Every built-in node of BehaviorTree.CPP 4.10 for the studio's interpreter (btsim.js), each a port of
// robot_agent/bt's (controls/, decorators/, actions/): CONTROLS, DECORATORS and LEAVES map node IDs to
// factories `(spec, runtime) => node`. Timing nodes read the runtime's (simulated) clock.

import { FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS } from "./btdraw.js";
import { RNode, SimError } from "./btcore.js";
import { Script } from "./btscript.js";

const COMPLETED = s => s === SUCCESS || s === FAILURE;

// ---- the Sequence and Fallback families --------------------------------------------------------------
class Chain extends RNode {
  constructor(spec, rt, passing, { reactive = false, keepIndex = false, interruptible = false } = {}) {
    super(spec, rt);
    Object.assign(this, { passing, deciding: passing === SUCCESS ? FAILURE : SUCCESS, reactive, keepIndex,
                          interruptible, idx: 0, skipped: 0 });
  }
  tick() { return this.reactive ? this.tickReactive() : this.tickMemory(); }
  tickMemory() {
    if (this.status === IDLE) this.skipped = 0;
    this.status = RUNNING;
    const kids = this.children, n = kids.length;
    while (this.idx < n) {
      const child = kids[this.idx];
      const prev = child.status;
      const s = child.execute();
      if (s === this.passing) {
        this.idx++;
        if (this.interruptible && prev === IDLE && this.idx < n) { this.wakeUp(); return RUNNING; }
      } else if (s === SKIPPED) { this.idx++; this.skipped++; }
      else if (s === RUNNING) return RUNNING;
      else if (s === this.deciding) {
        if (this.keepIndex) { for (let i = this.idx; i < n; i++) this.haltChild(kids[i]); }
        else { this.resetChildren(); this.idx = 0; }
        return s;
      } else throw new SimError(`${child.name} returned ${s}`);
    }
    const all = this.skipped === n;
    this.resetChildren(); this.idx = 0; this.skipped = 0;
    return all ? SKIPPED : this.passing;
  }
  tickReactive() {
    this.status = RUNNING;
    let allSkipped = true;
    const kids = this.children;
    for (let i = 0; i < kids.length; i++) {
      const s = kids[i].execute();
      allSkipped = allSkipped && s === SKIPPED;
      if (s === RUNNING) { kids.forEach((c, j) => { if (j !== i) this.haltChild(c); }); return RUNNING; }
      if (s === this.deciding) { this.resetChildren(); return s; }
      if (s === SKIPPED) this.haltChild(kids[i]);
      else if (s !== this.passing) throw new SimError(`${kids[i].name} returned ${s}`);
    }
    this.resetChildren();
    return allSkipped ? SKIPPED : this.passing;
  }
  halt() { if (!this.keepIndex) this.idx = 0; this.skipped = 0; this.resetChildren(); this.status = IDLE; }
}

class Parallel extends RNode {
  constructor(spec, rt, all = false) { super(spec, rt); this.all = all; this.done = new Set(); this.succ = 0; this.fail = 0; }
  threshold(v) { const n = this.children.length; return v < 0 ? Math.max(n + v + 1, 0) : v; }
  tick() { return this.all ? this.tickAll() : this.tickSome(); }
  tickSome() {
    const n = this.children.length;
    const st = this.intPort("success_count", -1), needS = this.threshold(st);
    const needF = this.threshold(this.intPort("failure_count", 1));
    if (n < needS || n < needF) throw new SimError(`Parallel "${this.name}": thresholds do not fit ${n} children`);
    this.status = RUNNING;
    let skipped = 0;
    for (let i = 0; i < n; i++) {
      if (!this.done.has(i)) {
        const s = this.children[i].execute();
        if (s === SUCCESS) { this.done.add(i); this.succ++; }
        else if (s === FAILURE) { this.done.add(i); this.fail++; }
        else if (s === SKIPPED) skipped++;
      }
      if (this.succ >= needS || (st < 0 && this.succ + skipped >= needS)) return this.end(SUCCESS);
      if (n - this.fail < needS || this.fail === needF) return this.end(FAILURE);
    }
    return skipped === n ? SKIPPED : RUNNING;
  }
  tickAll() {
    const n = this.children.length, needF = this.threshold(this.intPort("max_failures", 1));
    if (n < needF) throw new SimError(`ParallelAll "${this.name}": max_failures does not fit ${n} children`);
    this.status = RUNNING;
    let skipped = 0;
    for (let i = 0; i < n; i++) {
      if (this.done.has(i)) continue;
      const s = this.children[i].execute();
      if (s === SUCCESS) this.done.add(i);
      else if (s === FAILURE) { this.done.add(i); this.fail++; }
      else if (s === SKIPPED) skipped++;
    }
    if (skipped === n) return SKIPPED;
    if (skipped + this.done.size >= n) {
      this.children.forEach(c => this.haltChild(c));
      const s = this.fail >= needF ? FAILURE : SUCCESS;
      this.done = new Set(); this.fail = 0;
      return s;
    }
    return RUNNING;
  }
  end(s) { this.done = new Set(); this.succ = this.fail = 0; this.resetChildren(); return s; }
  halt() { this.done = new Set(); this.succ = this.fail = 0; this.resetChildren(); this.status = IDLE; }
}

class IfThenElse extends RNode {
  constructor(spec, rt) { super(spec, rt); this.arity = [2, 3]; this.branch = 0; }
  tick() {
    const n = this.children.length;
    this.status = RUNNING;
    if (this.branch === 0) {
      const c = this.children[0].execute();
      if (c === RUNNING) return RUNNING;
      if (c === SUCCESS) this.branch = 1;
      else if (c === FAILURE) { if (n === 3) this.branch = 2; else return FAILURE; }
    }
    if (this.branch > 0) {
      const s = this.children[this.branch].execute();
      if (s === RUNNING) return RUNNING;
      this.resetChildren(); this.branch = 0;
      return s;
    }
    throw new SimError(`IfThenElse "${this.name}": its condition returned ${SKIPPED}`);
  }
  halt() { this.branch = 0; this.resetChildren(); this.status = IDLE; }
}

class WhileDoElse extends RNode {
  constructor(spec, rt) { super(spec, rt); this.arity = [2, 3]; }
  tick() {
    const kids = this.children, n = kids.length;
    this.status = RUNNING;
    const c = kids[0].execute();
    if (c === RUNNING) return RUNNING;
    let s = IDLE;
    if (c === SUCCESS) { if (n === 3) this.haltChild(kids[2]); s = kids[1].execute(); }
    else if (c === FAILURE) { if (n === 3) { this.haltChild(kids[1]); s = kids[2].execute(); } else s = FAILURE; }
    if (s === RUNNING) return RUNNING;
    if (s === IDLE) throw new SimError(`WhileDoElse "${this.name}": its condition returned SKIPPED`);
    this.resetChildren();
    return s;
  }
  halt() { this.resetChildren(); this.status = IDLE; }
}

const NUMBER = /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/;
function sameCase(a, b, enums) {
  if (a === b) return true;
  const num = t => (t in enums ? enums[t] : NUMBER.test(t) ? Number(t) : null);
  const x = num(a), y = num(b);
  return x !== null && y !== null && Math.abs(x - y) <= 1.1920928955078125e-07;
}

class Switch extends RNode {
  constructor(spec, rt, cases) { super(spec, rt); this.cases = cases; this.arity = [cases + 1, cases + 1]; this.running = -1; }
  tick() {
    let match = this.cases;
    const variable = this.port("variable", null);
    if (variable !== null) {
      for (let i = 0; i < this.cases; i++) {
        const value = this.port(`case_${i + 1}`, null);
        if (value !== null && sameCase(String(variable), String(value), this.rt.enums)) { match = i; break; }
      }
    }
    if (this.running !== -1 && this.running !== match) this.haltChild(this.children[this.running]);
    const s = this.children[match].execute();
    if (s === SKIPPED) { this.running = -1; return SKIPPED; }
    if (s === RUNNING) this.running = match; else { this.resetChildren(); this.running = -1; }
    return s;
  }
  halt() { this.running = -1; this.resetChildren(); this.status = IDLE; }
}

class TryCatch extends RNode {
  constructor(spec, rt) { super(spec, rt); this.arity = [2, Infinity]; this.idx = 0; this.skipped = 0; this.inCatch = false; }
  tick() {
    if (this.status === IDLE) { this.skipped = 0; this.inCatch = false; }
    this.status = RUNNING;
    const kids = this.children, tries = kids.length - 1;
    if (this.inCatch) {
      if (kids[tries].execute() === RUNNING) return RUNNING;
      this.resetChildren(); this.idx = 0; this.inCatch = false;
      return FAILURE;
    }
    while (this.idx < tries) {
      const s = kids[this.idx].execute();
      if (s === RUNNING) return RUNNING;
      if (s === FAILURE) { this.resetChildren(); this.idx = 0; this.inCatch = true; return this.tick(); }
      if (s === SKIPPED) this.skipped++;
      this.idx++;
    }
    const all = this.skipped === tries;
    this.resetChildren(); this.idx = 0; this.skipped = 0;
    return all ? SKIPPED : SUCCESS;
  }
  halt() {
    if (this.boolPort("catch_on_halt", false) && !this.inCatch && this.status !== IDLE) {
      const kids = this.children;
      kids.slice(0, -1).forEach(c => this.haltChild(c));
      if (kids[kids.length - 1].execute() === RUNNING) this.haltChild(kids[kids.length - 1]);
    }
    this.idx = 0; this.skipped = 0; this.inCatch = false;
    this.resetChildren(); this.status = IDLE;
  }
}

export const CONTROLS = {
  Sequence: (s, rt) => new Chain(s, rt, SUCCESS),
  ReactiveSequence: (s, rt) => new Chain(s, rt, SUCCESS, { reactive: true }),
  SequenceWithMemory: (s, rt) => new Chain(s, rt, SUCCESS, { keepIndex: true, interruptible: true }),
  AsyncSequence: (s, rt) => new Chain(s, rt, SUCCESS, { interruptible: true }),
  Fallback: (s, rt) => new Chain(s, rt, FAILURE),
  ReactiveFallback: (s, rt) => new Chain(s, rt, FAILURE, { reactive: true }),
  AsyncFallback: (s, rt) => new Chain(s, rt, FAILURE, { interruptible: true }),
  Parallel: (s, rt) => new Parallel(s, rt),
  ParallelAll: (s, rt) => new Parallel(s, rt, true),
  IfThenElse: (s, rt) => new IfThenElse(s, rt),
  WhileDoElse: (s, rt) => new WhileDoElse(s, rt),
  TryCatch: (s, rt) => new TryCatch(s, rt),
  ...Object.fromEntries([2, 3, 4, 5, 6].map(n => [`Switch${n}`, (s, rt) => new Switch(s, rt, n)])),
};

// ---- decorators ------------------------------------------------------------------------------------
class Decorator extends RNode {
  get child() { return this.children[0]; }
  halt() { this.haltChild(this.child); this.status = IDLE; }
}

class Map1 extends Decorator {  // Inverter, ForceSuccess, ForceFailure
  constructor(spec, rt, fn) { super(spec, rt); this.fn = fn; }
  tick() {
    this.status = RUNNING;
    const s = this.child.execute();
    if (COMPLETED(s)) { this.haltChild(this.child); return this.fn(s); }
    return s;
  }
}

class KeepRunning extends Decorator {
  tick() {
    this.status = RUNNING;
    const s = this.child.execute();
    if (s === FAILURE) { this.haltChild(this.child); return FAILURE; }
    if (s === SUCCESS) this.haltChild(this.child);
    return RUNNING;
  }
}

class Loop extends Decorator {  // Repeat (counts SUCCESS) and RetryUntilSuccessful (counts FAILURE)
  constructor(spec, rt, counts, portName) { super(spec, rt); this.counts = counts; this.portName = portName; this.done = 0; }
  tick() {
    let limit = this.intPort(this.portName, 1);
    const ends = this.counts === SUCCESS ? FAILURE : SUCCESS;
    let looping = this.done < limit || limit === -1;
    this.status = RUNNING;
    while (looping) {
      const prev = this.child.status;
      const s = this.child.execute();
      if (s === this.counts) {
        this.done++;
        if (this.counts === FAILURE) limit = this.intPort(this.portName, limit);
        looping = this.done < limit || limit === -1;
        this.haltChild(this.child);
        if (prev === IDLE && looping) { this.wakeUp(); return RUNNING; }
      } else if (s === ends) { this.done = 0; this.haltChild(this.child); return ends; }
      else if (s === RUNNING) return RUNNING;
      else { this.haltChild(this.child); return SKIPPED; }
    }
    this.done = 0;
    return this.counts;
  }
  halt() { this.done = 0; super.halt(); }
}

class Timeout extends Decorator {
  constructor(spec, rt) { super(spec, rt); this.started = false; this.t0 = 0; this.limit = 0; this.childRunning = false; }
  tick() {
    const msec = this.intPort("msec", 1000), now = this.rt.clock();
    if (!this.started) { this.started = true; this.status = RUNNING; this.t0 = now; this.limit = msec / 1000; this.childRunning = false; }
    else if (this.limit > 0 && this.childRunning && now - this.t0 >= this.limit) {
      this.haltChild(this.child); this.started = this.childRunning = false; return FAILURE;
    }
    const s = this.child.execute();
    this.childRunning = s === RUNNING;
    if (COMPLETED(s)) { this.started = false; this.haltChild(this.child); }
    return s;
  }
  halt() { this.started = this.childRunning = false; super.halt(); }
}

class Delay extends Decorator {
  constructor(spec, rt) { super(spec, rt); this.started = false; this.t0 = 0; this.wait = 0; }
  tick() {
    const msec = this.intPort("delay_msec"), now = this.rt.clock();
    if (!this.started) {
      this.started = true; this.status = RUNNING; this.t0 = now; this.wait = msec / 1000;
      if (this.wait <= 0) this.wakeUp();
      return RUNNING;
    }
    if (now - this.t0 < this.wait) return RUNNING;
    const s = this.child.execute();
    if (COMPLETED(s)) { this.started = false; this.haltChild(this.child); }
    return s;
  }
  halt() { this.started = false; super.halt(); }
}

class RunOnce extends Decorator {
  constructor(spec, rt) { super(spec, rt); this.ticked = false; this.returned = IDLE; }
  tick() {
    const skip = this.boolPort("then_skip", true);
    if (this.ticked) return skip ? SKIPPED : this.returned;
    this.status = RUNNING;
    const s = this.child.execute();
    if (COMPLETED(s)) { this.ticked = true; this.returned = s; this.haltChild(this.child); }
    return s;
  }
}

class Precondition extends Decorator {
  constructor(spec, rt) { super(spec, rt); this.script = null; this.running = false; }
  tick() {
    const text = String(this.port("if"));
    if (!this.script || this.script.text !== text) this.script = new Script(text);
    const otherwise = this.statusPort("else", FAILURE);
    if (!this.running) this.running = this.script.check(this.env());
    if (!this.running) return otherwise;
    const s = this.child.execute();
    if (COMPLETED(s)) { this.haltChild(this.child); this.running = false; }
    return s;
  }
}

const PARSE = { LoopInt: t => Number.parseInt(t, 10), LoopDouble: Number, LoopString: String,
                LoopBool: t => ["true", "1"].includes(t.trim().toLowerCase()) };
class LoopQueue extends Decorator {
  constructor(spec, rt, type) { super(spec, rt); this.parse = PARSE[type]; this.childRunning = false; this.queue = null; }
  items(text) { return text.split(";").filter(p => p !== "").map(this.parse); }
  tick() {
    const raw = (this.spec.ports || {}).queue;
    const literal = raw !== undefined && !/^\s*\{.*\}\s*$/.test(raw);
    let popped = false;
    if (this.status === IDLE) { this.childRunning = false; this.queue = literal ? this.items(raw) : null; }
    if (!this.childRunning) {
      if (!literal) {
        const v = this.port("queue", null);
        if (Array.isArray(v) && this.queue === null) this.queue = [...v];
        else if (typeof v === "string" && this.queue === null) this.queue = this.items(v);
      }
      if (this.queue && this.queue.length) { this.output("value", this.queue.shift()); popped = true; }
    }
    if (!popped && !this.childRunning) return this.statusPort("if_empty", SUCCESS);
    if (this.status === IDLE) this.status = RUNNING;
    const s = this.child.execute();
    this.childRunning = s === RUNNING;
    if (COMPLETED(s)) this.haltChild(this.child);
    if (s === FAILURE) return FAILURE;
    return RUNNING;
  }
  halt() { this.childRunning = false; super.halt(); }
}

function entryKey(spec) {
  const raw = (spec.ports || {}).entry || "";
  const m = /^\s*\{(.*)\}\s*$/.exec(raw);
  return m ? m[1].trim() : raw;
}

class EntryUpdated extends Decorator {
  constructor(spec, rt, otherwise) { super(spec, rt); this.otherwise = otherwise; this.seq = 0; this.childRunning = false; }
  tick() {
    if (!this.childRunning) {
      const current = this.bb.sequenceId(entryKey(this.spec));
      const previous = this.seq;
      if (current !== null) this.seq = current;
      if (current === null || previous === current) return this.otherwise;
    }
    const s = this.child.execute();
    this.childRunning = s === RUNNING;
    if (COMPLETED(s)) this.haltChild(this.child);
    return s;
  }
  halt() { this.childRunning = false; super.halt(); }
}

class SubTreeNode extends Decorator {
  tick() {
    if (this.status === IDLE) this.status = RUNNING;
    const s = this.child.execute();
    if (COMPLETED(s)) this.haltChild(this.child);
    return s;
  }
}

export const DECORATORS = {
  Inverter: (s, rt) => new Map1(s, rt, x => (x === SUCCESS ? FAILURE : SUCCESS)),
  ForceSuccess: (s, rt) => new Map1(s, rt, () => SUCCESS),
  ForceFailure: (s, rt) => new Map1(s, rt, () => FAILURE),
  KeepRunningUntilFailure: (s, rt) => new KeepRunning(s, rt),
  Repeat: (s, rt) => new Loop(s, rt, SUCCESS, "num_cycles"),
  RetryUntilSuccessful: (s, rt) => new Loop(s, rt, FAILURE, "num_attempts"),
  Timeout: (s, rt) => new Timeout(s, rt),
  Delay: (s, rt) => new Delay(s, rt),
  RunOnce: (s, rt) => new RunOnce(s, rt),
  Precondition: (s, rt) => new Precondition(s, rt),
  SkipUnlessUpdated: (s, rt) => new EntryUpdated(s, rt, SKIPPED),
  WaitValueUpdate: (s, rt) => new EntryUpdated(s, rt, RUNNING),
  SubTree: (s, rt) => new SubTreeNode(s, rt),
  ...Object.fromEntries(Object.keys(PARSE).map(id => [id, (s, rt) => new LoopQueue(s, rt, id)])),
};

// ---- leaves ----------------------------------------------------------------------------------------
class Sleep extends RNode {
  constructor(spec, rt) { super(spec, rt); this.until = 0; }
  tick() {
    const prev = this.status;
    if (prev === IDLE) {
      const msec = this.intPort("msec");
      if (msec <= 0) return SUCCESS;
      this.until = this.rt.clock() + msec / 1000;
      return RUNNING;
    }
    if (prev === RUNNING) return this.rt.clock() < this.until ? RUNNING : SUCCESS;
    return prev;
  }
  halt() { this.status = IDLE; }
}

const leaf = tick => (spec, rt) => { const n = new RNode(spec, rt); n.tick = () => tick(n); return n; };
const flipper = (spec, rt) => { const n = new RNode(spec, rt); let next = SUCCESS; n.tick = () => { const s = next; next = s === SUCCESS ? FAILURE : SUCCESS; return s; }; return n; };
const scriptOf = n => { const text = String(n.port("code")); if (!n.script || n.script.text !== text) n.script = new Script(text); return n.script; };

export const LEAVES = {
  AlwaysSuccess: leaf(() => SUCCESS),
  AlwaysFailure: leaf(() => FAILURE),
  Flipper: flipper,
  Script: leaf(n => { scriptOf(n).run(n.env()); return SUCCESS; }),
  ScriptCondition: leaf(n => (scriptOf(n).check(n.env()) ? SUCCESS : FAILURE)),
  SetBlackboard: leaf(n => {
    const out = String(n.port("output_key"));
    const raw = (n.spec.ports || {}).value ?? "";
    const m = /^\s*\{(.*)\}\s*$/.exec(raw);
    let value = raw;
    if (m) { if (!n.bb.has(m[1].trim())) throw new SimError(`${n.name}: {${m[1].trim()}} does not exist`); value = n.bb.get(m[1].trim()); }
    if (typeof value === "string" && n.bb.has(out) && typeof n.bb.get(out) === "number") value = Number(value);
    n.bb.set(out, value);
    return SUCCESS;
  }),
  UnsetBlackboard: leaf(n => { n.bb.unset(String(n.port("key"))); return SUCCESS; }),
  Sleep: (spec, rt) => new Sleep(spec, rt),
  WasEntryUpdated: leaf(n => {
    const current = n.bb.sequenceId(entryKey(n.spec));
    if (current === null) return FAILURE;
    const previous = n.seq || 0;
    n.seq = current;
    return previous !== current ? SUCCESS : FAILURE;
  }),
};
