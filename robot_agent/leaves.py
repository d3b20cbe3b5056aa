"""The robot tree's leaves (seed Figures 20-26), registered through the BT Registry.

Each leaf is a thin call into the skill or check that owns the behaviour; an action's ``Outcome`` (its status
and decisions) goes to ``apply``, the agent's ``Commitment.apply``, so decisions flow one way:

=================  =========  =====================================================================
leaf               kind       behaviour
=================  =========  =====================================================================
Perception         Action     this tick's sensing: fails (with the reason) on no/stale state, an
                              empty battery (immobile) or a robot that wants to move and cannot
CallHelp           Action     recurrent HelpCall (id, position, reason), RUNNING while needed
IsCommitted        Condition  the robot holds a task, or held one it handed over in this tick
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

The CID checks are refreshed every ``check_period_s`` simulated seconds (``robot_agent.checks``).
"""

from __future__ import annotations

from collections.abc import Callable

from .bt import RUNNING, Action, Condition, Registry
from .checks import Checks
from .context import RobotContext
from .decisions import Outcome
from .skills import Skills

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
            self._running = s == RUNNING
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


def registry(skills: Skills, checks: Checks, ctx: RobotContext, apply: Callable[[Outcome], int]) -> Registry:
    """A Registry with every leaf of the robot tree bound to the robot's skills and checks."""
    reg = Registry()
    ex, tr, rc, hp, bd = skills.executor, skills.transfer, skills.recharger, skills.help, skills.bidder
    reg.register("Perception", _action(checks.perceive), description="Read the robot's sensors and state")
    reg.register("CallHelp", _action(hp.call, hp.halt), description="Send the recurrent help signal")
    # A task handed over in this tick still counts as held until the tick ends (the seed's tick reads the
    # commitment once): Keep-alive passes (CanContinue holds with no task left) and Task selection ends in
    # CommitmentChanged, Figure 24's third branch, instead of negotiating in the same tick.
    committed = lambda: ctx.assignment is not None or ctx.transferred  # noqa: E731
    reg.register("IsCommitted", _condition(committed), description="Has a task")
    reg.register("IsNotCommitted", _condition(lambda: not committed()), description="Has no task")
    reg.register("CanContinue", _condition(checks.can_continue), description="CID: can finish the task")
    reg.register("TransferTask", _action(lambda: apply(tr.tick()), tr.halt), description="Auction the rest of the task")
    reg.register("CanReturn", _condition(checks.can_return), description="CID: can reach the nearest station")
    reg.register("ReturnAndRecharge", _action(lambda: apply(rc.tick())), description="Reserve a dock, go there, charge")
    reg.register("NegotiateTask", _action(lambda: apply(bd.negotiate())), description="Bid in auctions, take one award")
    reg.register("ExecuteTask", _action(lambda: apply(ex.tick()), ex.halt), description="Run the task's sub-tasks")
    reg.register(
        "NotifyFinish", _action(lambda: apply(ex.finish())), description="Report completion, store the CID row"
    )
    reg.register("CommitmentChanged", _condition(lambda: ctx.transferred), description="Handed over now")
    return reg
