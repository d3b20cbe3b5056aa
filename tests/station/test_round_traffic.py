"""The auctioneer's traffic rules (issue 17): no re-send inside a lockstep round trip, no more rounds at once
than this station's share of the robots with room, and no award to a robot another station is awarding
while another bidder is left. The pure auctioneer, in-process, simulated time only."""

from __future__ import annotations

from protocol.messages import AwardAck, Bid, BidKind, GoTo, Point, Pose, Task, TaskHeader, TaskState, TaskStatus
from station.auctioneer import Auctioneer
from station.ledger import OFFER_TTL_S
from station.records import TaskEntry
from station.rounds import Announce, AuctionConfig, SendAward


def entry(n: int) -> TaskEntry:
    header = TaskHeader(id=f"s1-{n:04d}", auctioneer="s1", start=Point(x=0, y=0), goal=Point(x=5, y=5))
    return TaskEntry(task=Task(header=header, body=[GoTo(x=0, y=0), GoTo(x=5, y=5)]), seq=n)


def bid(task: str, robot: str, value: float, t: float = 0.0, kind: BidKind = BidKind.BID) -> Bid:
    return Bid(auction_id=f"{task}/r1", round=1, robot=robot, kind=kind, value=value, pose=Pose(x=0, y=0),
               battery_pct=80, t=t)  # fmt: skip


def of(effects, kind):
    return [e for e in effects if isinstance(e, kind)]


def start(robots, tasks: int, cfg: AuctionConfig | None = None, lag: float = 0.0) -> Auctioneer:
    a = Auctioneer("s1", cfg or AuctionConfig())
    a.lag = lag
    for r in robots:
        a.robot_alive(r)
    for n in range(1, tasks + 1):
        a.submitted(entry(n))
    return a


def other_station(task: str, state: TaskState, robot: str | None = None) -> TaskStatus:
    return TaskStatus(task_id=task, state=state, station="s2", robot=robot, round=1)


def test_an_announcement_is_not_re_sent_inside_the_lockstep_round_trip():
    a = start(("r1", "r2"), 1, lag=0.4)  # 0.2 s steps: a robot answers 0.4 s after, we hear it 0.4 s later
    a.clock(0.2)
    assert len(of(a.take(), Announce)) == 1
    for t in (0.4, 0.6, 0.8, 1.0):  # the 0.5 s retry would fire at 0.8, while both answers are on the way
        a.clock(t)
        assert not of(a.take(), Announce), t
    a.bid(bid("s1-0001", "r1", 3.0, t=0.6))  # r2's answer was lost
    a.clock(1.2)
    assert len(of(a.take(), Announce)) == 1, "re-sent one step after the round trip"


def test_an_award_is_not_re_sent_inside_the_lockstep_round_trip():
    a = start(("r1",), 1, lag=0.4)
    a.clock(0.2)
    a.clock(1.0)
    a.take()
    a.bid(bid("s1-0001", "r1", 3.0, t=0.6))
    assert len(of(a.take(), SendAward)) == 1
    for t in (1.2, 1.4, 1.6, 1.8):
        a.clock(t)
        assert not of(a.take(), SendAward), t
    a.clock(2.0)
    assert len(of(a.take(), SendAward)) == 1


def test_no_more_rounds_at_once_than_robots_with_room():
    a = start(("r1", "r2"), 5)
    a.clock(0.0)
    assert [x.msg.task.id for x in of(a.take(), Announce)] == ["s1-0001", "s1-0002"]
    a.robot_alive("r3")  # a third robot with room: a third round
    assert [x.msg.task.id for x in of(a.take(), Announce)] == ["s1-0003"]


def test_stations_with_tasks_waiting_share_the_robots_with_room():
    a = start(("r1", "r2", "r3", "r4"), 5)
    a.status_seen(other_station("s2-0001", TaskState.AUCTIONING), "station", "s2")
    assert a.stations_waiting() == 2
    a.clock(0.0)
    assert len(of(a.take(), Announce)) == 2, "half of the four robots"
    a.status_seen(other_station("s2-0001", TaskState.ASSIGNED, "r4"), "station", "s2")
    assert a.stations_waiting() == 1
    a.status_seen(other_station("s2-0002", TaskState.QUEUED), "station", "r1")  # not the owner speaking
    assert a.stations_waiting() == 1


def test_a_robot_another_station_is_awarding_is_passed_over_while_another_bidder_is_left():
    a = start(("r1", "r2"), 1)
    a.clock(0.0)
    a.take()
    a.status_seen(other_station("s2-0001", TaskState.AUCTIONING, "r1"), "station", "s2")
    assert a.offered_elsewhere("r1") and not a.offered_elsewhere("r2")
    with a.batch():
        a.bid(bid("s1-0001", "r1", 1.0))
        a.bid(bid("s1-0001", "r2", 2.0))
    (award,) = of(a.take(), SendAward)
    assert award.msg.robot == "r2"
    a.ack(AwardAck(auction_id="s1-0001/r1", round=1, robot="r2", accept=False, reason="no"))
    (award,) = of(a.take(), SendAward)
    assert award.msg.robot == "r1", "the only bidder left: awarded all the same"


def test_the_offer_ends_with_the_owners_next_status_or_its_ttl():
    a = start(("r1",), 0)
    a.clock(0.0)
    a.status_seen(other_station("s2-0001", TaskState.AUCTIONING, "r1"), "station", "s2")
    a.status_seen(other_station("s2-0001", TaskState.AUCTIONING, "r2"), "station", "s2")  # r1 declined it
    assert not a.offered_elsewhere("r1") and a.offered_elsewhere("r2")
    a.clock(OFFER_TTL_S + 0.1)
    assert not a.offered_elsewhere("r2")


def test_a_joint_close_takes_robots_awarded_elsewhere_last():
    a = start(("r1", "r2", "r3"), 2)
    a.clock(0.0)
    a.take()
    a.status_seen(other_station("s2-0001", TaskState.AUCTIONING, "r1"), "station", "s2")
    with a.batch():
        for task, robot, v in (("s1-0001", "r1", 1.0), ("s1-0001", "r2", 2.0), ("s1-0002", "r1", 1.0)):
            a.bid(bid(task, robot, v))
        a.bid(bid("s1-0002", "r2", float("inf"), kind=BidKind.CANNOT))
        a.robot_lost("r3")
    awards = {x.msg.task_id: x.msg.robot for x in of(a.take(), SendAward)}
    assert awards == {"s1-0001": "r2", "s1-0002": "r1"}, "r1 only where nobody else bid"
    assert a.tasks["s1-0002"].state == TaskState.AUCTIONING
