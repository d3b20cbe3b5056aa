"""The studio's JSON document and its mapping to ``xml_io.Document``.

JSON shape (what the browser edits)::

    {"main": "MainTree",
     "trees": [{"id": "MainTree", "root": NODE or null}],
     "models": [{"id": "Move", "kind": "Action",
                 "ports": [{"name": "goal", "direction": "input", "type": "std::string",
                            "default": null, "description": ""}]}]}

    NODE = {"id": "Sequence", "name": null, "ports": {"k": "v"}, "twin": null, "subtree": false,
            "autoremap": false, "other": {}, "children": [NODE, ...]}

``id`` is the canonical node ID (the tree ID for a SubTree). Positions are the editor's business and are
not saved: BehaviorTree.CPP v4 files carry none, and the studio auto-arranges what it opens.
"""

from __future__ import annotations

from typing import Any

from robot_agent.bt.errors import Problem
from robot_agent.bt.ports import Port, type_from_cpp
from robot_agent.bt.registry import BUILTINS, KINDS, NodeModel, canonical_id
from robot_agent.bt.xml_io import Document, NodeSpec, TreeDef

_DIRECTIONS = ("input", "output", "inout")


class DocumentError(ValueError):
    """A JSON document that does not describe a tree file; the text says where."""


def node_to_json(spec: NodeSpec) -> dict[str, Any]:
    return {
        "id": spec.id,
        "name": spec.name,
        "ports": dict(spec.ports),
        "twin": spec.twin,
        "subtree": spec.subtree,
        "autoremap": spec.autoremap,
        "other": dict(spec.other),
        "children": [node_to_json(c) for c in spec.children],
    }


def port_to_json(port: Port) -> dict[str, Any]:
    return {
        "name": port.name,
        "direction": port.direction,
        "type": port.type_name if (port.cpp_type or port.type is not None) else None,
        "default": port.default,
        "description": port.description,
    }


def model_to_json(model: NodeModel) -> dict[str, Any]:
    return {"id": model.id, "kind": model.kind, "ports": [port_to_json(p) for p in model.ports]}


def document_to_json(doc: Document) -> dict[str, Any]:
    return {
        "main": doc.main_tree,
        "trees": [{"id": t.id, "root": node_to_json(t.root) if t.root else None} for t in doc.trees.values()],
        "models": [model_to_json(m) for m in doc.models.values()],
    }


def builtins_json() -> list[dict[str, Any]]:
    """The node IDs every file may use, with kind and ports: the studio's palette."""
    return [{**model_to_json(m), "cpp_builtin": m.cpp_builtin} for m in BUILTINS.values()]


def _text(value: Any, where: str, allow_none: bool = True) -> str | None:
    if value is None and allow_none:
        return None
    if not isinstance(value, str):
        raise DocumentError(f"{where}: expected a string, got {type(value).__name__}")
    return value


def _str_map(value: Any, where: str) -> dict[str, str]:
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in value.items()):
        raise DocumentError(f"{where}: expected an object of strings")
    return dict(value)


def node_from_json(data: Any, where: str, file: str, depth: int = 0) -> NodeSpec:
    if depth > 200:
        raise DocumentError(f"{where}: the tree is more than 200 levels deep")
    if not isinstance(data, dict):
        raise DocumentError(f"{where}: a node must be an object")
    node_id = _text(data.get("id"), f"{where}.id", allow_none=False)
    if not node_id or not node_id.replace("_", "a").replace("-", "a").replace(".", "a").isalnum():
        raise DocumentError(f"{where}.id: {node_id!r} is not a node ID (letters, digits, '_', '-', '.')")
    children = data.get("children") or []
    if not isinstance(children, list):
        raise DocumentError(f"{where}.children: expected a list")
    spec = NodeSpec(
        canonical_id(node_id),
        name=_text(data.get("name"), f"{where}.name") or None,
        ports=_str_map(data.get("ports"), f"{where}.ports"),
        subtree=bool(data.get("subtree", False)),
        autoremap=bool(data.get("autoremap", False)),
        twin=_text(data.get("twin"), f"{where}.twin") or None,
        other=_str_map(data.get("other"), f"{where}.other"),
        file=file,
    )
    spec.children = [node_from_json(c, f"{where}.children[{i}]", file, depth + 1) for i, c in enumerate(children)]
    return spec


def model_from_json(data: Any, where: str) -> NodeModel:
    if not isinstance(data, dict):
        raise DocumentError(f"{where}: a model must be an object")
    model_id = _text(data.get("id"), f"{where}.id", allow_none=False)
    kind = data.get("kind")
    if kind not in KINDS:
        raise DocumentError(f"{where}.kind: {kind!r} is not one of {', '.join(KINDS)}")
    ports = []
    for i, p in enumerate(data.get("ports") or []):
        pw = f"{where}.ports[{i}]"
        if not isinstance(p, dict) or not isinstance(p.get("name"), str) or not p["name"]:
            raise DocumentError(f"{pw}: a port needs a name")
        direction = p.get("direction", "input")
        if direction not in _DIRECTIONS:
            raise DocumentError(f"{pw}.direction: {direction!r} is not input, output or inout")
        cpp = _text(p.get("type"), f"{pw}.type")
        ports.append(
            Port(
                p["name"],
                direction,
                type_from_cpp(cpp),
                _text(p.get("default"), f"{pw}.default"),
                _text(p.get("description"), f"{pw}.description") or "",
                cpp,
            )
        )
    return NodeModel(canonical_id(model_id), kind, tuple(ports))


def document_from_json(data: Any, file: str = "studio.xml") -> Document:
    """The editor's document as an ``xml_io.Document`` (raises ``DocumentError`` naming the bad field)."""
    if not isinstance(data, dict):
        raise DocumentError("the document must be an object with trees")
    trees = data.get("trees")
    if not isinstance(trees, list) or not trees:
        raise DocumentError("trees: the document needs at least one tree")
    doc = Document(file=file)
    doc.main = _text(data.get("main"), "main") or None
    for i, tree in enumerate(trees):
        where = f"trees[{i}]"
        if not isinstance(tree, dict):
            raise DocumentError(f"{where}: a tree must be an object")
        tree_id = _text(tree.get("id"), f"{where}.id", allow_none=False)
        if not tree_id:
            raise DocumentError(f"{where}.id: a tree needs an ID")
        if tree_id in doc.trees:
            raise DocumentError(f"{where}.id: tree {tree_id!r} appears twice")
        root = tree.get("root")
        doc.trees[tree_id] = TreeDef(tree_id, node_from_json(root, f"{where}.root", file) if root else None, file)
    for i, m in enumerate(data.get("models") or []):
        model = model_from_json(m, f"models[{i}]")
        doc.models[model.id] = model
    return doc


def problems_json(problems: list[Problem]) -> list[dict[str, Any]]:
    return [{"file": p.file, "line": p.line, "message": p.message, "text": str(p)} for p in problems]
