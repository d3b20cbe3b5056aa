"""Checking a ``Document`` against a registry: unknown IDs, arity, ports, literals, subtrees, twins, cycles.

``check`` returns every problem (with file and line) instead of stopping at the first; ``models_for`` is
the registry plus what the file declares in ``<TreeNodesModel>``.
"""

from __future__ import annotations

from ..errors import Problem
from ..node import ACTION, CONDITION, DECORATOR, SUBTREE
from ..ports import OUTPUT, blackboard_key
from ..registry import NodeModel, Registry
from ..scripting import validate_script
from ..scripting.conditions import ATTRIBUTES
from .document import Document, NodeSpec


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
        out.extend(_check_scripts(spec, None))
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
    low, high = model.arity
    n = len(spec.children)
    if model.kind in (ACTION, CONDITION) and n:
        bad(f"{spec.id!r} is a {model.kind} (a leaf): it cannot have children")
    elif model.kind == DECORATOR and n != 1:
        bad(f"decorator {spec.id!r} must have exactly one child, it has {n}")
    elif low == high and n != low:
        bad(f"{spec.id!r} must have exactly {low} children, it has {n}")
    elif n < low:
        bad(f"control node {spec.id!r} needs at least {'one child' if low == 1 else f'{low} children'}, it has {n}")
    elif high is not None and n > high:
        bad(f"{spec.id!r} takes at most {high} children, it has {n}")
    out.extend(_check_scripts(spec, model))
    if spec.id == "ReactiveSequence" and sum(c.id == "AsyncSequence" and not c.subtree for c in spec.children) > 1:
        bad("a ReactiveSequence cannot have more than one async child (AsyncSequence)")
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


#: Ports whose literal is a script, parsed when the tree is built.
SCRIPT_PORTS = {"Script": "code", "ScriptCondition": "code", "Precondition": "if"}


def _check_scripts(spec: NodeSpec, model: NodeModel | None) -> list[Problem]:
    """Scripts that do not parse: the condition attributes, and the code of Script nodes."""
    texts = [(name, spec.other[name]) for name in ATTRIBUTES if name in spec.other]
    port = SCRIPT_PORTS.get(spec.id) if model is not None and model.builtin else None
    if port is not None and port in spec.ports and blackboard_key(spec.ports[port], port) is None:
        texts.append((port, spec.ports[port]))
    out = []
    for name, text in texts:
        reason = validate_script(text)
        if reason is not None:
            out.append(Problem(spec.file, spec.line, f"{spec.id!r}: {name}: bad script {text!r}: {reason}"))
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
