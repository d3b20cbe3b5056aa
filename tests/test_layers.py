"""Imports follow the floors: every import of every module, submodules and function-level imports included.

- ``protocol`` imports nothing of ours;
- ``robot_agent``, ``station`` and ``world_server`` import ``protocol`` and their own modules, never each other;
- ``fleet`` may import all of them, and nothing below it imports ``fleet``;
- only ``cli.py`` imports ``fleet.cli`` (it wires the commands); ``bench/`` and ``tests/`` import anything.

Relative imports are resolved first, so ``from .. import x`` cannot climb out of a floor unseen. The
launcher names the programs it starts through imports, never through path strings into a package.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
OURS = {"protocol", "robot_agent", "station", "world_server", "fleet", "cli"}
PROCESSES = ("robot_agent", "station", "world_server")
ALLOWED = {
    "protocol": {"protocol"},
    **{p: {"protocol", p} for p in PROCESSES},
    "fleet": {"protocol", *PROCESSES, "fleet"},
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, text: str | None = None) -> set[str]:
    """Every module ``path`` imports (or would, with ``text`` as its source), as absolute dotted names."""
    tree = ast.parse(path.read_text() if text is None else text, str(path))
    here = module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package[: len(package) - (node.level - 1)]
                base = ".".join([*up, base] if base else up)
            if base:
                names.add(base)
            names |= {f"{base}.{a.name}" if base else a.name for a in node.names}
    return names


def _ours(names: set[str]) -> set[str]:
    return {n.split(".")[0] for n in names if n.split(".")[0] in OURS}


def _sources(package: str) -> list[Path]:
    return sorted(p for p in (REPO / package).rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_its_floor(package):
    files = _sources(package)
    assert files, f"{package} has no modules"
    bad = {
        str(path.relative_to(REPO)): sorted(_ours(imports_of(path)) - ALLOWED[package])
        for path in files
        if _ours(imports_of(path)) - ALLOWED[package]
    }
    assert bad == {}, f"{package} must not import {bad}"


def test_only_cli_py_imports_the_commands():
    bad = [
        str(path.relative_to(REPO))
        for package in ALLOWED
        for path in _sources(package)
        if not module_name(path).startswith("fleet.cli")
        and any(n == "fleet.cli" or n.startswith("fleet.cli.") for n in imports_of(path))
    ]
    assert bad == [], f"only cli.py and fleet.cli itself import fleet.cli: {bad}"


def test_the_layer_check_sees_relative_and_nested_imports():
    """A breach written inside a function, or as a relative import that climbs out, is still found."""
    probe = REPO / "station" / "auction" / "probe.py"
    text = "def f():\n    from robot_agent import agent\n    from ... import fleet\n    from .. import store\n"
    found = imports_of(probe, text)
    assert {"robot_agent", "fleet", "station.store"} <= found
    assert _ours(found) == {"robot_agent", "fleet", "station"}


def test_the_launcher_names_what_it_starts_through_imports():
    """No path strings into a process package and no ``find_spec`` lookups of our modules in ``fleet``."""
    pattern = re.compile(
        r"""["'](robot_agent|station|world_server|protocol)/[\w/]*\.py["']|find_spec\(["'](cli|robot_agent|station|world_server)"""
    )
    bad = [
        f"{path.relative_to(REPO)}:{i}"
        for path in _sources("fleet")
        for i, line in enumerate(path.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert bad == []


def test_cli_py_only_wires():
    """cli.py imports typer and ``fleet.cli`` and defines no command of its own."""
    tree = ast.parse((REPO / "cli.py").read_text())
    imported = _ours(imports_of(REPO / "cli.py"))
    assert imported == {"fleet"}
    functions = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert functions == ["main"]
