"""CallHelp: the recurrent help signal (seed 3.2.1) with the robot's id, position and reason.

While help is needed the robot stands still and re-sends a ``HelpCall`` every ``period_s`` simulated
seconds with a rising ``seq`` (and at once when the reason changes). The leaf stays RUNNING, so nothing
after it in the tree runs. The reason is the context's ``why``: what the check or skill that failed in
this tick said.
"""

from __future__ import annotations

import logging
import math

from protocol import keys
from protocol.messages import HelpCall, HelpReason, Pose

from .bt import RUNNING
from .context import Outbox, RobotContext
from .driver import Steering

log = logging.getLogger("btfleet.robot.help")


class HelpSignal:
    """The three CallHelp leaves' one state: the reason being called for, and when it was last sent."""

    def __init__(self, ctx: RobotContext, steering: Steering, out: Outbox, period_s: float = 1.0) -> None:
        self.ctx = ctx
        self.steering = steering
        self.out = out
        self.period_s = period_s
        self.seq = 0
        self.sent_at = -math.inf
        self.reason: HelpReason | None = None
        self.calls = 0
        self.called_tick = -1

    def call(self) -> int:
        ag = self.ctx
        reason, text = ag.why or (HelpReason.OTHER, "")
        self.called_tick = ag.tick_no
        self.steering.stop()
        if reason != self.reason or ag.now - self.sent_at >= self.period_s:
            if reason != self.reason:
                log.warning("calling for help: %s %s", reason.value, text)
            self.reason, self.sent_at = reason, ag.now
            self.seq += 1
            self.calls += 1
            known = ag.body.state is not None
            pose = ag.body.pose() if known else Pose(x=0.0, y=0.0)
            a = ag.assignment
            msg = HelpCall(
                robot=ag.id,
                pose=Pose(x=pose.x, y=pose.y, theta=pose.theta),
                reason=reason,
                text=text,
                task_id=a.task_id if a is not None else None,
                battery_pct=ag.battery() if known else 0.0,
                seq=self.seq,
                t=ag.now,
            )
            self.out.publish(keys.HELP, msg)
        return RUNNING

    def halt(self) -> None:
        # The three CallHelp leaves are twins sharing this object: halting the one left behind by an
        # earlier branch must not end the call another one made in this very tick.
        if self.called_tick == self.ctx.tick_no:
            return
        if self.reason is not None:
            log.info("no longer calling for help (%s)", self.reason.value)
        self.reason = None
