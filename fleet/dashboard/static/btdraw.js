// Drawing behavior trees in SVG with the seed's symbols and colours (as `btfleet bt render` does):
// ∅ root, ? Fallback, → Sequence, ⇒ Parallel, ! Inverter, ⇔ Flipper; ellipses for Conditions, rectangles
// for Actions, rounded boxes for decorators, a double box for SubTrees. A node the tick reached gets a
// small box in its status colour (blue success, green running, red failure) and so does the link to it;
// links to nodes the tick did not reach stay black. Twins are joined by a dashed blue link.

export const IDLE = 0, RUNNING = 1, SUCCESS = 2, FAILURE = 3, SKIPPED = 4;
export const STATUS_NAMES = ["IDLE", "RUNNING", "SUCCESS", "FAILURE", "SKIPPED"];
export const COLOURS = { [SUCCESS]: "#1f4fd8", [RUNNING]: "#1a9a3a", [FAILURE]: "#d62828", [SKIPPED]: "#8c8c8c" };
export const TWIN_COLOUR = "#3b82f6";
const SVGNS = "http://www.w3.org/2000/svg";

// BehaviorTree.CPP 4.10's built-in node IDs (all of them ship in btfleet), by kind; the seed's names
// and BehaviorTree.CPP's old spellings are aliases.
const SWITCHES = ["Switch2", "Switch3", "Switch4", "Switch5", "Switch6"];
const LOOPS = ["LoopInt", "LoopBool", "LoopDouble", "LoopString"];
export const BUILTIN_KINDS = {
  ...Object.fromEntries([
    "Sequence", "ReactiveSequence", "SequenceWithMemory", "AsyncSequence", "Fallback", "ReactiveFallback",
    "AsyncFallback", "Parallel", "ParallelAll", "IfThenElse", "WhileDoElse", "TryCatch", ...SWITCHES,
  ].map(id => [id, "Control"])),
  ...Object.fromEntries([
    "Inverter", "ForceSuccess", "ForceFailure", "KeepRunningUntilFailure", "Repeat", "RetryUntilSuccessful",
    "Timeout", "Delay", "RunOnce", "Precondition", ...LOOPS, "SkipUnlessUpdated", "WaitValueUpdate",
  ].map(id => [id, "Decorator"])),
  ...Object.fromEntries(["AlwaysSuccess", "AlwaysFailure", "Script", "SetBlackboard", "UnsetBlackboard", "Sleep",
                         "WasEntryUpdated"].map(id => [id, "Action"])),
  ScriptCondition: "Condition", Flipper: "Condition", SubTree: "SubTree",
};
export const ALIASES = {
  Selector: "Fallback", Invert: "Inverter", Success: "ForceSuccess", Failure: "ForceFailure",
  SequenceStar: "SequenceWithMemory", RetryUntilSuccesful: "RetryUntilSuccessful",
};
export const SYMBOLS = {
  Sequence: "→", ReactiveSequence: "R→", SequenceWithMemory: "→*", Fallback: "?", ReactiveFallback: "R?",
  Parallel: "⇒", Inverter: "!", ForceSuccess: "Success", ForceFailure: "Failure", Repeat: "↻",
  RetryUntilSuccessful: "↻?", Timeout: "⏱", Flipper: "⇔", SubTree: "⊂",
  AsyncSequence: "A→", AsyncFallback: "A?", ParallelAll: "⇒all", IfThenElse: "if", WhileDoElse: "while",
  TryCatch: "try", KeepRunningUntilFailure: "↻!", Delay: "⏳", RunOnce: "1×", Precondition: "pre",
  SkipUnlessUpdated: "Δ?", WaitValueUpdate: "Δ…",
  ...Object.fromEntries(SWITCHES.map(id => [id, "switch"])), ...Object.fromEntries(LOOPS.map(id => [id, "loop"])),
};
// The port a control or decorator shows next to its symbol (as robot_agent/bt/render.py's PARAMS), and its unit.
const PARAM_PORT = {
  Repeat: ["num_cycles", ""], RetryUntilSuccessful: ["num_attempts", ""], Timeout: ["msec", " ms"],
  Delay: ["delay_msec", " ms"], Precondition: ["if", ""], SkipUnlessUpdated: ["entry", ""], WaitValueUpdate: ["entry", ""],
  ...Object.fromEntries(SWITCHES.map(id => [id, ["variable", ""]])), ...Object.fromEntries(LOOPS.map(id => [id, ["queue", ""]])),
};

export function svg(tag, attrs = {}, parent = null) {
  const el = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) el.setAttribute(k, v);
  if (parent) parent.appendChild(el);
  return el;
}

export function canonical(id) { return ALIASES[id] || id; }

// What a drawn node needs: type ID, kind, name, ports; lines and shape follow from them.
export function viewOf(node) {
  const type = node.type, kind = node.kind, name = node.name || type;
  const sym = SYMBOLS[type] || "";
  let lines, shape;
  if (node.root) { lines = ["∅"]; shape = "circle"; }
  else if ((kind === "Action" || kind === "Condition") && type !== "Flipper") { lines = [name]; }
  else if (kind === "SubTree") {
    lines = [`${sym} ${node.tree || type}`];
    if (node.name && node.name !== node.tree) lines.push(node.name);
  } else {
    const [portName, unit] = PARAM_PORT[type] || [null, ""];
    const value = portName ? (node.ports || {})[portName] : undefined;
    const param = value === undefined ? "" : ` ${value}${unit}`;
    lines = [sym + param];
    if (node.name && node.name !== type) lines.push(node.name);
  }
  if (!shape) shape = { Condition: "ellipse", Decorator: "rounded", SubTree: "double", Control: "rect" }[kind] || "rect";
  if (type === "Flipper") shape = "rect";
  return { lines, shape };
}

let measureCtx = null;
function textWidth(text, bold) {
  if (!measureCtx) measureCtx = document.createElement("canvas").getContext("2d");
  measureCtx.font = bold ? "bold 14px DejaVu Sans, Arial, sans-serif" : "12px DejaVu Sans, Arial, sans-serif";
  return measureCtx.measureText(text).width;
}

const LINE_H = 16;
export function sizeOf(view, kind) {
  if (view.shape === "circle") return [30, 30];
  const boldFirst = kind === "Control" || kind === "Decorator";
  let w = Math.max(...view.lines.map((l, i) => textWidth(l, boldFirst && i === 0))) + 18;
  let h = view.lines.length * LINE_H + 10;
  if (view.shape === "ellipse") { w *= 1.25; h += 6; }
  return [Math.max(w, 34), h];
}

// Draw one node (box at centre x, top y) into `parent`; returns its <g>.
export function drawNode(parent, node, box, status, extra = {}) {
  const view = node.view || viewOf(node);
  const g = svg("g", { class: "bt-node", ...extra }, parent);
  const { x, y, w, h } = box;
  const title = svg("title", {}, g);
  title.textContent = node.root ? "root" : `${node.type} "${node.name || node.type}"`;
  if (view.shape === "circle") svg("circle", { cx: x, cy: y + h / 2, r: w / 2, class: "shape" }, g);
  else if (view.shape === "ellipse") svg("ellipse", { cx: x, cy: y + h / 2, rx: w / 2, ry: h / 2, class: "shape" }, g);
  else {
    svg("rect", { x: x - w / 2, y, width: w, height: h, rx: view.shape === "rounded" ? 8 : 0, class: "shape" }, g);
    if (view.shape === "double") {
      svg("rect", { x: x - w / 2 + 3, y: y + 3, width: w - 6, height: h - 6, class: "inner", fill: "none",
                    "stroke-dasharray": "3,2" }, g);
    }
  }
  const first = y + h / 2 - (view.lines.length - 1) * LINE_H / 2 + 4;
  const bold = node.kind === "Control" || node.kind === "Decorator";
  view.lines.forEach((line, i) => {
    const t = svg("text", { x, y: first + i * LINE_H, "text-anchor": "middle",
                           class: i === 0 && bold ? "sym" : "label" }, g);
    t.textContent = line;
  });
  if (COLOURS[status]) {
    const r = svg("rect", { x: x + w / 2 - 6, y: y - 4, width: 10, height: 10, fill: COLOURS[status],
                            class: "status-box", stroke: "black", "stroke-width": 0.5 }, g);
    svg("title", {}, r).textContent = STATUS_NAMES[status];
  }
  g.dataset.status = STATUS_NAMES[status || 0].toLowerCase();
  return g;
}

export function drawLink(parent, a, b, status, extra = {}) {
  const colour = COLOURS[status] || "#000000";
  return svg("line", { x1: a.x, y1: a.y + a.h, x2: b.x, y2: b.y, stroke: colour,
                       "stroke-width": COLOURS[status] ? 2 : 1.2, class: "bt-link", ...extra }, parent);
}

export function drawTwinLink(parent, a, b) {
  const dip = Math.max(a.y + a.h, b.y + b.h) + 18;
  return svg("path", {
    d: `M ${a.x} ${a.y + a.h} C ${a.x} ${dip}, ${b.x} ${dip}, ${b.x} ${b.y + b.h}`,
    fill: "none", stroke: TWIN_COLOUR, "stroke-width": 1.5, "stroke-dasharray": "5,3", class: "twin-link",
  }, parent);
}

// Kinds of the custom node IDs a BehaviorTree.CPP file declares in <TreeNodesModel>.
export function kindsFromXml(xml) {
  const kinds = {};
  if (!xml) return kinds;
  const doc = new DOMParser().parseFromString(xml, "application/xml");
  for (const model of doc.querySelectorAll("TreeNodesModel > *")) {
    const id = model.getAttribute("ID");
    if (id) kinds[canonical(id)] = model.tagName;
  }
  return kinds;
}

export function kindOf(type, kinds = {}) {
  return BUILTIN_KINDS[type] || kinds[type] || "Action";
}
