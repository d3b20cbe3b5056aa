"""Test-side fleet members for the dashboard: a robot that runs a real BT and serves it, a station voice.

``TreeRobot`` builds ``robot_agent/trees/robot.xml`` with the real BT runtime and leaves whose statuses
the test sets, ticks it on its own loop thread, publishes ``BtStatus`` per tick through the runtime's
observer (a keyframe every 5 ticks) and answers ``BT_TREE`` queries, as the robot process will.
"""

from __future__ import annotations

import threading

from protocol import keys
from protocol.transport import Envelope, Node, TransportSettings
from robot_agent import trees
from robot_agent.bt import RUNNING, SUCCESS, Registry
from robot_agent.bt.builder import load_tree
from robot_agent.bt.clock import ManualClock
from robot_agent.bt.observers import bt_status_message, bt_tree_message

ACTIONS = (
    "Perception",
    "CallHelp",
    "TransferTask",
    "ReturnAndRecharge",
    "NegotiateTask",
    "ExecuteTask",
    "NotifyFinish",
)
CONDITIONS = ("IsCommitted", "CanContinue", "IsNotCommitted", "CanReturn", "CommitmentChanged")


class TreeRobot:
    def __init__(self, endpoint: str, fleet: str, robot_id: str, leaves: dict[str, int | bool]) -> None:
        self.id = robot_id
        self.leaves = dict(leaves)
        self.node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "robot", robot_id)
        reg = Registry()
        for name in ACTIONS:
            reg.action(name, lambda name=name: self.leaves.get(name, SUCCESS))
        for name in CONDITIONS:
            reg.condition(name, lambda name=name: bool(self.leaves.get(name, True)))
        self.clock = ManualClock()
        self.tree = load_tree(trees.path("robot"), reg, clock=self.clock)
        self.tree.add_observer(self._publish)
        self.served = bt_tree_message(self.id, self.tree, xml=trees.path("robot").read_text())
        self.node.serve(keys.BT_TREE)
        self.node.declare_alive()
        self.queries = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _publish(self, tree, changes) -> None:
        # a keyframe every 5 ticks, so a dashboard that joins later sees the whole tree
        full = tree.tick_count % 5 == 0
        self.node.publish(keys.BT_STATUS, bt_status_message(self.id, tree, changes, full=full))

    def _loop(self) -> None:
        while not self._stop.is_set():
            for item in self.node.inbox.drain():
                if isinstance(item, Envelope) and item.query is not None:
                    self.queries += 1
                    self.node.reply(item, self.served)
            self.tree.tick()
            self.clock.advance(0.1)
            self._stop.wait(0.1)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.node.close()


__all__ = ["RUNNING", "TreeRobot"]
