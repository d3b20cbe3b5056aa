"""The document model of a tree file: ``Document`` of ``TreeDef`` trees of plain ``NodeSpec`` nodes.

What a file says, before any registry is asked: canonical node IDs, ports as strings, names, twins,
SubTree remapping, and each node's file and line for error messages.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import Problem
from ..registry import NodeModel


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
    #: Things worth saying that do not stop the file from loading (a version 3 file converted on load).
    warnings: list[str] = field(default_factory=list)

    @property
    def main_tree(self) -> str | None:
        """``main_tree_to_execute``, else the only tree, else the first tree of the main file."""
        if self.main:
            return self.main
        own = [t.id for t in self.trees.values() if t.file == self.file] or list(self.trees)
        return own[0] if own else None
