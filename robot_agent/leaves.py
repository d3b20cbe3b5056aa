"""The robot tree's leaves (seed Figures 20-26), registered through the BT Registry.

Each leaf is a thin call into the part of the agent that owns the behaviour:

=================  =========  =====================================================================
leaf               kind       behaviour
=================  =========  =====================================================================
Perception         Action     this tick's sensing: fails (with the reason) on no/stale state, an
                              empty battery (immobile) or a robot that wants to move and cannot
CallHelp           Action     recurrent HelpCall (id, position, reason), RUNNING while needed
IsCommitted        Condition  the robot holds a task
IsNotCommitted     Condition  it does not
CanContinue        Condition  CID: one virtual task along the rest of the task, FB > 0
TransferTask       Action     auction the rest of the task (robot as auctioneer); RUNNING meanwhile
CanReturn          Condition  CID: one virtual task to the nearest station, FB > 0
ReturnAndRecharge  Action     reserve, drive, dock, charge; SUCCESS while under way (non-blocking)
NegotiateTask      Action     bid on announcements, take one award; always SUCCESS
ExecuteTask        Action     the task's sub-tasks in order; RUNNING until all are done
NotifyFinish       Action     completion to the owner, the real row to the CID, free again
CommitmentChanged  Condition  the task was handed over in this tick
=================  =========  =====================================================================

The CID checks are refreshed every ``check_period_s`` simulated seconds (and when the route changes),
not on every tick: a plan costs milliseconds, a tick must not.
"""

from __future__ import annotations

from collections.abc import Callable

from .bt import Action, Condition, Registry

LEAF_IDS = (
    "Perception",
    "CallHelp",
    "IsCommitted",
    "IsNotCommitted",
    "CanContinue",
    "TransferTask",
    "CanReturn",
    "ReturnAndRecharge",
    "NegotiateTask",
    "ExecuteTask",
    "NotifyFinish",
    "CommitmentChanged",
)


def _action(tick: Callable[[], int], halt: Callable[[], None] | None = None) -> type[Action]:
    """An Action class whose instances call ``tick`` and, when halted while RUNNING, ``halt``."""

    class _Leaf(Action):
        def __init__(self, name: str | None = None) -> None:
            super().__init__(name)
            self._running = False

        def tick(self) -> int:
            s = tick()
            self._running = s == 1
            return s

        def halt(self) -> None:
            if self._running:
                self._running = False
                if halt is not None:
                    halt()

    return _Leaf


def _condition(check: Callable[[], bool]) -> type[Condition]:
    class _Check(Condition):
        def check(self) -> bool:
            return check()

    return _Check


def registry(agent) -> Registry:
    """A Registry with every leaf of the robot tree bound to ``agent``."""
    reg = Registry()
    ex, tr, rc, hp, bd = agent.executor, agent.transfer, agent.recharger, agent.help, agent.bidder
    reg.register("Perception", _action(agent.perceive), description="Read the robot's sensors and state")
    reg.register("CallHelp", _action(hp.call, hp.halt), description="Send the recurrent help signal")
    reg.register("IsCommitted", _condition(lambda: agent.assignment is not None), description="Has a task")
    reg.register("IsNotCommitted", _condition(lambda: agent.assignment is None), description="Has no task")
    reg.register("CanContinue", _condition(agent.can_continue), description="CID: can finish the task")
    reg.register("TransferTask", _action(tr.tick, tr.halt), description="Auction the rest of the task")
    reg.register("CanReturn", _condition(agent.can_return), description="CID: can reach the nearest station")
    reg.register("ReturnAndRecharge", _action(rc.tick), description="Reserve a dock, go there, charge")
    reg.register("NegotiateTask", _action(bd.negotiate), description="Bid in auctions, take one award")
    reg.register("ExecuteTask", _action(ex.tick, ex.halt), description="Run the task's sub-tasks")
    reg.register("NotifyFinish", _action(ex.finish), description="Report completion, store the CID row")
    reg.register("CommitmentChanged", _condition(lambda: agent.transferred), description="Handed over now")
    return reg
