"""Saving a ``Document`` as BehaviorTree.CPP v4 XML: compact syntax, every tree inline, models of non-built-ins.

``escape`` and ``quoteattr`` are here rather than imported from ``xml.sax.saxutils``, which pulls in
``urllib.request`` and ``http.client``: a tenth of a second of every robot's start-up.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..node import SUBTREE
from ..registry import NodeModel, Registry
from .document import Document, NodeSpec
from .validate import models_for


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
