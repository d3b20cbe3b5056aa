"""Imports follow the layers: protocol imports nothing of ours; robot, station and world never each other."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
OURS = {"protocol", "robot_agent", "station", "world_server", "cli"}
ALLOWED = {
    "protocol": {"protocol"},
    "robot_agent": {"protocol", "robot_agent"},
    "station": {"protocol", "station"},
    "world_server": {"protocol", "world_server"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names & OURS


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_its_layer(package):
    bad = {
        str(path.relative_to(REPO)): sorted(_imports(path) - ALLOWED[package])
        for path in (REPO / package).rglob("*.py")
        if _imports(path) - ALLOWED[package]
    }
    assert bad == {}, f"{package} must not import {bad}"
