"""The bidder's hold-back (``HOLD_S``, 0.5 s) survives the step's ``flush``: an award held back by NegotiateTask
while a round the robot bid better for is open is neither declined in the same tick ("not negotiating now")
nor lost; it is taken once the hold ran out. Real Zenoh nodes, a real CID; no agent."""

from __future__ import annotations

import numpy as np

from protocol import keys
from protocol.messages import AuctionAnnouncement, Award, AwardAck, Bid
from robot_agent.bidder import Bidder
from robot_agent.decisions import Commit
from robot_agent.planning import GridMap, Planner
from robot_agent.robot_cid import RobotCID
from tests.conftest import wait_for
from tests.robot_agent.test_skills import Heard, _facts, _task


def test_an_award_held_back_is_not_declined_by_the_same_ticks_flush(make_node):
    r1, station = make_node("robot", "r1"), make_node("station", "s1")
    k = station.keys
    station.subscribe([k.any_speaker(keys.BID, subject="s1"), k.any_speaker(keys.AWARD_ACK, subject="s1")])
    heard = Heard(station)
    heard.linked(r1, keys.AWARD_ACK, AwardAck(auction_id="hello/r1", round=1, robot="r1", accept=False), "s1")
    facts = _facts(r1, x=2.0, y=5.0, battery=80.0)
    planner = Planner(GridMap(np.zeros((100, 300), dtype=bool), 0.1), robot_radius=0.2, margin=0.05,
                      stations={"s1": (1.0, 5.0)})  # fmt: skip
    cid = RobotCID(planner)
    bidder = Bidder(facts, cid, r1, speed=lambda: 0.4, route_leg=lambda: ([facts.position()], None),
                    keep_alive=lambda: None)  # fmt: skip
    try:
        near, far = _task("s1-0001", (4.0, 5.0), (8.0, 5.0)), _task("s1-0002", (20.0, 5.0), (26.0, 5.0))
        for task in (far, near):
            bidder.on_announce(AuctionAnnouncement(auction_id=f"{task.header.id}/r1", round=1, auctioneer="s1",
                                                   task=task.header, deadline=12.0, t=10.0), "station")  # fmt: skip
        bidder.negotiate()
        bidder.flush("not negotiating now")
        wait_for(lambda: len(heard.of(Bid)) == 2, what="two bids")
        # The far task is awarded first, while the near one's round is still open: held back.
        facts.now, facts.tick_no = 10.4, 2
        bidder.on_award(Award(auction_id="s1-0002/r1", round=1, task_id="s1-0002", robot="r1", auctioneer="s1",
                              task=far, t=10.4))  # fmt: skip
        assert bidder.negotiate().decisions == ()
        assert bidder.flush("not negotiating now").decisions == ()  # the tick's flush leaves it alone
        assert bidder.decided == {} and [a.auction_id for a in bidder.awards] == ["s1-0002/r1"]
        # Still held on the next tick; after hold_s it is taken (the near round never awarded it).
        facts.now, facts.tick_no = 10.6, 3
        assert bidder.negotiate().decisions == ()
        facts.now, facts.tick_no = 11.0, 4
        won = bidder.negotiate().decisions
        assert len(won) == 1 and isinstance(won[0], Commit) and won[0].assignment.auction_id == "s1-0002/r1"
        acks = wait_for(lambda: heard.of(AwardAck), what="the acknowledgement")
        assert [(a.auction_id, a.accept) for a in acks] == [("s1-0002/r1", True)]
    finally:
        cid.close()
