"""The seed's debug mode: tick a tree at an interval while the designer sets the leaves' statuses.

Every Action and Condition becomes a scripted leaf returning the status its script gives it (per tick,
per node name; twins share one status, so setting one sets all). The script is TOML::

    default = "success"          # leaves the script never mentions (--default-leaf overrides)

    [initial]                    # statuses from tick 1 on
    IsCommitted = "failure"
    IsNotCommitted = "success"

    [[change]]                   # from this tick on (the seed's double-click on a leaf)
    tick = 5
    IsCommitted = "success"
    IsNotCommitted = "failure"

Names are node names (or ``name#id`` labels when names repeat); a name shared by several leaves sets all
of them. Conditions cannot be scripted RUNNING. Simulated time advances ``interval`` per tick, so
Timeout nodes see it; nothing here reads the wall clock except the ticks-per-second figure.
"""

from __future__ import annotations

import time
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from .builder import build
from .clock import ManualClock
from .errors import BTError
from .leaves import Action, TwinLeaf
from .node import CONDITION, Node
from .registry import NodeModel, Registry
from .status import NAMES, RUNNING, SUCCESS, parse_status
from .tree import Tree
from .xml_io import Document, NodeSpec


class ScriptError(BTError):
    """A simulation script is wrong (bad TOML, unknown node, bad status)."""


@dataclass
class Script:
    default: int = SUCCESS
    initial: dict[str, int] = field(default_factory=dict)
    changes: dict[int, dict[str, int]] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | Path) -> Script:
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except OSError as exc:
            raise ScriptError(f"{path}: cannot read: {exc.strerror or exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ScriptError(f"{path}: bad TOML: {exc}") from None
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data: dict, where: str = "script") -> Script:
        def status(value, what: str) -> int:
            try:
                return parse_status(value)
            except ValueError as exc:
                raise ScriptError(f"{where}: {what}: {exc}") from None

        unknown = set(data) - {"default", "initial", "change"}
        if unknown:
            raise ScriptError(f"{where}: unknown keys {sorted(unknown)}: use default, initial and [[change]]")
        script = cls()
        if "default" in data:
            script.default = status(data["default"], "default")
        for name, value in dict(data.get("initial", {})).items():
            script.initial[name] = status(value, f"initial.{name}")
        for i, change in enumerate(data.get("change", [])):
            if not isinstance(change, dict) or not isinstance(change.get("tick"), int) or change["tick"] < 1:
                raise ScriptError(f"{where}: change #{i + 1} needs tick = N (N >= 1)")
            step = script.changes.setdefault(change["tick"], {})
            for name, value in change.items():
                if name != "tick":
                    step[name] = status(value, f"change at tick {change['tick']}: {name}")
        return script


class ScriptedLeaf(Action):
    """A leaf whose status is whatever the debugger set for its key (twins share a key)."""

    def __init__(self, cell: dict[str, int], key: str) -> None:
        super().__init__()
        self._cell = cell
        self.key = key

    def tick(self) -> int:
        return self._cell[self.key]


@dataclass
class TickReport:
    tick: int
    root: int
    nodes: dict[str, str]
    reached: int

    def as_json(self) -> dict:
        return {"tick": self.tick, "root": NAMES[self.root], "nodes": self.nodes}


class Simulator:
    """A tree whose leaves follow a script; ``run`` yields one report per tick."""

    def __init__(
        self,
        doc: Document,
        script: Script | None = None,
        *,
        interval_ms: float = 100.0,
        registry: Registry | None = None,
        default: int | None = None,
    ) -> None:
        self.script = script or Script()
        if default is not None:
            self.script.default = default
        self.values: dict[str, int] = {}
        self.clock = ManualClock()
        self.interval = interval_ms / 1000.0
        counter = iter(range(1_000_000))

        def scripted(model: NodeModel, spec: NodeSpec) -> Node:
            leaf = ScriptedLeaf(self.values, (spec.twin and f"twin:{spec.twin}") or f"leaf:{next(counter)}")
            leaf.kind = model.kind
            return leaf

        self.tree: Tree = build(doc, registry, clock=self.clock, interval=self.interval, leaf_factory=scripted)
        self._keys: dict[str, set[str]] = {}
        self._conditions: set[str] = set()
        for node in self.tree.nodes:
            impl = node.group.impl if isinstance(node, TwinLeaf) else node
            if isinstance(impl, ScriptedLeaf):
                for name in {node.name, node.label}:
                    self._keys.setdefault(name, set()).add(impl.key)
                self.values[impl.key] = self.script.default
                if impl.kind == CONDITION:
                    self._conditions.add(impl.key)
        if self.script.default == RUNNING:
            for key in self._conditions:
                self.values[key] = SUCCESS  # a Condition never runs: the default only applies to Actions
        self._apply(self.script.initial, "initial")
        for tick, change in self.script.changes.items():
            self._resolve(change, f"change at tick {tick}")

    def _resolve(self, assignments: dict[str, int], where: str) -> list[tuple[str, int]]:
        out = []
        for name, status in assignments.items():
            keys = self._keys.get(name)
            if not keys:
                known = ", ".join(sorted(self._keys))
                raise ScriptError(f"{where}: no Action or Condition named {name!r} (leaves: {known})")
            for key in keys:
                if status == RUNNING and key in self._conditions:
                    raise ScriptError(f"{where}: {name!r} is a Condition: it cannot be RUNNING")
                if status not in (RUNNING, SUCCESS, 3):
                    raise ScriptError(f"{where}: {name!r}: a leaf returns running, success or failure")
                out.append((key, status))
        return out

    def _apply(self, assignments: dict[str, int], where: str) -> None:
        for key, status in self._resolve(assignments, where):
            self.values[key] = status

    def run(self, ticks: int) -> Iterator[TickReport]:
        """Tick ``ticks`` times; each report is built outside the timed part."""
        self.tick_seconds = 0.0
        self.node_ticks = 0
        tree = self.tree
        for n in range(1, ticks + 1):
            if n in self.script.changes:
                self._apply(self.script.changes[n], f"change at tick {n}")
            t0 = time.perf_counter()
            root = tree.tick()
            self.tick_seconds += time.perf_counter() - t0
            reached = tree.reached()
            self.node_ticks += len(reached)
            snap = tree.snapshot()
            yield TickReport(n, root, tree.statuses_by_label(snap), len(reached))
            self.clock.advance(self.interval)

    def summary(self, ticks: int) -> dict:
        tps = ticks / self.tick_seconds if self.tick_seconds > 0 else float("inf")
        return {"summary": {"ticks": ticks, "node_ticks": self.node_ticks, "ticks_per_second": round(tps, 1)}}
