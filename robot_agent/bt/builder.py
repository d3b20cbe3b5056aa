"""From a checked ``Document`` to a runnable ``Tree``: nodes from the registry, ports bound, subtree
scopes created, twins linked into groups.

``leaf_factory(model, spec)`` replaces the registry for Action and Condition leaves: the simulator uses it
for scripted leaves, the renderer for stand-ins, so a file whose leaves have no implementation here can
still be drawn and debugged.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from .blackboard import Blackboard
from .decorators import SubTree
from .errors import TreeFileError
from .leaves import Action, Condition, TwinGroup, TwinLeaf
from .node import ACTION, CONDITION, Node
from .ports import blackboard_key
from .registry import NodeModel, Registry
from .scripting.conditions import NodeScripts
from .status import SUCCESS
from .tree import Tree
from .xml_io import Document, NodeSpec, check, load, loads, models_for

LeafFactory = Callable[[NodeModel, NodeSpec], Node]


def build(
    doc: Document,
    registry: Registry | None = None,
    *,
    tree_id: str | None = None,
    clock: Callable[[], float] | None = None,
    interval: float = 0.1,
    blackboard: Blackboard | None = None,
    leaf_factory: LeafFactory | None = None,
    max_wakeups: int = 1000,
    wake_up: bool = True,
) -> Tree:
    """A ``Tree`` for ``tree_id`` (default: the main tree); raises ``TreeFileError`` listing every problem.

    Long because its node, leaf and SubTree makers are closures over one build's registry, scopes and twin
    groups (each maker is short).
    """
    problems = check(doc, registry)
    main = tree_id or doc.main_tree
    if main not in doc.trees and (tree_id is not None or not problems):  # else ``check`` already said why
        from .errors import Problem

        problems.append(Problem(doc.file, 1, f"no BehaviorTree {main!r} to build"))
    if problems:
        raise TreeFileError(problems)
    reg = models_for(doc, registry)
    root_bb = blackboard if blackboard is not None else Blackboard()
    groups: dict[str, TwinGroup] = {}
    missing: list = []

    def make(spec: NodeSpec, bb: Blackboard) -> Node:
        if spec.subtree:
            return make_subtree(spec, bb)
        model = reg.get(spec.id)
        if spec.twin is not None and spec.twin in groups:
            node: Node = TwinLeaf(groups[spec.twin], spec.name or spec.id)
        else:
            node = make_leaf_or_inner(model, spec)
            node.blackboard = bb
            for port in model.ports:
                text = spec.ports.get(port.name, port.default)
                if text is not None:
                    node.set_port(port.name, text, port)
            if spec.twin is not None:
                group = groups[spec.twin] = TwinGroup(spec.twin, node)
                node = TwinLeaf(group, spec.name or spec.id)
        node.blackboard = bb
        node.source = (spec.file, spec.line)
        _attach_scripts(node, spec)
        for child in spec.children:
            node.add(make(child, bb))
        return node

    def make_leaf_or_inner(model: NodeModel, spec: NodeSpec) -> Node:
        if model.kind in (ACTION, CONDITION) and leaf_factory is not None and not model.builtin:
            node = leaf_factory(model, spec)
            node.type_id = model.id
            node.name = spec.name or spec.id
            node._port_decl = dict(model.port_map)
            return node
        if model.factory is None:
            missing.append(spec)
            return _Unimplemented(model, spec)
        return model.create(spec.name)

    def make_subtree(spec: NodeSpec, bb: Blackboard) -> Node:
        sub_bb = Blackboard(bb, autoremap=spec.autoremap)
        ports = dict(spec.ports)
        sub_model = doc.models.get(spec.id)
        if sub_model is not None and not spec.autoremap:
            for port in sub_model.ports:
                if port.name not in ports and port.default is not None:
                    ports[port.name] = port.default
        for port, text in ports.items():
            key = blackboard_key(text, port)
            if key is not None:
                sub_bb.remap[port] = key
            else:
                sub_bb.set(port, subtree_literal(text))  # a literal lives in the subtree's own scope
        node = SubTree(spec.name, spec.id)
        node.type_id = "SubTree"
        node.remapping = dict(spec.ports)
        node.autoremap = spec.autoremap
        node.blackboard = bb
        node.scope = sub_bb
        node.source = (spec.file, spec.line)
        _attach_scripts(node, spec)
        node.add(make(doc.trees[spec.id].root, sub_bb))
        return node

    root = make(doc.trees[main].root, root_bb)
    if missing:
        from .errors import Problem

        raise TreeFileError(
            [
                Problem(s.file, s.line, f"no implementation registered for {reg.get(s.id).kind} {s.id!r}")
                for s in missing
            ]
        )
    return Tree(
        root,
        clock=clock,
        interval=interval,
        blackboard=root_bb,
        name=main,
        enums=reg.enums,
        max_wakeups=max_wakeups,
        wake_up=wake_up,
    )


def _attach_scripts(node: Node, spec: NodeSpec) -> None:
    """The node's ``_skipIf`` ... ``_post`` scripts (``check`` has already refused bad ones)."""
    scripts = NodeScripts.from_attributes(spec.other)
    if scripts is not None:
        target = node.group.impl if isinstance(node, TwinLeaf) else node
        target.scripts = scripts


def subtree_literal(text: str):
    """A literal SubTree port as BehaviorTree.CPP stores it: an int, else a double, else the text."""
    stripped = text.strip()
    if stripped and "." not in stripped and "e" not in stripped.lower():
        try:
            return int(stripped, 10)
        except ValueError:
            pass
    if stripped:
        try:
            value = float(stripped)
        except ValueError:
            return text
        if stripped.lower() not in ("nan", "inf", "-inf", "infinity", "-infinity", "+inf"):
            return value
    return text


class _Unimplemented(Action):
    def __init__(self, model: NodeModel, spec: NodeSpec) -> None:
        super().__init__(spec.name or spec.id)


def load_tree(source: str | os.PathLike, registry: Registry | None = None, **options) -> Tree:
    """Load a BehaviorTree.CPP v4 file (a path, or XML text starting with ``<``) and build its main tree."""
    if isinstance(source, str) and source.lstrip().startswith("<"):
        doc = loads(source, strict=False)
    else:
        doc = load(Path(source), strict=False)
    return build(doc, registry, **options)


class StubAction(Action):
    """A stand-in leaf that always succeeds: for drawing a tree whose leaves live elsewhere."""

    def tick(self) -> int:
        return SUCCESS


class StubCondition(Condition):
    def check(self) -> bool:
        return True


def stub_leaves(model: NodeModel, spec: NodeSpec) -> Node:
    """A ``leaf_factory`` giving stand-ins for every Action and Condition."""
    return StubCondition() if model.kind == CONDITION else StubAction()
