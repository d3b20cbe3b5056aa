"""The robot has no hub: each skill sees only its narrow interface, never the agent nor another skill.

Read from the skills' source: no ``agent`` anywhere (parameter, field or attribute), no private attribute
of another object (``ag._cannot_continue``), no import of the agent's modules or of another skill, and no
write into the context they read (``ctx.carrying = ...``, ``ctx.gave_up.clear()``): what changes the
robot is returned as a decision. And the split of the agent keeps its modules and functions small.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import robot_agent

PACKAGE = Path(robot_agent.__file__).parent
SKILLS = ("bidder", "executor", "transfer", "recharge", "help")
#: What a skill may not import: the agent's side, and the other skills.
AGENT_SIDE = {"agent", "commitment", "dispatch", "publishing", "checks", "leaves", "skills", "entry"}
MUTATORS = {"clear", "pop", "add", "discard", "update", "append", "extend", "remove", "setdefault", "insert"}
SPLIT = ("agent", "dispatch", "commitment", "publishing", "checks", "context", "decisions", "skills", "leaves")


def _tree(module: str) -> ast.Module:
    return ast.parse((PACKAGE / f"{module}.py").read_text(), filename=f"{module}.py")


def _ctx_aliases(func: ast.AST) -> set[str]:
    """Names bound to ``self.ctx`` in a function (``ag = self.ctx``, ``ag, cid = self.ctx, self.cid``)."""
    out = {"ctx"}
    for node in ast.walk(func):
        if not isinstance(node, ast.Assign):
            continue
        for target in node.targets:
            pairs = (
                zip(target.elts, node.value.elts, strict=False)
                if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple)
                else [(target, node.value)]
            )
            for t, v in pairs:
                if isinstance(t, ast.Name) and _is_self_ctx(v):
                    out.add(t.id)
    return out


def _is_self_ctx(node: ast.AST) -> bool:
    return isinstance(node, ast.Attribute) and node.attr == "ctx" and isinstance(node.value, ast.Name)


def _is_ctx(node: ast.AST, aliases: set[str]) -> bool:
    return _is_self_ctx(node) or (isinstance(node, ast.Name) and node.id in aliases)


def problems(tree: ast.Module) -> list[str]:
    """Every way ``tree`` (a skill's module) reaches past its narrow interface."""
    found = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if isinstance(node, ast.arg) and node.arg in ("agent", "ag"):
            found.append(f"{line}: parameter {node.arg!r}")
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.target.id == "agent":
            found.append(f"{line}: field 'agent'")
        if isinstance(node, ast.Attribute):
            if node.attr == "agent":
                found.append(f"{line}: attribute 'agent'")
            private = node.attr.startswith("_") and not node.attr.startswith("__")
            if private and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                found.append(f"{line}: private attribute {node.attr!r} of another object")
        if isinstance(node, ast.ImportFrom) and node.level >= 1:
            name = (node.module or "").split(".")[0]
            names = [name] if name else [a.name for a in node.names]
            for n in names:
                if n in AGENT_SIDE or n in SKILLS:
                    found.append(f"{line}: imports .{n}")
    for func in ast.walk(tree):
        if not isinstance(func, ast.FunctionDef):
            continue
        aliases = _ctx_aliases(func)
        for node in ast.walk(func):
            targets = node.targets if isinstance(node, ast.Assign) else []
            if isinstance(node, ast.AugAssign | ast.AnnAssign):
                targets = [node.target]
            for t in targets:
                for el in t.elts if isinstance(t, ast.Tuple) else [t]:
                    base = el.value if isinstance(el, ast.Attribute | ast.Subscript) else None
                    if base is not None and _is_ctx(base, aliases):
                        found.append(f"{el.lineno}: writes the context")
                    if isinstance(base, ast.Attribute) and _is_ctx(base.value, aliases):
                        found.append(f"{el.lineno}: writes into the context's {base.attr}")
            call = node.func if isinstance(node, ast.Call) else None
            if isinstance(call, ast.Attribute) and call.attr in MUTATORS:
                owner = call.value
                if isinstance(owner, ast.Attribute) and _is_ctx(owner.value, aliases):
                    found.append(f"{node.lineno}: {owner.attr}.{call.attr}() changes the context")
    return found


@pytest.mark.parametrize("module", SKILLS)
def test_a_skill_sees_only_its_narrow_interface(module: str):
    assert problems(_tree(module)) == []


def test_the_check_catches_a_hub():
    """The old shape of a skill (an ``agent`` field reaching into private state and a sibling) is caught."""
    hub = ast.parse(
        "from .executor import Assignment\n"
        "class Bidder:\n"
        "    agent: object\n"
        "    def flush(self):\n"
        "        ag = self.agent\n"
        "        return ag._cannot_continue, ag.transfer.round\n"
        "class Recharger:\n"
        "    def _docked(self):\n"
        "        ag = self.ctx\n"
        "        ag.carrying = None\n"
        "        self.ctx.gave_up.clear()\n"
        "        self.ctx.gave_up['t'] = 1.0\n"
    )
    found = problems(hub)
    assert found == [
        "1: imports .executor",
        "3: field 'agent'",
        "5: attribute 'agent'",
        "6: private attribute '_cannot_continue' of another object",
        "10: writes the context",
        "12: writes into the context's gave_up",
        "11: gave_up.clear() changes the context",
    ], found


@pytest.mark.parametrize("module", SPLIT + SKILLS)
def test_modules_and_functions_stay_small(module: str):
    text = (PACKAGE / f"{module}.py").read_text()
    assert len(text.splitlines()) < 500
    long = [
        f"{f.name} ({f.end_lineno - f.lineno + 1} lines)"
        for f in ast.walk(ast.parse(text))
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 80
    ]
    assert long == []
