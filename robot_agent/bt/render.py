"""Draw a tree as SVG, TikZ (``.tex``), Graphviz (``.dot``) or text, with the seed's symbols and colours.

Symbols: ``∅`` root, ``?`` Fallback (the seed's Selector), ``→`` Sequence, ``⇒`` Parallel, ``!`` Inverter,
``⇔`` Flipper; an ``R`` marks the reactive variants and ``*`` memory. Conditions are ellipses, Actions
rectangles. Given a status snapshot (node id -> status), a node the tick reached gets a small box in its
status colour (blue success, green running, red failure) and so does the link to it; links to nodes the
tick did not reach stay black. Twins are joined by a dashed blue link, as in the seed's Figure 14.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise
from typing import TypeVar
from xml.sax.saxutils import escape, quoteattr

from .layout import Box, extent, tidy_layout
from .node import ACTION, CONDITION, CONTROL, DECORATOR, SUBTREE, Node
from .status import FAILURE, NAMES, RUNNING, SKIPPED, SUCCESS
from .tree import Tree

COLOURS = {SUCCESS: "#1f4fd8", RUNNING: "#1a9a3a", FAILURE: "#d62828", SKIPPED: "#8c8c8c"}
TWIN_COLOUR = "#3b82f6"
T = TypeVar("T")
#: (text symbol, TikZ symbol) by node ID.
SYMBOLS = {
    "Sequence": ("→", r"$\rightarrow$"),
    "ReactiveSequence": ("R→", r"R$\rightarrow$"),
    "SequenceWithMemory": ("→*", r"$\rightarrow^{*}$"),
    "Fallback": ("?", "?"),
    "ReactiveFallback": ("R?", "R?"),
    "Parallel": ("⇒", r"$\Rightarrow$"),
    "Inverter": ("!", "!"),
    "ForceSuccess": ("Success", "Success"),
    "ForceFailure": ("Failure", "Failure"),
    "Repeat": ("↻", r"$\circlearrowright$"),
    "RetryUntilSuccessful": ("↻?", r"$\circlearrowright$?"),
    "Timeout": ("⏱", "Timeout"),
    "Flipper": ("⇔", r"$\Leftrightarrow$"),
    "SubTree": ("⊂", r"$\subset$"),
    "AsyncSequence": ("A→", r"A$\rightarrow$"),
    "AsyncFallback": ("A?", "A?"),
    "ParallelAll": ("⇒all", r"$\Rightarrow$all"),
    "IfThenElse": ("if", "if"),
    "WhileDoElse": ("while", "while"),
    "TryCatch": ("try", "try"),
    **{f"Switch{n}": ("switch", "switch") for n in range(2, 7)},
    "KeepRunningUntilFailure": ("↻!", r"$\circlearrowright$!"),
    "Delay": ("⏳", "Delay"),
    "RunOnce": ("1×", r"1$\times$"),
    "Precondition": ("pre", "pre"),
    **{f"Loop{t}": ("loop", "loop") for t in ("Int", "Bool", "Double", "String")},
    "SkipUnlessUpdated": ("Δ?", r"$\Delta$?"),
    "WaitValueUpdate": ("Δ…", r"$\Delta$\ldots"),
}
#: The port a control or decorator shows next to its symbol, and the unit written after it.
PARAMS = {
    "Repeat": ("num_cycles", ""),
    "RetryUntilSuccessful": ("num_attempts", ""),
    "Timeout": ("msec", " ms"),
    "Delay": ("delay_msec", " ms"),
    "Precondition": ("if", ""),
    **{f"Switch{n}": ("variable", "") for n in range(2, 7)},
    **{f"Loop{t}": ("queue", "") for t in ("Int", "Bool", "Double", "String")},
    "SkipUnlessUpdated": ("entry", ""),
    "WaitValueUpdate": ("entry", ""),
}
ROOT_SYMBOL = ("∅", r"$\emptyset$")
CHAR_W, LINE_H = 7.4, 16.0


@dataclass(eq=False)
class View:
    """One drawn node: the tree node (``None`` for the root ∅), its lines and shape."""

    node: Node | None
    lines: list[str]
    tex_lines: list[str]
    shape: str
    children: list[View] = field(default_factory=list)
    status: int | None = None

    @property
    def size(self) -> tuple[float, float]:
        if self.shape == "circle":
            return 30.0, 30.0
        w = max(len(line) for line in self.lines) * CHAR_W + 18
        h = len(self.lines) * LINE_H + 10
        if self.shape == "ellipse":
            w *= 1.25
            h += 6
        return max(w, 34.0), h


def _param(node: Node) -> str:
    if node.type_id not in PARAMS:
        return ""
    port, unit = PARAMS[node.type_id]
    text = node.raw_port(port)
    return f" {text}{unit}" if text is not None else ""


def build_view(tree: Tree, statuses: dict[int, int] | None = None) -> View:
    """The drawing's tree: ∅ on top of the tree's root."""
    statuses = statuses or {}

    def view_of(node: Node) -> View:
        sym, tex = SYMBOLS.get(node.type_id, ("", ""))
        named = node.name not in (node.type_id, getattr(node, "tree_id", None))
        if node.kind in (ACTION, CONDITION) and node.type_id != "Flipper":
            lines, tex_lines = [node.name], [tex_escape(node.name)]
        elif node.kind == SUBTREE:
            lines = [f"{sym} {node.tree_id}"] + ([node.name] if named else [])
            tex_lines = [f"{tex} {tex_escape(node.tree_id)}"] + ([tex_escape(node.name)] if named else [])
        else:
            param = _param(node)
            lines = [sym + param] + ([node.name] if named else [])
            tex_lines = [tex + tex_escape(param)] + ([tex_escape(node.name)] if named else [])
        shape = {CONDITION: "ellipse", DECORATOR: "rounded", SUBTREE: "double", CONTROL: "rect"}.get(node.kind, "rect")
        if node.type_id == "Flipper":
            shape = "rect"
        view = View(node, lines, tex_lines, shape, status=statuses.get(node.id))
        view.children = [view_of(c) for c in node.children]
        return view

    top = view_of(tree.root)
    return View(None, [ROOT_SYMBOL[0]], [ROOT_SYMBOL[1]], "circle", [top], status=None)


def layout_view(view: View) -> dict[View, Box]:
    return tidy_layout(view, lambda v: v.size, lambda v: v.children)


def _walk(view: View):
    yield view
    for child in view.children:
        yield from _walk(child)


def _twin_pairs(view: View, drawn: dict[View, T]) -> list[tuple[T, T]]:
    """The twins to join, as what ``drawn`` has for each view (its box, its Graphviz name)."""
    groups: dict[int, list[View]] = {}
    for v in _walk(view):
        group = getattr(v.node, "group", None)
        if group is not None:
            groups.setdefault(id(group), []).append(v)
    return [(drawn[a], drawn[b]) for members in groups.values() for a, b in pairwise(members)]


# ---- SVG -------------------------------------------------------------------------------------------------
def to_svg(tree: Tree, statuses: dict[int, int] | None = None) -> str:
    view = build_view(tree, statuses)
    boxes = layout_view(view)
    width, height = extent(boxes)
    height += 24  # room for twin links under the lowest row
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="DejaVu Sans, Arial, sans-serif" font-size="12">',
        f"<title>{escape(tree.name)}</title>",
        '<rect x="0" y="0" width="100%" height="100%" fill="white"/>',
    ]
    for v in _walk(view):
        a = boxes[v]
        for c in v.children:
            b = boxes[c]
            colour = COLOURS.get(c.status, "#000000")
            out.append(
                f'<line x1="{a.x:.1f}" y1="{a.bottom:.1f}" x2="{b.x:.1f}" y2="{b.y:.1f}" stroke="{colour}" '
                f'stroke-width="{2 if c.status else 1.2}"/>'
            )
    for a, b in _twin_pairs(view, boxes):
        dip = max(a.bottom, b.bottom) + 18
        out.append(
            f'<path d="M {a.x:.1f} {a.bottom:.1f} C {a.x:.1f} {dip:.1f}, {b.x:.1f} {dip:.1f}, '
            f'{b.x:.1f} {b.bottom:.1f}" '
            f'fill="none" stroke="{TWIN_COLOUR}" stroke-width="1.5" stroke-dasharray="5,3"><title>twins</title></path>'
        )
    for v in _walk(view):
        out.extend(_svg_node(v, boxes[v]))
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _svg_node(v: View, b: Box) -> list[str]:
    out = []
    tip = escape(f"{v.node.type_id} {v.node.name!r} id={v.node.id}" if v.node else "root")
    out.append(f"<g><title>{tip}</title>")
    if v.shape == "circle":
        out.append(f'<circle cx="{b.x:.1f}" cy="{b.y + b.h / 2:.1f}" r="{b.w / 2:.1f}" fill="white" stroke="black"/>')
    elif v.shape == "ellipse":
        out.append(
            f'<ellipse cx="{b.x:.1f}" cy="{b.y + b.h / 2:.1f}" rx="{b.w / 2:.1f}" ry="{b.h / 2:.1f}" '
            'fill="white" stroke="black"/>'
        )
    else:
        rx = 8 if v.shape == "rounded" else 0
        out.append(
            f'<rect x="{b.left:.1f}" y="{b.y:.1f}" width="{b.w:.1f}" height="{b.h:.1f}" rx="{rx}" '
            'fill="white" stroke="black"/>'
        )
        if v.shape == "double":
            out.append(
                f'<rect x="{b.left + 3:.1f}" y="{b.y + 3:.1f}" width="{b.w - 6:.1f}" height="{b.h - 6:.1f}" '
                'fill="none" stroke="black" stroke-dasharray="3,2"/>'
            )
    first = b.y + b.h / 2 - (len(v.lines) - 1) * LINE_H / 2 + 4
    for i, line in enumerate(v.lines):
        weight = (
            ' font-weight="bold" font-size="14"'
            if i == 0 and v.node is not None and v.node.kind in (CONTROL, DECORATOR)
            else ""
        )
        out.append(
            f'<text x="{b.x:.1f}" y="{first + i * LINE_H:.1f}" text-anchor="middle"{weight}>{escape(line)}</text>'
        )
    if v.status in COLOURS:
        out.append(
            f'<rect x="{b.right - 6:.1f}" y="{b.y - 4:.1f}" width="10" height="10" fill="{COLOURS[v.status]}" '
            f'stroke="black" stroke-width="0.5"><title>{NAMES[v.status]}</title></rect>'
        )
    out.append("</g>")
    return out


# ---- TikZ ------------------------------------------------------------------------------------------------
_TEX_ESCAPES = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "<": r"\textless{}",
    ">": r"\textgreater{}",
}


def tex_escape(text: str) -> str:
    return "".join(_TEX_ESCAPES.get(ch, ch) for ch in text)


def to_tex(tree: Tree, statuses: dict[int, int] | None = None) -> str:
    """A standalone LaTeX document drawing the tree with TikZ (compile with pdflatex)."""
    view = build_view(tree, statuses)
    boxes = layout_view(view)
    scale = 1 / 40  # px -> cm
    names = {v: f"n{i}" for i, v in enumerate(_walk(view))}
    out = [
        r"\documentclass[tikz,border=4pt]{standalone}",
        r"\usepackage[utf8]{inputenc}",
        r"\usepackage{amssymb}",
        r"\usetikzlibrary{shapes.geometric}",
        r"\definecolor{btsuccess}{HTML}{1F4FD8}",
        r"\definecolor{btrunning}{HTML}{1A9A3A}",
        r"\definecolor{btfailure}{HTML}{D62828}",
        r"\definecolor{bttwin}{HTML}{3B82F6}",
        r"\begin{document}",
        r"\begin{tikzpicture}[font=\small]",
    ]
    tex_colour = {SUCCESS: "btsuccess", RUNNING: "btrunning", FAILURE: "btfailure"}
    for v in _walk(view):
        b = boxes[v]
        x, y = b.x * scale, -(b.y + b.h / 2) * scale
        w, h = b.w * scale, b.h * scale
        shape = {"circle": "circle", "ellipse": "ellipse", "rounded": "rectangle, rounded corners=3pt"}.get(
            v.shape, "rectangle"
        )
        extra = ", double" if v.shape == "double" else ""
        label = r" \\ ".join(v.tex_lines)
        out.append(
            f"\\node[draw, {shape}{extra}, align=center, inner sep=1pt, minimum width={w:.2f}cm, "
            f"minimum height={h:.2f}cm] ({names[v]}) at ({x:.2f},{y:.2f}) {{{label}}};"
        )
        if v.status in tex_colour:
            x1, y1 = (b.right - 6) * scale, -(b.y - 4) * scale
            out.append(
                f"\\fill[{tex_colour[v.status]}] ({x1:.2f},{y1:.2f}) rectangle ({x1 + 0.25:.2f},{y1 - 0.25:.2f});"
            )
    for v in _walk(view):
        for c in v.children:
            colour = tex_colour.get(c.status, "black")
            out.append(f"\\draw[{colour}] ({names[v]}.south) -- ({names[c]}.north);")
    for a, b in _twin_pairs(view, boxes):
        dip = -(max(a.bottom, b.bottom) + 18) * scale
        out.append(
            f"\\draw[bttwin, dashed] ({a.x * scale:.2f},{-a.bottom * scale:.2f}) .. controls "
            f"({a.x * scale:.2f},{dip:.2f}) and ({b.x * scale:.2f},{dip:.2f}) .. "
            f"({b.x * scale:.2f},{-b.bottom * scale:.2f});"
        )
    out += [r"\end{tikzpicture}", r"\end{document}"]
    return "\n".join(out) + "\n"


# ---- Graphviz --------------------------------------------------------------------------------------------
def to_dot(tree: Tree, statuses: dict[int, int] | None = None) -> str:
    """Graphviz with the tidy layout as fixed positions (``neato -n2 -Tsvg``) or free (``dot -Tsvg``)."""
    view = build_view(tree, statuses)
    boxes = layout_view(view)
    _, height = extent(boxes)
    names = {v: f"n{i}" for i, v in enumerate(_walk(view))}
    shapes = {"circle": "circle", "ellipse": "ellipse", "rounded": "box", "double": "box", "rect": "box"}
    out = [
        f"digraph {quoteattr(tree.name)} {{",
        '  node [fontname="Helvetica", fontsize=11];',
        "  edge [arrowhead=none];",
    ]
    for v in _walk(view):
        b = boxes[v]
        attrs = {
            "label": "\\n".join(v.lines),
            "shape": shapes[v.shape],
            "pos": f"{b.x:.0f},{height - b.y - b.h / 2:.0f}!",
        }
        if v.shape == "rounded":
            attrs["style"] = "rounded"
        if v.shape == "double":
            attrs["peripheries"] = "2"
        if v.status in COLOURS:
            attrs["color"] = COLOURS[v.status]
            attrs["penwidth"] = "2"
        out.append(f"  {names[v]} [{', '.join(f'{k}={_dot_quote(val)}' for k, val in attrs.items())}];")
    for v in _walk(view):
        for c in v.children:
            colour = COLOURS.get(c.status, "#000000")
            out.append(f'  {names[v]} -> {names[c]} [color="{colour}"];')
    for a, b in _twin_pairs(view, names):
        out.append(f'  {a} -> {b} [style=dashed, color="{TWIN_COLOUR}", constraint=false];')
    out.append("}")
    return "\n".join(out) + "\n"


def _dot_quote(value: str) -> str:
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\\\\n", "\\n") + '"'


# ---- text ------------------------------------------------------------------------------------------------
def _text_label(v: View) -> str:
    node = v.node
    if node is None:
        return ROOT_SYMBOL[0]
    twin = " ⚭" if getattr(node, "group", None) is not None else ""
    if node.kind in (ACTION, CONDITION) and node.type_id != "Flipper":
        shape = f"({node.name})" if node.kind == CONDITION else f"[{node.name}]"
        return shape + twin
    return " ".join(v.lines) + twin


def to_txt(tree: Tree, statuses: dict[int, int] | None = None) -> str:
    """A terminal tree; reached nodes end in their status."""
    view = build_view(tree, statuses)
    out: list[str] = []

    def line(v: View, prefix: str, last: bool, top: bool) -> None:
        tag = f"  [{NAMES[v.status]}]" if v.status in COLOURS else ""
        branch = "" if top else ("└── " if last else "├── ")
        out.append(prefix + branch + _text_label(v) + tag)
        inner = prefix + ("" if top else ("    " if last else "│   "))
        for i, c in enumerate(v.children):
            line(c, inner, i == len(v.children) - 1, False)

    line(view, "", True, True)
    return "\n".join(out) + "\n"


def to_rich(tree: Tree, statuses: dict[int, int] | None = None, title: str = ""):
    """A ``rich.tree.Tree`` in the seed's colours (for ``btfleet bt simulate``)."""
    from rich.text import Text
    from rich.tree import Tree as RichTree

    styles = {SUCCESS: "bold blue", RUNNING: "bold green", FAILURE: "bold red"}
    view = build_view(tree, statuses)

    def text(v: View) -> Text:
        t = Text(_text_label(v), style=styles.get(v.status, "dim" if v.node is not None else "bold"))
        if v.status in styles:
            t.append(f" {NAMES[v.status]}", style=styles[v.status])
        return t

    top = RichTree(Text(title or ROOT_SYMBOL[0], style="bold"))

    def add(parent, v: View) -> None:
        branch = parent.add(text(v), guide_style=styles.get(v.status, "white"))
        for c in v.children:
            add(branch, c)

    for c in view.children:
        add(top, c)
    return top


RENDERERS = {"svg": to_svg, "tex": to_tex, "dot": to_dot, "txt": to_txt}


def render(tree: Tree, fmt: str, statuses: dict[int, int] | None = None) -> str:
    try:
        renderer = RENDERERS[fmt.lower().lstrip(".")]
    except KeyError:
        raise ValueError(f"unknown format {fmt!r}: use one of {', '.join(RENDERERS)}") from None
    return renderer(tree, statuses)
