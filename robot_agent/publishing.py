"""What the robot tells its monitors: tree status, ``RobotInfo``, the blackboard and the planned path.

All of it is stamped with the step's simulated time and sent on change (with keyframes and periods for
monitors that join late), so what is published does not depend on when the network delivered anything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from protocol import keys
from protocol.messages import PATH_MAX_POINTS, HelpReason, PlannedPath, Point, RobotInfo

from .bt import Blackboard
from .bt.observers import BlackboardMonitor, bt_status_message
from .bt.tree import Tree
from .config import RobotConfig
from .context import Outbox, RobotFacts
from .driver import Driver
from .robot_cid import RobotCID

#: Every this many ticks the BtStatus is a keyframe (``full``): all reached nodes, not only the changes.
BT_KEYFRAME_TICKS = 50


class Publisher:
    """The robot's monitoring messages. ``inbox_rejected`` and ``handler_errors`` count what the inbox
    could not decode and what a handler refused or failed on (``RobotInfo.rejected``)."""

    def __init__(self, out: Outbox, facts: RobotFacts, cfg: RobotConfig, cid: RobotCID, driver: Driver,
                 blackboard: Blackboard, inbox_rejected: Mapping[str, int],
                 handler_errors: Mapping[str, int]) -> None:  # fmt: skip
        self.out = out
        self.facts = facts
        self.cfg = cfg
        self.cid = cid
        self.driver = driver
        self.blackboard = blackboard
        self.inbox_rejected = inbox_rejected
        self.handler_errors = handler_errors
        self.bb_monitor = BlackboardMonitor(cfg.id, period_s=cfg.blackboard_period_s,
                                            keyframe_s=cfg.blackboard_keyframe_s)  # fmt: skip
        self._info_at = -math.inf
        self._info_last: tuple | None = None
        self._plan_sent: int | None = None
        self._plan_at = -math.inf

    @property
    def rejected(self) -> int:
        """Messages dropped: undecodable (the inbox) plus those a handler refused or failed on."""
        return sum(self.inbox_rejected.values()) + sum(self.handler_errors.values())

    def status(self, tree: Tree, changes) -> None:
        """The tree's observer: its status changes (and a keyframe now and then, so a monitor that joins
        mid-run, the dashboard, sees the whole tree)."""
        full = tree.tick_count % BT_KEYFRAME_TICKS == 0
        if changes or full:
            self.out.publish(keys.BT_STATUS, bt_status_message(self.cfg.id, tree, changes, full=full))

    def info(self, force: bool = False) -> None:
        """``RobotInfo`` when what it holds, its CID or its counters changed, else every ``info_period_s``."""
        f = self.facts
        a, q = f.assignment, f.queued
        state = (a.task_id if a else None, self.cid.rows, self.cid.trained_at, self.rejected, q.task_id if q else None)
        if not force and state == self._info_last and f.now - self._info_at < self.cfg.info_period_s:
            return
        self._info_last, self._info_at = state, f.now
        refused = sorted({**self.inbox_rejected, **self.handler_errors}.items())[:256]
        info = RobotInfo(robot=f.id, capabilities=list(self.cfg.capabilities), max_v=self.cfg.max_v,
                         committed_task=state[0], cid_rows=state[1], cid_trained_at=state[2], t=f.now,
                         rejected=dict(refused), queued_task=state[4])  # fmt: skip
        self.out.publish(keys.ROBOT_INFO, info)

    def write_blackboard(self, help_reason: HelpReason | None) -> None:
        """What the leaves read this tick, on the root blackboard: monitors show it, ports may read it."""
        f = self.facts
        bb, st, a = self.blackboard, f.body.state, f.assignment
        if st is not None:
            bb["pose"] = [round(st.pose.x, 2), round(st.pose.y, 2), round(st.pose.theta, 2)]
            bb["battery"] = round(st.battery_pct, 1)
            bb["docked"] = st.docked
        bb["task"] = a.task_id if a else None
        body = a.task.body if a is not None and a.task is not None else []
        i = next((k for k, sub in enumerate(body) if not sub.done), None)
        bb["subtask"] = f"{i + 1}/{len(body)} {type(body[i]).__name__}" if i is not None else None
        bb["carrying"] = f.carrying
        goal = self.driver.goal
        bb["goal"] = [round(goal[0], 2), round(goal[1], 2)] if goal is not None else None
        bb["help"] = help_reason.value if help_reason is not None else None

    def blackboard_changes(self, tree: Tree) -> None:
        msg = self.bb_monitor.message(tree)
        if msg is not None:
            self.out.publish(keys.BT_BLACKBOARD, msg)

    def plan(self) -> None:
        """The path being driven: on every change of plan, and every ``plan_period_s`` for late monitors."""
        seq, now = self.driver.plan_seq, self.facts.now
        if seq == self._plan_sent and now - self._plan_at < self.cfg.plan_period_s:
            return
        self._plan_sent, self._plan_at = seq, now
        path = self.driver.waypoints()
        if len(path) > PATH_MAX_POINTS:  # the planner smooths to a few points; never send more than fits
            path = path[: PATH_MAX_POINTS - 1] + path[-1:]
        goal = self.driver.goal
        msg = PlannedPath(robot=self.facts.id, seq=seq, t=now, goal=Point(x=goal[0], y=goal[1]) if goal else None,
                          points=[round(float(c), 2) for p in path for c in p])  # fmt: skip
        self.out.publish(keys.PATH, msg)
