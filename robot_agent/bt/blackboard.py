"""The blackboard: key/value store shared by a tree's nodes, one scope per subtree.

A subtree's scope sees its parent's keys only through remapping (``port="{parent_key}"``) or, with
``_autoremap``, under the same names; literals given to a SubTree live in the subtree's own scope.
``@key`` always addresses the root scope; keys starting with ``_`` are private to their scope (never
autoremapped), as in BehaviorTree.CPP. Every write bumps the entry's sequence number
(``sequence_id``), which ``WasEntryUpdated`` and friends compare. Lookups happen only in nodes that ask:
never in the tick path of the control nodes.
"""

from __future__ import annotations

from typing import Any

_MISSING = object()


class Blackboard:
    """One scope. ``remap`` maps local keys to parent keys; ``autoremap`` maps every other key to itself."""

    __slots__ = ("_data", "_seq", "autoremap", "parent", "remap", "root")

    def __init__(self, parent: Blackboard | None = None, remap: dict[str, str] | None = None, autoremap=False):
        self._data: dict[str, Any] = {}
        self._seq: dict[str, int] = {}
        self.parent = parent
        self.remap = dict(remap or {})
        self.autoremap = autoremap
        self.root: Blackboard = parent.root if parent is not None else self

    def _resolve(self, key: str) -> tuple[Blackboard, str]:
        """The scope and key where ``key`` really lives."""
        scope = self
        while True:
            if key.startswith("@"):
                return scope.root, key[1:]
            if key in scope._data:
                return scope, key
            parent = scope.parent
            if parent is None:
                return scope, key
            if key in scope.remap:
                key = scope.remap[key]
            elif not scope.autoremap or key[:1] == "_":
                return scope, key
            scope = parent

    def get(self, key: str, default: Any = _MISSING) -> Any:
        scope, real = self._resolve(key)
        try:
            return scope._data[real]
        except KeyError:
            if default is _MISSING:
                raise KeyError(f"blackboard has no key {key!r}") from None
            return default

    def set(self, key: str, value: Any) -> None:
        scope, real = self._resolve(key)
        scope._data[real] = value
        scope._seq[real] = scope._seq.get(real, 0) + 1

    def unset(self, key: str) -> None:
        """Remove an entry (nothing happens when there is none)."""
        scope, real = self._resolve(key)
        scope._data.pop(real, None)
        scope._seq.pop(real, None)

    def sequence_id(self, key: str) -> int | None:
        """How many times the entry was written, or ``None`` when there is no such entry."""
        scope, real = self._resolve(key)
        return scope._seq.get(real) if real in scope._data else None

    def __contains__(self, key: str) -> bool:
        scope, real = self._resolve(key)
        return real in scope._data

    def __getitem__(self, key: str) -> Any:
        return self.get(key)

    def __setitem__(self, key: str, value: Any) -> None:
        self.set(key, value)

    def local_items(self) -> dict[str, Any]:
        """This scope's own entries (not its parent's)."""
        return dict(self._data)

    def __repr__(self) -> str:
        return f"Blackboard({self._data!r}, remap={self.remap!r}, autoremap={self.autoremap})"
