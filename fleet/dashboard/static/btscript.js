// BehaviorTree.CPP 4's script language for the studio's debug mode, as robot_agent/bt/scripting runs it:
// the same tokens, binding powers, chained comparisons, assignments (:= creates, = needs the entry) and
// value rules (a string compared with a number is read as one; true/false and enum names are numbers;
// numbers are equal within float's epsilon). One difference: JavaScript has a single number type, so a
// script here does not tell an integer entry from a double one (no truncation error, 2.0 prints as 2).

export class ScriptError extends Error {}

const EPS = 1.1920928955078125e-07;
const TWO = new Set(["..", "&&", "||", "==", "!=", "<=", ">=", ":=", "+=", "-=", "*=", "/="]);
const ONE = new Set("+-*/&|^~!<>=?:();");
const ASSIGN = new Set([":=", "=", "+=", "-=", "*=", "/="]);
const COMPARE = new Set(["==", "!=", "<", ">", "<=", ">="]);
const BP = { "?": 4, "||": 6, "&&": 8, "|": 12, "^": 12, "&": 14, "+": 16, "-": 16, "..": 16, "*": 18, "/": 18 };
for (const op of ASSIGN) BP[op] = 2;
for (const op of COMPARE) BP[op] = 10;

const identStart = c => /[A-Za-z_@]/.test(c);
const identChar = c => /[A-Za-z0-9_]/.test(c);
const digit = c => /[0-9]/.test(c);

function number(src, i) {
  const n = src.length;
  const garbage = j => { while (j < n && (identChar(src[j]) || src[j] === ".")) j++; return j; };
  if (src[i] === "0" && /[xX]/.test(src[i + 1] || "")) {
    i += 2;
    const bad = i >= n || !/[0-9a-fA-F]/.test(src[i]);
    while (i < n && /[0-9a-fA-F]/.test(src[i])) i++;
    if (i < n && (src[i] === "." || identChar(src[i]))) return [garbage(i), "error"];
    return [i, bad ? "error" : "int"];
  }
  let kind = "int";
  while (i < n && digit(src[i])) i++;
  if (i < n && src[i] === ".") {
    if (src[i + 1] === ".") { /* 65.. is 65 then the concatenation */ }
    else if (digit(src[i + 1] || "")) { kind = "real"; i++; while (i < n && digit(src[i])) i++; }
    else return [garbage(i + 1), "error"];
  }
  if (i < n && /[eE]/.test(src[i])) {
    kind = "real"; i++;
    if (i < n && /[+-]/.test(src[i])) i++;
    if (i >= n || !digit(src[i])) return [i, "error"];
    while (i < n && digit(src[i])) i++;
  }
  if (i < n && identStart(src[i])) { while (i < n && identChar(src[i])) i++; return [i, "error"]; }
  return [i, kind];
}

export function tokenize(src) {
  const out = [];
  let i = 0;
  while (i < src.length) {
    const c = src[i], start = i;
    if (" \t\n\r".includes(c)) { i++; continue; }
    if (c === "'") {
      const end = src.indexOf("'", i + 1);
      if (end < 0) { out.push({ kind: "error", text: src.slice(start), pos: start }); i = src.length; }
      else { out.push({ kind: "str", text: src.slice(start + 1, end), pos: start }); i = end + 1; }
      continue;
    }
    if (digit(c)) { const [end, kind] = number(src, i); out.push({ kind, text: src.slice(start, end), pos: start }); i = end; continue; }
    if (identStart(c)) {
      i++;
      while (i < src.length && identChar(src[i])) i++;
      const text = src.slice(start, i);
      out.push({ kind: text === "true" || text === "false" ? "bool" : "name", text, pos: start });
      continue;
    }
    if (TWO.has(src.slice(i, i + 2))) { out.push({ kind: "op", text: src.slice(i, i + 2), pos: start }); i += 2; continue; }
    out.push({ kind: ONE.has(c) ? "op" : "error", text: c, pos: start });
    i++;
  }
  out.push({ kind: "end", text: "", pos: i });
  return out;
}

// ---- values ----------------------------------------------------------------------------------------
const isNum = v => typeof v === "number" || typeof v === "boolean";
const num = v => (typeof v === "boolean" ? (v ? 1 : 0) : v);
function textToNumber(text, enums) {
  if (text === "true") return 1;
  if (text === "false") return 0;
  if (enums && text in enums) return enums[text];
  const v = Number(text);
  if (text.trim() === "" || Number.isNaN(v)) throw new ScriptError(`cannot convert '${text}' to a number`);
  return v;
}
export function toBool(v) {
  if (typeof v === "boolean") return v;
  if (typeof v === "number") return v !== 0;
  const low = String(v).trim().toLowerCase();
  if (low === "true" || low === "1") return true;
  if (low === "false" || low === "0") return false;
  throw new ScriptError(`'${v}' is not a boolean`);
}
const toText = v => (typeof v === "boolean" ? (v ? "1" : "0") : String(v));
function holds(op, a, b) {
  const eq = typeof a === "number" ? Math.abs(a - b) <= EPS : a === b;
  return { "==": eq, "!=": !eq, "<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b }[op];
}
function copyInto(value, old) {
  if (old === undefined) return value;
  if (typeof value === "string" && typeof old === "string") return value;
  if (isNum(value) && isNum(old)) return typeof old === "boolean" ? toBool(value) : num(value);
  throw new ScriptError(`a ${typeof value} cannot be stored in an entry holding a ${typeof old}`);
}

// ---- the parser: each expression becomes fn(env) ------------------------------------------------------
class Parser {
  constructor(tokens) { this.t = tokens; this.i = 0; }
  peek() { return this.t[this.i]; }
  next() { const tok = this.t[this.i]; if (tok.kind !== "end") this.i++; return tok; }
  fail(msg) { throw new ScriptError(msg); }
  prefix() {
    const tok = this.next();
    if (tok.kind === "op" && "-~!".includes(tok.text) && tok.text.length === 1) {
      const [operand] = this.expr(20);
      const op = tok.text;
      return [env => {
        const v = operand(env);
        if (!isNum(v)) throw new ScriptError("invalid operator for a string");
        return op === "-" ? -num(v) : op === "~" ? ~num(v) : (num(v) ? 0 : 1);
      }, null];
    }
    if (tok.kind === "op" && tok.text === "(") {
      const inner = this.expr(0);
      if (this.next().text !== ")") this.fail(`expected ')' at position ${tok.pos}`);
      return [inner[0], null];
    }
    if (tok.kind === "bool") { const v = tok.text === "true" ? 1 : 0; return [() => v, null]; }
    if (tok.kind === "int") { const v = /^0[xX]/.test(tok.text) ? parseInt(tok.text, 16) : parseInt(tok.text, 10); return [() => v, null]; }
    if (tok.kind === "real") { const v = Number(tok.text); return [() => v, null]; }
    if (tok.kind === "str") { const v = tok.text; return [() => v, null]; }
    if (tok.kind === "name") {
      const key = tok.text;
      return [env => {
        if (env.enums && key in env.enums) return env.enums[key];
        if (!env.blackboard.has(key)) throw new ScriptError(`variable not found: ${key}`);
        return env.blackboard.get(key);
      }, key];
    }
    if (tok.kind === "error") this.fail(`invalid token '${tok.text}' at position ${tok.pos}`);
    return this.fail(`expected an operand at position ${tok.pos} (got '${tok.text}')`);
  }
  expr(minBp) {
    let left = this.prefix();
    for (;;) {
      const tok = this.peek();
      const lbp = tok.kind === "op" && tok.text in BP ? BP[tok.text] : -1;
      if (lbp < 0 || lbp < minBp) return left;
      if (ASSIGN.has(tok.text)) {
        this.next();
        if (left[1] === null) this.fail(`position ${tok.pos}: the left of '${tok.text}' is not a blackboard entry`);
        const [right] = this.expr(0);
        return [assign(left[1], tok.text, right), null];
      }
      if (tok.text === "?") {
        this.next();
        const [then] = this.expr(0);
        if (this.next().text !== ":") this.fail("expected ':' in a ternary");
        const [other] = this.expr(4);
        const cond = left[0];
        left = [env => {
          const v = cond(env);
          const ok = typeof v === "string" ? v.length > 0 || textToNumber(v) !== 0 : num(v) !== 0;
          return ok ? then(env) : other(env);
        }, null];
        return left;
      }
      if (COMPARE.has(tok.text)) {
        const ops = [], operands = [left[0]];
        while (this.peek().kind === "op" && COMPARE.has(this.peek().text)) { ops.push(this.next().text); operands.push(this.expr(11)[0]); }
        left = [env => compare(env, ops, operands), null];
        continue;
      }
      this.next();
      const [right] = this.expr(lbp + 1);
      left = [binary(tok.text, left[0], right), null];
    }
  }
}

function compare(env, ops, operands) {
  let a = operands[0](env);
  for (let i = 0; i < ops.length; i++) {
    const b = operands[i + 1](env);
    let ok;
    if (isNum(a) && isNum(b)) ok = holds(ops[i], num(a), num(b));
    else if (typeof a === "string" && typeof b === "string") ok = holds(ops[i], a, b);
    else if (typeof a === "string" && isNum(b)) ok = holds(ops[i], textToNumber(a, env.enums), num(b));
    else if (isNum(a) && typeof b === "string") ok = holds(ops[i], num(a), textToNumber(b, env.enums));
    else throw new ScriptError("cannot compare these operands");
    if (!ok) return 0;
    a = b;
  }
  return 1;
}

function binary(op, lhs, rhs) {
  return env => {
    const a = lhs(env), b = rhs(env);
    if (isNum(a) && isNum(b)) {
      const x = num(a), y = num(b);
      switch (op) {
        case "+": return x + y;
        case "-": return x - y;
        case "*": return x * y;
        case "/": return x / y;
        case "&": case "|": case "^":
          if (!Number.isInteger(x) || !Number.isInteger(y)) throw new ScriptError("binary operators need integer operands");
          return op === "&" ? x & y : op === "|" ? x | y : x ^ y;
        case "&&": return toBool(x) && toBool(y) ? 1 : 0;
        case "||": return toBool(x) || toBool(y) ? 1 : 0;
        default: throw new ScriptError("operation not permitted: .. joins strings");
      }
    }
    if (typeof a === "string" && typeof b === "string" && op === "+") return a + b;
    if (op === ".." && (typeof a === "string" || typeof b === "string")) return toText(a) + toText(b);
    throw new ScriptError(`operation not permitted: ${typeof a} ${op} ${typeof b}`);
  };
}

function assign(key, op, rhs) {
  return env => {
    const bb = env.blackboard;
    const exists = bb.has(key);
    if (!exists && op !== ":=") throw new ScriptError(`the blackboard entry [${key}] does not exist yet: use :=`);
    const value = rhs(env);
    const old = exists ? bb.get(key) : undefined;
    let out;
    if (op === ":=" || op === "=") {
      if (old === undefined) out = value;
      else if (typeof value === "string" && typeof old !== "string") {
        if (!isNum(old)) throw new ScriptError(`entry [${key}]: a string cannot be stored there`);
        out = textToNumber(value, env.enums);
      } else out = copyInto(value, old);
    } else {
      if (old === undefined) throw new ScriptError(`the left operand of ${op} is not initialized`);
      if (isNum(value)) {
        if (!isNum(old)) throw new ScriptError(`${op} needs a number in entry [${key}]`);
        const x = num(old), y = num(value);
        out = copyInto(op === "+=" ? x + y : op === "-=" ? x - y : op === "*=" ? x * y : x / y, old);
      } else if (op === "+=") out = copyInto(toText(old) + value, old);
      else throw new ScriptError(`operator ${op} is not supported for strings`);
    }
    bb.set(key, out);
    return out;
  };
}

// A parsed script: `run(env)` returns the last statement's value, `check(env)` it as a condition.
export class Script {
  constructor(text) {
    this.text = text;
    const parser = new Parser(tokenize(text));
    this.exprs = [];
    while (parser.peek().kind !== "end") {
      this.exprs.push(parser.expr(0)[0]);
      while (parser.peek().kind === "op" && parser.peek().text === ";") parser.next();
    }
    if (!this.exprs.length) throw new ScriptError("empty script");
  }
  run(env) {
    let out;
    try { for (const e of this.exprs) out = e(env); }
    catch (err) { throw new ScriptError(`error in script [${this.text}]: ${err.message}`); }
    return out;
  }
  check(env) { return toBool(this.run(env)); }
}
