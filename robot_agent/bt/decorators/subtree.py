"""SubTree: an instance of another ``<BehaviorTree>`` with its own blackboard scope.

It costs nothing per tick: its parent calls the subtree's root directly, and the snapshot gives the
SubTree node the status of its root.
"""

from __future__ import annotations

from ..node import SUBTREE, Decorator


class SubTree(Decorator):
    kind = SUBTREE
    type_id = "SubTree"

    def __init__(self, name: str | None = None, tree_id: str = "") -> None:
        super().__init__(name or tree_id)
        self.tree_id = tree_id
        self.autoremap = False
        self.remapping: dict[str, str] = {}

    def fast_tick(self):
        return self.children[0].fast_tick()

    def tick(self) -> int:
        return self.children[0].tick()

    def collect(self, status: int, out: dict[int, int]) -> None:
        out[self.id] = status
        self.child.collect(status, out)
