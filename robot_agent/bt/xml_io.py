"""BehaviorTree.CPP v4 XML: load (with file and line in every error) and save.

Loading reads ``<root BTCPP_format="4" main_tree_to_execute=...>`` with several ``<BehaviorTree ID>``,
``<include path>`` (relative to the including file; cycles are errors), ``<TreeNodesModel>``, compact
(``<MoveBase goal="{g}"/>``) and explicit (``<Action ID="MoveBase"/>``) syntax and ``<SubTree ID>`` with
port remapping and ``_autoremap``. The seed's names (Selector, Invert, Success, Failure) load as
BehaviorTree.CPP's. The result is a ``Document`` of plain ``NodeSpec`` trees; ``check`` validates it
against a registry and ``build`` (in ``builder``) turns it into a runnable ``Tree``.

Saving writes compact syntax, BehaviorTree.CPP's names, every tree inline (includes are flattened) and a
``<TreeNodesModel>`` entry for every node BehaviorTree.CPP does not ship, the seed's Flipper included.
Twins are written as the attribute ``_twin="group"``: BehaviorTree.CPP 4 keeps attributes that start with
an underscore and are not its own as non-port attributes, so the file loads there unchanged.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

from .errors import Problem, TreeFileError
from .node import ACTION, CONDITION, CONTROL, DECORATOR, SUBTREE
from .ports import INOUT, INPUT, OUTPUT, Port, blackboard_key, type_from_cpp
from .registry import KINDS, NodeModel, Registry, canonical_id


# xml.sax.saxutils has these, but importing it pulls in urllib.request and http.client: a tenth of a
# second of every robot's start-up. The same rules, here.
def escape(text: str) -> str:
    """``&``, ``<`` and ``>`` as entities (character data)."""
    return text.replace("&", "&amp;").replace(">", "&gt;").replace("<", "&lt;")


def quoteattr(text: str) -> str:
    """An attribute value with its quotes, as ``xml.sax.saxutils.quoteattr`` writes it."""
    text = escape(text).replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;")
    if '"' not in text:
        return f'"{text}"'
    if "'" not in text:
        return f"'{text}'"
    return '"{}"'.format(text.replace('"', "&quot;"))


EXPLICIT_TAGS = frozenset(KINDS)
#: Deepest element nesting a tree file may have: deeper ones are absurd, and would exhaust the recursion of
#: the reader, the checker and the builder.
MAX_DEPTH = 200
_PORT_TAGS = {"input_port": INPUT, "output_port": OUTPUT, "inout_port": INOUT}


# ---- a tiny element tree that remembers lines ------------------------------------------------------------
@dataclass
class Elem:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[Elem] = field(default_factory=list)
    text: str = ""


def parse_xml(text: str, file: str) -> Elem:
    """Parse ``text`` into ``Elem``s with line numbers; malformed XML raises ``TreeFileError``."""
    parser = expat.ParserCreate()
    stack: list[Elem] = []
    top: list[Elem] = []

    def start(tag, attrs):
        if len(stack) >= MAX_DEPTH:
            line = parser.CurrentLineNumber
            raise TreeFileError([Problem(file, line, f"elements nested deeper than {MAX_DEPTH} levels")])
        elem = Elem(tag, dict(attrs), parser.CurrentLineNumber)
        (stack[-1].children if stack else top).append(elem)
        stack.append(elem)

    def end(tag):
        stack.pop()

    def chars(data):
        if stack:
            stack[-1].text += data

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(text.encode("utf-8") if isinstance(text, str) else text, True)
    except expat.ExpatError as exc:
        raise TreeFileError([Problem(file, exc.lineno, f"malformed XML: {expat.ErrorString(exc.code)}")]) from None
    return top[0]


# ---- the document model ----------------------------------------------------------------------------------
@dataclass
class NodeSpec:
    """One node as written in a file; ``id`` is the canonical node ID (or the SubTree's tree ID)."""

    id: str
    name: str | None = None
    ports: dict[str, str] = field(default_factory=dict)
    children: list[NodeSpec] = field(default_factory=list)
    subtree: bool = False
    autoremap: bool = False
    twin: str | None = None
    other: dict[str, str] = field(default_factory=dict)
    explicit: str | None = field(default=None, compare=False)
    file: str = field(default="<string>", compare=False)
    line: int = field(default=0, compare=False)

    def walk(self):
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class TreeDef:
    id: str
    root: NodeSpec | None
    file: str = field(default="<string>", compare=False)
    line: int = field(default=0, compare=False)


@dataclass
class Document:
    trees: dict[str, TreeDef] = field(default_factory=dict)
    main: str | None = None
    models: dict[str, NodeModel] = field(default_factory=dict)
    file: str = "<string>"
    problems: list[Problem] = field(default_factory=list)

    @property
    def main_tree(self) -> str | None:
        """``main_tree_to_execute``, else the only tree, else the first tree of the main file."""
        if self.main:
            return self.main
        own = [t.id for t in self.trees.values() if t.file == self.file] or list(self.trees)
        return own[0] if own else None


# ---- loading ---------------------------------------------------------------------------------------------
def load(path: str | os.PathLike, strict: bool = True) -> Document:
    """Load a file (and its includes). With ``strict`` any problem raises ``TreeFileError``."""
    path = Path(path)
    doc = Document(file=str(path))
    _load_file(doc, path, [], None)
    if strict and doc.problems:
        raise TreeFileError(doc.problems)
    return doc


def loads(text: str, file: str = "<string>", base_dir: str | os.PathLike = ".", strict: bool = True) -> Document:
    """Load XML text; includes resolve against ``base_dir``."""
    doc = Document(file=file)
    try:
        root = parse_xml(text, file)
    except TreeFileError as exc:
        doc.problems.extend(exc.problems)
    else:
        _read_root(doc, root, file, Path(base_dir), [])
    if strict and doc.problems:
        raise TreeFileError(doc.problems)
    return doc


def _load_file(doc: Document, path: Path, stack: list[Path], where: tuple[str, int] | None) -> None:
    real = path.resolve()
    if real in stack:
        chain = " -> ".join(p.name for p in [*stack, real])
        file, line = where or (str(path), 0)
        doc.problems.append(Problem(file, line, f"include cycle: {chain}"))
        return
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        file, line = where or (str(path), 0)
        doc.problems.append(Problem(file, line, f"cannot read {str(path)!r}: {exc.strerror or exc}"))
        return
    except UnicodeDecodeError as exc:
        file, line = where or (str(path), 0)
        doc.problems.append(Problem(file, line, f"{str(path)!r} is not UTF-8 text: {exc.reason} at byte {exc.start}"))
        return
    try:
        root = parse_xml(text, str(path))
    except TreeFileError as exc:
        doc.problems.extend(exc.problems)
        return
    _read_root(doc, root, str(path), path.parent, [*stack, real])


def _read_root(doc: Document, root: Elem, file: str, base: Path, stack: list[Path]) -> None:
    problems = doc.problems
    if root.tag != "root":
        problems.append(Problem(file, root.line, f"the top element must be <root>, not <{root.tag}>"))
        return
    fmt = root.attrs.get("BTCPP_format")
    if fmt is not None and fmt.strip() != "4":
        problems.append(Problem(file, root.line, f"BTCPP_format {fmt!r} is not supported: only version 4"))
    if file == doc.file and "main_tree_to_execute" in root.attrs:
        doc.main = root.attrs["main_tree_to_execute"]
    unnamed = 0
    for elem in root.children:
        if elem.tag == "include":
            _read_include(doc, elem, file, base, stack)
        elif elem.tag == "TreeNodesModel":
            _read_models(doc, elem, file)
        elif elem.tag == "BehaviorTree":
            tree_id = elem.attrs.get("ID")
            if not tree_id:
                tree_id = f"BehaviorTree_{unnamed}"
                unnamed += 1
            if tree_id in doc.trees:
                other = doc.trees[tree_id]
                problems.append(
                    Problem(
                        file, elem.line, f"BehaviorTree {tree_id!r} is defined twice (also {other.file}:{other.line})"
                    )
                )
                continue
            if len(elem.children) != 1:
                problems.append(
                    Problem(
                        file,
                        elem.line,
                        f"<BehaviorTree ID={tree_id!r}> must have exactly 1 child, it has {len(elem.children)}",
                    )
                )
            root_spec = _read_node(doc, elem.children[0], file) if elem.children else None
            doc.trees[tree_id] = TreeDef(tree_id, root_spec, file, elem.line)
        else:
            problems.append(Problem(file, elem.line, f"unexpected element <{elem.tag}> in <root>"))


def _read_include(doc: Document, elem: Elem, file: str, base: Path, stack: list[Path]) -> None:
    if "ros_pkg" in elem.attrs:
        doc.problems.append(Problem(file, elem.line, "<include ros_pkg=...> needs ROS; give a path instead"))
        return
    target = elem.attrs.get("path")
    if not target:
        doc.problems.append(Problem(file, elem.line, "<include> needs a path attribute"))
        return
    path = Path(target)
    if not path.is_absolute():
        path = base / path
    _load_file(doc, path, stack, (file, elem.line))


def _read_models(doc: Document, elem: Elem, file: str) -> None:
    for entry in elem.children:
        if entry.tag not in EXPLICIT_TAGS:
            doc.problems.append(Problem(file, entry.line, f"unexpected <{entry.tag}> in <TreeNodesModel>"))
            continue
        node_id = entry.attrs.get("ID")
        if not node_id:
            doc.problems.append(Problem(file, entry.line, f"<{entry.tag}> in <TreeNodesModel> needs an ID"))
            continue
        ports = []
        for port in entry.children:
            if port.tag not in _PORT_TAGS:
                continue  # MetadataFields and friends: Groot2's business
            name = port.attrs.get("name")
            if not name:
                doc.problems.append(Problem(file, port.line, f"<{port.tag}> of {node_id!r} needs a name"))
                continue
            cpp = port.attrs.get("type")
            ports.append(
                Port(name, _PORT_TAGS[port.tag], type_from_cpp(cpp), port.attrs.get("default"), port.text.strip(), cpp)
            )
        doc.models[canonical_id(node_id)] = NodeModel(canonical_id(node_id), entry.tag, tuple(ports))


def _read_node(doc: Document, elem: Elem, file: str) -> NodeSpec:
    attrs = dict(elem.attrs)
    explicit = None
    if elem.tag in EXPLICIT_TAGS:
        explicit = elem.tag
        node_id = attrs.pop("ID", None)
        if not node_id:
            doc.problems.append(Problem(file, elem.line, f"<{elem.tag}> needs an ID attribute"))
            node_id = "?"
    else:
        node_id = elem.tag
        if "ID" in attrs:
            doc.problems.append(Problem(file, elem.line, f"attribute ID is not allowed in <{elem.tag}>"))
            attrs.pop("ID")
    spec = NodeSpec(canonical_id(node_id), explicit=explicit, file=file, line=elem.line)
    spec.subtree = explicit == SUBTREE
    spec.name = attrs.pop("name", None)
    spec.twin = attrs.pop("_twin", None)
    auto = attrs.pop("_autoremap", None)
    if auto is not None:
        low = auto.strip().lower()
        if low not in ("true", "false", "1", "0"):
            doc.problems.append(Problem(file, elem.line, f"_autoremap must be true or false, not {auto!r}"))
        spec.autoremap = low in ("true", "1")
    for key, value in attrs.items():
        (spec.other if key.startswith("_") else spec.ports)[key] = value
    spec.children = [_read_node(doc, child, file) for child in elem.children]
    return spec


# ---- checking against a registry -------------------------------------------------------------------------
def models_for(doc: Document, registry: Registry | None) -> Registry:
    """The registry's models, plus what the document declares in ``<TreeNodesModel>``."""
    reg = (registry or Registry()).copy()
    for model in doc.models.values():
        if model.kind == SUBTREE:
            continue
        known = reg.get(model.id)
        if known is not None and not known.builtin and not known.ports and model.ports:
            # an implementation registered without ports takes the file's declaration of them
            reg._models[model.id] = NodeModel(
                model.id, known.kind, model.ports, known.factory, False, known.description
            )
        else:
            reg.declare(model)
    return reg


def check(doc: Document, registry: Registry | None = None) -> list[Problem]:
    """Every problem of the document: its own, and unknown IDs, arity, ports, subtrees, twins, cycles."""
    problems = list(doc.problems)
    reg = models_for(doc, registry)
    twins: dict[str, NodeSpec] = {}
    main = doc.main_tree
    if doc.main and doc.main not in doc.trees:
        problems.append(Problem(doc.file, 1, f"main_tree_to_execute {doc.main!r} is not a BehaviorTree of this file"))
    elif main is None and not doc.problems:
        problems.append(Problem(doc.file, 1, "no <BehaviorTree> in the file"))
    for tree in doc.trees.values():
        if tree.root is None:
            continue
        for spec in tree.root.walk():
            problems.extend(_check_node(spec, doc, reg, twins))
    problems.extend(_check_cycles(doc))
    return problems


def _check_node(spec: NodeSpec, doc: Document, reg: Registry, twins: dict[str, NodeSpec]) -> list[Problem]:
    out: list[Problem] = []

    def bad(message: str) -> None:
        out.append(Problem(spec.file, spec.line, message))

    if spec.subtree:
        if spec.id not in doc.trees:
            bad(f"missing subtree {spec.id!r}: no <BehaviorTree ID={spec.id!r}>")
        if spec.children:
            bad(f"<SubTree ID={spec.id!r}> cannot have children")
        model = doc.models.get(spec.id)
        if model is not None and not spec.autoremap:
            for port in model.ports:
                if port.mandatory and port.name not in spec.ports:
                    bad(f"missing mandatory port {port.name!r} of SubTree {spec.id!r}")
        return out
    model = reg.get(spec.id)
    if model is None:
        hint = " (it is a BehaviorTree: use <SubTree ID=...>)" if spec.id in doc.trees else ""
        bad(f"unknown node ID {spec.id!r}{hint}: register it or declare it in <TreeNodesModel>")
        return out
    if spec.explicit and spec.explicit != model.kind:
        bad(f"{spec.id!r} is a {model.kind}, not a {spec.explicit}")
    low, _ = model.arity
    n = len(spec.children)
    if model.kind == DECORATOR and n != 1:
        bad(f"decorator {spec.id!r} must have exactly one child, it has {n}")
    elif model.kind == CONTROL and n < low:
        bad(f"control node {spec.id!r} needs at least one child")
    elif model.kind in (ACTION, CONDITION) and n:
        bad(f"{spec.id!r} is a {model.kind} (a leaf): it cannot have children")
    for name, text in spec.ports.items():
        port = model.port_map.get(name)
        if port is None:
            known = ", ".join(model.port_map) or "none"
            bad(f"{spec.id!r} has no port {name!r} (its ports: {known})")
        elif blackboard_key(text, name) is None and port.direction != OUTPUT:
            try:
                port.convert(text)
            except ValueError as exc:
                bad(str(exc))
    for port in model.ports:
        if port.mandatory and port.name not in spec.ports:
            bad(f"missing mandatory port {port.name!r} of {spec.id!r}")
    if spec.twin is not None:
        if model.kind not in (ACTION, CONDITION):
            bad(f"only leaves can be twins; {spec.id!r} is a {model.kind}")
        first = twins.setdefault(spec.twin, spec)
        if first is not spec and first.id != spec.id:
            bad(f"twin group {spec.twin!r} mixes {first.id!r} ({first.file}:{first.line}) and {spec.id!r}")
        elif first is not spec and first.ports != spec.ports:
            bad(f"twins of group {spec.twin!r} must have the same ports")
    return out


def _check_cycles(doc: Document) -> list[Problem]:
    out: list[Problem] = []
    refs = {
        tid: [s for s in t.root.walk() if s.subtree and s.id in doc.trees] if t.root else []
        for tid, t in doc.trees.items()
    }
    state: dict[str, int] = {}

    def visit(tid: str, path: list[str]) -> None:
        state[tid] = 1
        for spec in refs[tid]:
            if state.get(spec.id) == 1:
                chain = " -> ".join([*path, spec.id])
                out.append(Problem(spec.file, spec.line, f"subtree cycle: {chain}"))
            elif spec.id not in state:
                visit(spec.id, [*path, spec.id])
        state[tid] = 2

    for tid in refs:
        if tid not in state:
            visit(tid, [tid])
    return out


# ---- saving ----------------------------------------------------------------------------------------------
def dumps(doc: Document, registry: Registry | None = None) -> str:
    """The document as BehaviorTree.CPP v4 XML."""
    main = doc.main_tree
    head = f'<root BTCPP_format="4" main_tree_to_execute={quoteattr(main)}>' if main else '<root BTCPP_format="4">'
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', head]
    for tree in doc.trees.values():
        lines.append(f"  <BehaviorTree ID={quoteattr(tree.id)}>")
        if tree.root is not None:
            _write_node(tree.root, 2, lines)
        lines.append("  </BehaviorTree>")
    models = _models_to_write(doc, registry)
    if models:
        lines.append("  <TreeNodesModel>")
        for model in models:
            _write_model(model, lines)
        lines.append("  </TreeNodesModel>")
    lines.append("</root>")
    return "\n".join(lines) + "\n"


def save(doc: Document, path: str | os.PathLike, registry: Registry | None = None) -> None:
    Path(path).write_text(dumps(doc, registry), encoding="utf-8")


def _attrs(spec: NodeSpec) -> str:
    items: list[tuple[str, str]] = []
    if spec.subtree:
        items.append(("ID", spec.id))
    if spec.name is not None:
        items.append(("name", spec.name))
    if spec.subtree and spec.autoremap:
        items.append(("_autoremap", "true"))
    items.extend(spec.ports.items())
    if spec.twin is not None:
        items.append(("_twin", spec.twin))
    items.extend(spec.other.items())
    return "".join(f" {k}={quoteattr(v)}" for k, v in items)


def _write_node(spec: NodeSpec, depth: int, lines: list[str]) -> None:
    pad = "  " * depth
    tag = "SubTree" if spec.subtree else spec.id
    if spec.children:
        lines.append(f"{pad}<{tag}{_attrs(spec)}>")
        for child in spec.children:
            _write_node(child, depth + 1, lines)
        lines.append(f"{pad}</{tag}>")
    else:
        lines.append(f"{pad}<{tag}{_attrs(spec)}/>")


def _models_to_write(doc: Document, registry: Registry | None) -> list[NodeModel]:
    reg = models_for(doc, registry)
    used: dict[str, None] = {}
    for tree in doc.trees.values():
        if tree.root is not None:
            for spec in tree.root.walk():
                if not spec.subtree:
                    used[spec.id] = None
    out = []
    for node_id in used:
        model = reg.get(node_id)
        if model is not None and not model.cpp_builtin:
            out.append(model)
    out.extend(m for m in doc.models.values() if m.kind == SUBTREE)
    return sorted(out, key=lambda m: (m.kind, m.id))


def _write_model(model: NodeModel, lines: list[str]) -> None:
    tag = SUBTREE if model.kind == SUBTREE else model.kind
    if not model.ports:
        lines.append(f"    <{tag} ID={quoteattr(model.id)}/>")
        return
    lines.append(f"    <{tag} ID={quoteattr(model.id)}>")
    for port in model.ports:
        attrs = f" name={quoteattr(port.name)}"
        if port.cpp_type or port.type is not None:
            attrs += f" type={quoteattr(port.type_name)}"
        if port.default is not None:
            attrs += f" default={quoteattr(port.default)}"
        element = f"{port.direction}_port"
        body = escape(port.description)
        lines.append(f"      <{element}{attrs}>{body}</{element}>" if body else f"      <{element}{attrs}/>")
    lines.append(f"    </{tag}>")
