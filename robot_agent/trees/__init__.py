"""Behavior trees shipped with the robot agent (BehaviorTree.CPP v4 XML); ``path(name)`` finds one."""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent


def path(name: str = "robot") -> Path:
    """The file of a shipped tree, ``robot`` by default."""
    return HERE / f"{name}.xml"


def shipped() -> list[Path]:
    return sorted(HERE.glob("*.xml"))
