"""The dashboard's side of Zenoh: one listening node, one loop that folds what it hears into a FleetState.

The node subscribes to every key of the fleet and to every liveliness token; Zenoh's threads only
enqueue (``protocol.transport.Inbox``). The web server's event loop is this process's one main loop:
``FleetBridge.run`` drains the inbox there, and queryable requests (the map, the stations' task and help
lists, the robots' trees) run in worker threads whose answers are applied back on that loop.

The dashboard only listens. Its node's ``send_filter`` drops anything it might publish, so no browser
action can ever reach a robot as a velocity command (or as anything else).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from typing import Any

from fleet.dashboard.state import FleetState
from protocol import keys
from protocol.messages import BtTree, BtTreeRequest, ErrorReply, HelpQuery, MapRequest, Message, TaskQuery
from protocol.transport import Node, TransportSettings

log = logging.getLogger("btfleet.dashboard")

#: How often (wall seconds) the bridge asks again: the map until it has one, the station lists always.
MAP_RETRY_S = 1.0
LISTS_PERIOD_S = 2.0
TREE_RETRY_S = 2.0
QUERY_TIMEOUT_S = 1.5


def _listen_only(key: str, payload: bytes) -> bool:
    log.error("the dashboard refused to publish on %s: it only listens", key)
    return False


class FleetBridge:
    """The fleet's messages in, a ``FleetState`` out; nothing ever goes back to the fleet."""

    def __init__(self, settings: TransportSettings, fleet: str, node_id: str = "dashboard") -> None:
        self.node = Node(settings, fleet, "client", node_id)
        self.node.send_filter = _listen_only
        self.state = FleetState(fleet)
        self.node.subscribe(self.node.keys.everything())
        self.node.watch_liveliness("*")
        self._inflight: set[str] = set()
        self._next_try: dict[str, float] = {}
        self._tasks: set[asyncio.Task] = set()
        self.closed = False

    # ---- the main loop --------------------------------------------------------------------------------
    def drain(self) -> int:
        """Fold everything received so far into the state; returns how many items there were."""
        items = self.node.inbox.drain()
        for item in items:
            self.state.apply(item)
        return len(items)

    async def run(self, period: float = 0.02) -> None:
        """Drain the inbox every ``period`` seconds and keep the queryable answers fresh."""
        last_meta = 0.0
        while not self.closed:
            self.drain()
            self._schedule_queries()
            now = time.monotonic()
            if now - last_meta > 1.0:
                self.state.touch("meta")
                last_meta = now
            await asyncio.sleep(period)

    def _schedule_queries(self) -> None:
        state = self.state
        if state.grid is None:
            self._ask("map", MAP_RETRY_S, keys.MAP, keys.WORLD_ID, MapRequest(include_grid=True), "world")
        self._ask("tasks", LISTS_PERIOD_S, keys.TASKS, "*", TaskQuery(), "station")
        self._ask("help", LISTS_PERIOD_S, keys.HELP_LIST, "*", HelpQuery(), "station")
        for robot_id, row in state.robots.items():
            if robot_id not in state.trees and row.alive is not False:
                self._ask(f"tree:{robot_id}", TREE_RETRY_S, keys.BT_TREE, robot_id, BtTreeRequest(), "robot")

    def _ask(self, name: str, period: float, topic: keys.Topic, speaker: str, request: Message, role: str) -> None:
        now = time.monotonic()
        if name in self._inflight or now < self._next_try.get(name, 0.0):
            return
        self._inflight.add(name)
        self._next_try[name] = now + period
        task = asyncio.get_running_loop().create_task(self._query(name, topic, speaker, request, role))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _query(self, name: str, topic: keys.Topic, speaker: str, request: Message, role: str) -> list[Any]:
        try:
            answers = await asyncio.to_thread(self.node.query, topic, speaker, request, QUERY_TIMEOUT_S, role)
        except Exception as exc:  # a bad answer or a closing session: try again later
            log.debug("query %s failed: %s", name, exc)
            answers = []
        finally:
            self._inflight.discard(name)
        for answer in answers:
            if isinstance(answer, ErrorReply):
                log.debug("query %s: %s", name, answer.error)
            elif not self.closed:
                self.state.apply_reply(answer)
        return answers

    async def fetch_tree(self, robot_id: str) -> BtTree | None:
        """Ask one robot for its tree now (the robot view's refresh)."""
        keys.check_name("robot id", robot_id)
        answers = await self._query(f"tree-now:{robot_id}", keys.BT_TREE, robot_id, BtTreeRequest(), "robot")
        trees = [a for a in answers if isinstance(a, BtTree)]
        return trees[0] if trees else self.state.trees.get(robot_id)

    async def close(self) -> None:
        self.closed = True
        for task in list(self._tasks):
            task.cancel()
        await asyncio.to_thread(self.node.close)


BridgeFactory = Callable[[], FleetBridge]
