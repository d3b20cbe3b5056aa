"""Skills driven through their narrow interface: a real ``RobotFacts`` (over the real world platform, fed the
world's ``RobotState``), a real CID and real Zenoh nodes; no agent. What they send is read off the wire by
another node, and what they decide comes back as decisions."""

from __future__ import annotations

import numpy as np
import pytest

from protocol import keys
from protocol.messages import (
    AuctionAnnouncement,
    Award,
    AwardAck,
    Bid,
    BidKind,
    GoTo,
    HelpReason,
    Pick,
    Point,
    Pose,
    RobotRegistration,
    RobotState,
    Task,
    TaskHeader,
    TaskStatus,
    TaskTransfer,
    TransferAck,
)
from protocol.transport import Envelope
from robot_agent.bidder import Bidder
from robot_agent.bt import FAILURE, RUNNING, SUCCESS
from robot_agent.context import Assignment, RobotFacts
from robot_agent.decisions import Carry, Commit, HandedOver, HandingOff, NeedHelp, Release
from robot_agent.planning import GridMap, Planner
from robot_agent.platforms.world import ZenohWorldPlatform
from robot_agent.robot_cid import RobotCID
from robot_agent.transfer import Transfer
from tests.conftest import wait_for


def _facts(node, x: float = 8.0, y: float = 4.0, battery: float = 60.0) -> RobotFacts:
    platform = ZenohWorldPlatform(node, RobotRegistration(robot="r1"))
    platform.on_state(RobotState(robot="r1", pose=Pose(x=x, y=y), battery_pct=battery, stamp=10.0, step=100))
    return RobotFacts(id="r1", body=platform, now=10.0, dt=0.1, lockstep=True, tick_no=1, alive_robots={"r1", "r2"})


def _task(tid: str = "s1-0001", start=(4.0, 4.0), goal=(20.0, 4.0), done: int = 0) -> Task:
    header = TaskHeader(id=tid, auctioneer="s1", start=Point(x=start[0], y=start[1]), goal=Point(x=goal[0], y=goal[1]))
    body = [GoTo(x=start[0], y=start[1]), Pick(duration_s=1.0, item="box"), GoTo(x=goal[0], y=goal[1])]
    return Task(
        header=header, body=[b if i >= done else type(b)(**{**_fields(b), "done": True}) for i, b in enumerate(body)]
    )


def _fields(struct) -> dict:
    return {f: getattr(struct, f) for f in struct.__struct_fields__}


class Heard:
    """What another node hears of r1: the messages of the given topics, in order."""

    def __init__(self, node) -> None:
        self.node = node
        self.msgs: list = []

    def linked(self, sender, topic: keys.Topic, msg, subject: str | None = None) -> None:
        """Wait until ``sender``'s messages reach this node (its subscription reached the router)."""

        def heard() -> bool:
            sender.publish(topic, msg, subject)
            self.node.inbox.wait(0.05)
            return any(_hello(e.msg) for e in self.node.inbox.drain() if isinstance(e, Envelope))

        wait_for(heard, interval=0.05, what="the link")

    def of(self, kind: type) -> list:
        self.msgs += [e.msg for e in self.node.inbox.drain() if isinstance(e, Envelope) and not _hello(e.msg)]
        return [m for m in self.msgs if isinstance(m, kind)]


def _hello(msg) -> bool:
    """The messages that opened the link (late copies of them arrive among the rest)."""
    return getattr(msg, "auction_id", "").startswith("hello/")


@pytest.fixture
def r1_and_r2(make_node):
    r1, r2 = make_node("robot", "r1"), make_node("robot", "r2")
    k = r2.keys
    r2.subscribe([k.any_speaker(keys.ANNOUNCE, role="robot"), k.any_speaker(keys.AWARD, subject="r2", role="robot"),
                  k.any_speaker(keys.TRANSFER, subject="r2")])  # fmt: skip
    heard = Heard(r2)
    hello = AuctionAnnouncement(auction_id="hello/r1", round=1, auctioneer="r1", task=_task().header, deadline=0.0)
    heard.linked(r1, keys.ANNOUNCE, hello)
    return r1, heard


def test_transfer_round_from_announcement_to_handover_returns_its_decisions(r1_and_r2):
    r1, heard = r1_and_r2
    facts = _facts(r1)
    facts.assignment = Assignment("s1-0001/r1", 1, "s1", "station", "s1", _task(done=2), accepted_at=0.0)
    facts.carrying, facts.continue_reason = "box", "predicted final battery -3.0 %"
    transfer = Transfer(facts, r1)
    opened = transfer.tick()
    assert opened.status == RUNNING
    assert opened.decisions == (HandingOff("cannot continue: predicted final battery -3.0 %"),)
    ann = wait_for(lambda: heard.of(AuctionAnnouncement), what="the announcement")[0]
    assert (ann.auction_id, ann.round, ann.auctioneer) == ("s1-0001/r2", 2, "r1")
    assert (ann.task.start.x, ann.task.start.y) == (8.0, 4.0) and "handover" in ann.task.requirements
    assert facts.assignment.task.body[2].done is False, "the context is read, never changed"

    bid = Bid(auction_id=ann.auction_id, round=2, robot="r2", value=3.5, pose=Pose(x=1.0, y=1.0), battery_pct=90.0,
              t=10.0)  # fmt: skip
    transfer.on_bid(bid)
    assert transfer.tick() == type(opened)(RUNNING)  # every live robot answered: awarded at once
    award = wait_for(lambda: heard.of(Award), what="the award")[0]
    assert (award.robot, award.auctioneer, award.value) == ("r2", "r1", 3.5)
    assert transfer.on_ack(AwardAck(auction_id=ann.auction_id, round=2, robot="r2", accept=True)) == ()
    sent = wait_for(lambda: heard.of(TaskTransfer), what="the TaskTransfer")[0]
    assert sent.handover_required and sent.task.body[2].item == "box"  # the Handover sub-task, before the last GoTo
    assert transfer.on_transfer_ack(TransferAck(auction_id=ann.auction_id, round=2, robot="r2", ok=True)) == ()
    status = TaskStatus(task_id="s1-0001", state="underway", station="s1", robot="r2", round=2, done_subtasks=3)
    assert transfer.on_status(status, "robot", "r2") == (Carry(None), HandedOver(), Release("transferred to r2"))
    assert transfer.round is None and transfer.transfers == 1


def test_a_round_nobody_takes_fails_with_a_help_reason_and_waits_before_the_next(r1_and_r2):
    r1, heard = r1_and_r2
    facts = _facts(r1)
    facts.assignment = Assignment("s1-0001/r1", 1, "s1", "station", "s1", _task(done=1), accepted_at=0.0)
    transfer = Transfer(facts, r1)
    assert transfer.tick().status == RUNNING
    facts.now = 12.5  # past the 2 s bid window without a bid
    failed = transfer.tick()
    assert failed.status == FAILURE and len(failed.decisions) == 1
    why = failed.decisions[0]
    assert isinstance(why, NeedHelp) and why.reason == HelpReason.TRANSFER_FAILED and "no answer" in why.text
    facts.now = 13.0
    assert transfer.tick().decisions == (why,)  # within retry_s: no new round, the same reason
    facts.now = 18.0
    assert transfer.tick().status == RUNNING
    anns = wait_for(lambda: len(heard.of(AuctionAnnouncement)) == 2 and heard.of(AuctionAnnouncement), what="round 3")
    assert [a.round for a in anns] == [2, 3]


def test_the_bidder_commits_to_its_best_award_and_declines_a_second_of_the_same_step(make_node):
    r1, station = make_node("robot", "r1"), make_node("station", "s1")
    k = station.keys
    station.subscribe([k.any_speaker(keys.BID, subject="s1"), k.any_speaker(keys.AWARD_ACK, subject="s1")])
    heard = Heard(station)
    hello = AwardAck(auction_id="hello/r1", round=1, robot="r1", accept=False)
    heard.linked(r1, keys.AWARD_ACK, hello, subject="s1")
    facts = _facts(r1, x=2.0, y=5.0, battery=80.0)
    planner = Planner(GridMap(np.zeros((100, 300), dtype=bool), 0.1), robot_radius=0.2, margin=0.05,
                      stations={"s1": (1.0, 5.0)})  # fmt: skip
    cid = RobotCID(planner)
    keep_alives = []
    bidder = Bidder(facts, cid, r1, speed=lambda: 0.4, route_leg=lambda: ([facts.position()], None),
                    keep_alive=lambda: keep_alives.append(facts.now))  # fmt: skip
    try:
        near, far = _task("s1-0001", (4.0, 5.0), (8.0, 5.0)), _task("s1-0002", (20.0, 5.0), (26.0, 5.0))
        for task in (far, near):
            ann = AuctionAnnouncement(auction_id=f"{task.header.id}/r1", round=1, auctioneer="s1", task=task.header,
                                      deadline=30.0, t=10.0)  # fmt: skip
            bidder.on_announce(ann, "station")
        assert bidder.negotiate().decisions == ()
        bids = wait_for(lambda: len(heard.of(Bid)) == 2 and heard.of(Bid), what="two bids")
        assert {b.auction_id for b in bids} == {"s1-0001/r1", "s1-0002/r1"} and all(b.kind == BidKind.BID for b in bids)
        assert keep_alives == [10.0, 10.0]  # one chance for a Keep-alive per bid sent
        for task in (far, near):  # both awarded in one step, the worse one first
            bidder.on_award(Award(auction_id=f"{task.header.id}/r1", round=1, task_id=task.header.id, robot="r1",
                                  auctioneer="s1", task=task, t=10.0))  # fmt: skip
        outcome = bidder.negotiate()
        assert outcome.status == SUCCESS and len(outcome.decisions) == 1
        won = outcome.decisions[0]
        assert isinstance(won, Commit) and won.assignment.auction_id == "s1-0001/r1" and won.assignment.task == near
        assert facts.assignment is None, "the bidder decides; the agent applies"
        acks = wait_for(lambda: len(heard.of(AwardAck)) == 2 and heard.of(AwardAck), what="two acknowledgements")
        by_id = {a.auction_id: a for a in acks}
        assert by_id["s1-0001/r1"].accept
        assert not by_id["s1-0002/r1"].accept and "already committed to s1-0001" in by_id["s1-0002/r1"].reason
    finally:
        cid.close()
