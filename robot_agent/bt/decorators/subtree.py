"""SubTree: an instance of another ``<BehaviorTree>`` with its own blackboard scope.

Its tick is BehaviorTree.CPP's ``SubTreeNode::tick``: tick the subtree's root, reset it when it finishes.
The snapshot gives the SubTree node the status of its root.
"""

from __future__ import annotations

from ..node import SUBTREE, Decorator
from ..status import IDLE, RUNNING


class SubTree(Decorator):
    reads_own_status = True
    kind = SUBTREE
    type_id = "SubTree"

    def __init__(self, name: str | None = None, tree_id: str = "") -> None:
        super().__init__(name or tree_id)
        self.tree_id = tree_id
        self.autoremap = False
        self.remapping: dict[str, str] = {}

    def tick(self) -> int:
        if self.status == IDLE:
            self.status = RUNNING
        return self.relay()
