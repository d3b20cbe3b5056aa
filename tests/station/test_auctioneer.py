"""The pure auctioneer, in-process: events in, effects out, simulated time only."""

from __future__ import annotations

import itertools
import math

from protocol.messages import (
    AuctionAnnouncement,
    AwardAck,
    Bid,
    BidKind,
    GoTo,
    Point,
    Pose,
    Task,
    TaskHeader,
    TaskProgress,
    TaskState,
    TaskStatus,
)
from station.auctioneer import Auctioneer
from station.records import TaskEntry
from station.rounds import Announce, AuctionConfig, Changed, Publish, SendAward

CFG = AuctionConfig(bid_window_s=2.0, award_retry_s=0.5, award_attempts=3, backoff_base_s=1.0, backoff_max_s=8.0)


def entry(n: int, priority: int = 0, body=None) -> TaskEntry:
    header = TaskHeader(
        id=f"s1-{n:04d}", auctioneer="s1", start=Point(x=0, y=0), goal=Point(x=5, y=5), priority=priority
    )
    body = body if body is not None else [GoTo(x=0, y=0), GoTo(x=5, y=5)]
    return TaskEntry(task=Task(header=header, body=body), seq=n)


def bid(task: str, rnd: int, robot: str, value: float, t: float = 0.0, kind=BidKind.BID) -> Bid:
    return Bid(auction_id=f"{task}/r{rnd}", round=rnd, robot=robot, kind=kind, value=value,
               pose=Pose(x=0, y=0), battery_pct=80, t=t)  # fmt: skip


def ack(task: str, rnd: int, robot: str, accept: bool = True) -> AwardAck:
    return AwardAck(auction_id=f"{task}/r{rnd}", round=rnd, robot=robot, accept=accept)


def auctioneer(robots=("r1", "r2", "r3"), cfg=CFG, t=0.0) -> Auctioneer:
    a = Auctioneer("s1", cfg)
    for r in robots:
        a.robot_alive(r)
    a.clock(t)
    return a


def of(effects, kind):
    return [e for e in effects if isinstance(e, kind)]


def announced(robots=("r1", "r2", "r3"), *entries: TaskEntry) -> Auctioneer:
    """An auctioneer (t = 0) with ``entries`` (task 1 unless given) submitted and their announcements taken."""
    a = auctioneer(robots)
    for e in entries or (entry(1),):
        a.submitted(e)
    a.take()
    return a


def bids(a: Auctioneer, task: str, rnd: int, **values: float) -> None:
    """Bids for round ``rnd`` of ``task``, in the order given (robot=value)."""
    for robot, value in values.items():
        a.bid(bid(task, rnd, robot, value))


def test_lowest_finite_bid_wins_and_ties_go_to_lower_id():
    a = auctioneer(("r1", "r2", "r3", "r4"))
    a.submitted(entry(1))
    (ann,) = of(a.take(), Announce)
    assert ann.msg.auction_id == "s1-0001/r1" and ann.msg.deadline == 2.0
    a.bid(bid("s1-0001", 1, "r3", 4.0))
    a.bid(bid("s1-0001", 1, "r4", 9.0))
    a.bid(bid("s1-0001", 1, "r2", 4.0))
    assert not of(a.take(), SendAward), "r1 has not answered: the round stays open"
    a.bid(bid("s1-0001", 1, "r1", math.inf, kind=BidKind.CANNOT))
    (award,) = of(a.take(), SendAward)
    assert (award.msg.robot, award.msg.value, award.msg.round) == ("r2", 4.0, 1)
    a.ack(ack("s1-0001", 1, "r2"))
    changed = of(a.take(), Changed)
    assert changed[-1].status.state == TaskState.ASSIGNED and changed[-1].status.robot == "r2"


def test_early_close_does_not_wait_for_the_deadline():
    a = announced(("r1", "r2"))
    bids(a, "s1-0001", 1, r1=2.0, r2=1.0)
    assert a.now == 0.0 and of(a.take(), SendAward)[0].msg.robot == "r2"


def test_deadline_closes_with_the_bids_it_has_and_late_bids_are_ignored():
    a = announced(("r1", "r2"))
    a.bid(bid("s1-0001", 1, "r2", 5.0))
    a.clock(1.9)
    assert not of(a.take(), SendAward)
    a.bid(bid("s1-0001", 1, "r1", 1.0, t=2.5))  # stamped after the deadline
    a.clock(2.0)
    (award,) = of(a.take(), SendAward)
    assert award.msg.robot == "r2"
    a.bid(bid("s1-0001", 1, "r1", 0.5, t=2.0))  # arrives after the close
    a.bid(bid("s1-0001", 7, "r1", 0.1))  # another round
    assert a.counters.late_bids == 3 and not of(a.take(), SendAward)


def test_no_finite_bid_stays_queued_with_growing_back_off():
    a = auctioneer(("r1",))
    a.submitted(entry(1))
    starts = []
    for _ in range(5):
        effects = a.take()
        (ann,) = of(effects, Announce)
        starts.append(ann.msg.t)
        a.bid(bid("s1-0001", ann.msg.round, "r1", math.inf, kind=BidKind.CANNOT))
        assert a.tasks["s1-0001"].state == TaskState.QUEUED
        t = a.tasks["s1-0001"].not_before
        a.clock(t - 0.01)
        assert not of(a.take(), Announce)
        a.clock(t)
    gaps = [b - a_ for a_, b in itertools.pairwise(starts)]
    assert gaps == [1.0, 2.0, 4.0, 8.0]  # capped at backoff_max_s next
    assert a.tasks["s1-0001"].round == 6


def test_decline_and_missing_ack_go_to_the_next_bidder():
    a = announced(("r1", "r2", "r3"))
    bids(a, "s1-0001", 1, r1=1.0, r2=2.0, r3=3.0)
    assert of(a.take(), SendAward)[0].msg.robot == "r1"
    a.ack(ack("s1-0001", 1, "r1", accept=False))
    assert of(a.take(), SendAward)[0].msg.robot == "r2"
    sent = []
    for i in range(1, 5):  # r2 never answers: 3 awards, then r3
        a.clock(0.5 * i)
        sent += [s.msg.robot for s in of(a.take(), SendAward)]
    assert sent[:3] == ["r2", "r2", "r3"] and a.counters.no_ack == 1
    a.ack(ack("s1-0001", 1, "r2", accept=True))  # too late: r3 is being awarded
    assert of(a.take(), Publish), "a late accept is answered with the authoritative status"
    a.ack(ack("s1-0001", 1, "r3"))
    assert a.tasks["s1-0001"].robot == "r3" and a.tasks["s1-0001"].state == TaskState.ASSIGNED


def test_everyone_declines_means_a_new_round():
    a = announced(("r1",))
    a.bid(bid("s1-0001", 1, "r1", 1.0))
    a.ack(ack("s1-0001", 1, "r1", accept=False))
    assert of(a.take(), Announce)[0].msg.round == 2, "the first time at once (plans change: bid again)"
    a.bid(bid("s1-0001", 2, "r1", 1.0))
    a.ack(ack("s1-0001", 2, "r1", accept=False))
    assert a.tasks["s1-0001"].state == TaskState.QUEUED, "a second time in a row backs off"
    a.clock(1.9)
    assert not of(a.take(), Announce)
    a.clock(2.0)
    assert of(a.take(), Announce)[0].msg.round == 3


def test_priority_first_then_fifo_and_one_robot_one_task():
    a = Auctioneer("s1", AuctionConfig(max_parallel=2))
    for r in ("r1", "r2"):
        a.robot_alive(r)
    for n, p in ((1, 0), (2, 5), (3, 0)):  # queued before the clock starts
        a.submitted(entry(n, priority=p))
    a.clock(0.0)
    announced = [e.msg.task.id for e in of(a.take(), Announce)]
    assert announced == ["s1-0002", "s1-0001"]  # at most 2 at once, priority first
    for task in ("s1-0002", "s1-0001"):  # r1 is best everywhere
        a.bid(bid(task, 1, "r1", 1.0))
        a.bid(bid(task, 1, "r2", 2.0))
    awards = {s.msg.task_id: s.msg.robot for s in of(a.take(), SendAward)}
    assert awards == {"s1-0002": "r1", "s1-0001": "r2"}, "never two awards to one robot at once"


def test_robot_busy_with_another_station_is_skipped_and_not_waited_for():
    a = auctioneer(("r1", "r2"))
    a.status_seen(TaskStatus(task_id="s2-0001", state=TaskState.ASSIGNED, station="s2", robot="r1"), "station", "s2")
    a.submitted(entry(1))
    a.take()
    a.bid(bid("s1-0001", 1, "r2", 5.0))  # r1 holds one task: it has room for a queued one, so it is waited for
    assert not of(a.take(), SendAward)
    a.status_seen(TaskStatus(task_id="s2-0002", state=TaskState.ASSIGNED, station="s2", robot="r1"), "station", "s2")
    a.clock(0.1)  # r1 full now (capacity 2): not waited for any more
    assert of(a.take(), SendAward)[0].msg.robot == "r2"


def test_holder_lost_requeues_the_rest_from_last_progress():
    a = announced(("r1", "r2"), entry(1, body=[GoTo(x=1, y=1), GoTo(x=2, y=2), GoTo(x=5, y=5)]))
    bids(a, "s1-0001", 1, r1=1.0, r2=2.0)
    a.ack(ack("s1-0001", 1, "r1"))
    body = [GoTo(x=1, y=1, done=True), GoTo(x=2, y=2, done=True), GoTo(x=5, y=5)]
    a.progress(TaskProgress(task_id="s1-0001", robot="r1", round=1, body=body))
    assert a.tasks["s1-0001"].state == TaskState.UNDERWAY and a.tasks["s1-0001"].done_subtasks == 2
    a.take()
    a.robot_lost("r1")  # its tasks wait for the lease and margin since its last word (t=0): protocol/lease.py
    assert not of(a.take(), Announce)
    a.clock(CFG.holder_silence_s)
    (ann,) = of(a.take(), Announce)
    assert ann.msg.round == 2 and (ann.msg.task.start.x, ann.msg.task.start.y) == (2, 2)
    a.bid(bid("s1-0001", 2, "r2", 2.0))
    a.ack(ack("s1-0001", 2, "r2"))
    a.progress(TaskProgress(task_id="s1-0001", robot="r1", round=1, body=body))  # a ghost of the old holder
    assert of(a.take(), Publish)
    a.progress(TaskProgress(task_id="s1-0001", robot="r2", round=2, state=TaskState.COMPLETED))
    assert a.tasks["s1-0001"].state == TaskState.COMPLETED and a.tasks["s1-0001"].robot == "r2"


def test_transfer_round_run_by_the_holder_is_followed():
    a = announced(("r1", "r2"))
    bids(a, "s1-0001", 1, r1=1.0, r2=1.5)
    a.ack(ack("s1-0001", 1, "r1"))
    header = a.tasks["s1-0001"].task.header
    ann = AuctionAnnouncement(auction_id="s1-0001/r2", round=2, auctioneer="r1", task=header, deadline=3.0)
    a.transfer_announced(ann, "r1")
    assert a.tasks["s1-0001"].state == TaskState.TRANSFERRING and a.tasks["s1-0001"].round == 2
    a.status_seen(
        TaskStatus(task_id="s1-0001", state=TaskState.UNDERWAY, station="s1", robot="r2", round=2), "robot", "r2"
    )
    e = a.tasks["s1-0001"]
    assert (e.state, e.robot, e.round) == (TaskState.UNDERWAY, "r2", 2)
    a.ack(ack("s1-0001", 1, "r1"))  # the old holder's round is stale now
    assert e.robot == "r2"


def test_restart_resumes_an_award_in_flight_and_reopens_a_collecting_round():
    a = announced(("r1", "r2"), entry(1), entry(2))
    bids(a, "s1-0001", 1, r1=1.0, r2=2.0)
    a.bid(bid("s1-0002", 1, "r1", 1.0))
    snapshot = [TaskEntry(**vars(e)) for e in a.tasks.values()]
    assert snapshot[0].awarding and snapshot[0].robot == "r1"
    b = Auctioneer("s1", CFG, snapshot)
    b.recover({"r1", "r2"})
    b.clock(1.0)
    effects = b.take()
    assert [s.msg.robot for s in of(effects, SendAward)] == ["r1"]
    assert [x.msg.auction_id for x in of(effects, Announce)] == ["s1-0002/r2"]
    b.ack(ack("s1-0001", 1, "r1"))
    assert b.tasks["s1-0001"].state == TaskState.ASSIGNED


def test_a_finished_task_stays_finished_whatever_arrives_late():
    a = auctioneer(("r1",))
    a.submitted(entry(1))
    a.bid(bid("s1-0001", 1, "r1", 1.0))
    a.ack(ack("s1-0001", 1, "r1"))
    a.progress(TaskProgress(task_id="s1-0001", robot="r1", round=1, state=TaskState.COMPLETED))
    a.take()
    a.ack(ack("s1-0001", 1, "r1"))  # a duplicate of an acknowledgement
    a.progress(TaskProgress(task_id="s1-0001", robot="r1", round=1, state=TaskState.UNDERWAY))
    a.robot_lost("r1")
    assert a.tasks["s1-0001"].state == TaskState.COMPLETED and not of(a.take(), Changed)


def test_rounds_closing_together_are_awarded_jointly_best_pair_first():
    a = Auctioneer("s1", AuctionConfig(max_parallel=2))
    for r in ("r1", "r2"):
        a.robot_alive(r)
    a.submitted(entry(1))
    a.submitted(entry(2))
    a.clock(0.0)
    a.take()
    # on its own, round 1 would go to r1 (1.0) and round 2 to r2 (5.0): 6.0 in all; jointly 1.1 + 0.5
    with a.batch():  # one step's inputs
        for task, r, v in (
            ("s1-0001", "r1", 1.0),
            ("s1-0001", "r2", 1.1),
            ("s1-0002", "r1", 0.5),
            ("s1-0002", "r2", 5.0),
        ):
            a.bid(bid(task, 1, r, v))
    awards = {s.msg.task_id: s.msg.robot for s in of(a.take(), SendAward)}
    assert awards == {"s1-0001": "r2", "s1-0002": "r1"}


def test_a_round_that_lost_its_bidder_is_announced_again_after_the_ack_and_stale_bids_are_not_used():
    a = Auctioneer("s1", AuctionConfig(max_parallel=2))
    a.robot_alive("r1")
    a.robot_alive("r2")  # two robots with room: two rounds at once
    a.submitted(entry(1))
    a.submitted(entry(2))
    a.clock(0.0)
    a.take()
    a.robot_lost("r2")  # both rounds now wait for r1 alone
    with a.batch():
        a.bid(bid("s1-0001", 1, "r1", 2.0))
        a.bid(bid("s1-0002", 1, "r1", 1.0))
    effects = a.take()
    assert [s.msg.task_id for s in of(effects, SendAward)] == ["s1-0002"]
    assert a.tasks["s1-0001"].state == TaskState.QUEUED and a.tasks["s1-0001"].not_before == 0.0
    a.clock(0.1)
    assert not of(a.take(), Announce), "not while r1's award is unanswered: its bid would be stale"
    a.ack(AwardAck(auction_id="s1-0002/r1", round=1, robot="r1", accept=True, t=0.1))
    (ann,) = of(a.take(), Announce)
    assert ann.msg.auction_id == "s1-0001/r2"
    a.bid(bid("s1-0001", 2, "r1", 2.0, t=0.1))  # made in the step it accepted: before the new plan
    effects = a.take()
    assert not of(effects, SendAward) and [x.msg.auction_id for x in of(effects, Announce)] == ["s1-0001/r3"]
    a.ack(AwardAck(auction_id="s1-0002/r1", round=1, robot="r1", accept=True, t=0.1))  # a repeat changes nothing
    a.clock(0.2)
    assert not of(a.take(), Announce)
    a.bid(bid("s1-0001", 3, "r1", 3.0, t=0.2))  # chained after s1-0002: r1 has room for one more
    (award,) = of(a.take(), SendAward)
    assert award.msg.robot == "r1" and award.msg.task_id == "s1-0001"
    a.ack(AwardAck(auction_id=award.msg.auction_id, round=award.msg.round, robot="r1", accept=True, t=0.2))
    assert [e.id for e in a.held_by("r1")] == ["s1-0002", "s1-0001"] and a.is_busy("r1")
    a.submitted(entry(3))
    assert not of(a.take(), Announce), "every robot is full: nothing to announce yet"
    a.progress(TaskProgress(task_id="s1-0002", robot="r1", round=1, state=TaskState.COMPLETED))
    (ann,) = of(a.take(), Announce)
    assert ann.msg.task.id == "s1-0003" and ann.msg.t == 0.2, "announced as soon as r1 has room again"
    a.robot_in_distress("r1", "s1-0001", "stuck")
    assert not a.held_by("r1") and a.tasks["s1-0001"].state in (TaskState.QUEUED, TaskState.AUCTIONING)


def test_one_task_at_a_time_with_capacity_one():
    a = Auctioneer("s1", AuctionConfig(max_parallel=2, robot_capacity=1))
    a.robot_alive("r1")
    a.submitted(entry(1))
    a.clock(0.0)
    a.take()
    a.bid(bid("s1-0001", 1, "r1", 1.0))
    a.ack(AwardAck(auction_id="s1-0001/r1", round=1, robot="r1", accept=True))
    a.submitted(entry(2))
    assert a.is_busy("r1") and not of(a.take(), Announce)


def test_distress_gives_back_both_tasks_of_a_robot():
    a = Auctioneer("s1", AuctionConfig(max_parallel=2))
    a.robot_alive("r1")
    a.robot_alive("r2")
    for n in (1, 2):
        a.submitted(entry(n))
        a.clock(0.1 * n)
        (ann,) = of(a.take(), Announce)
        a.bid(bid(ann.msg.task.id, ann.msg.round, "r1", 1.0, t=0.1 * n))
        a.bid(bid(ann.msg.task.id, ann.msg.round, "r2", 9.0, t=0.1 * n))
        a.ack(AwardAck(auction_id=ann.msg.auction_id, round=ann.msg.round, robot="r1", accept=True, t=0.1 * n))
    assert len(a.held_by("r1")) == 2
    a.robot_in_distress("r1", "s1-0001", "stuck")
    assert not a.held_by("r1")
    assert {a.tasks[t].state for t in ("s1-0001", "s1-0002")} == {TaskState.AUCTIONING}


def test_a_robot_that_joins_while_a_round_is_open_is_waited_for():
    a = announced(("r1",))
    a.robot_alive("r2")
    a.bid(bid("s1-0001", 1, "r1", 5.0))
    assert not of(a.take(), SendAward), "r2 joined after the announcement: its answer is awaited"
    a.bid(bid("s1-0001", 1, "r2", 1.0))
    assert of(a.take(), SendAward)[0].msg.robot == "r2"


def test_a_fleet_of_robots_calling_for_help_still_hears_announcements():
    a = auctioneer(("r1",))
    a.robot_in_distress("r1", None, "stuck")
    a.submitted(entry(1))
    assert len(of(a.take(), Announce)) == 1  # nobody is expected, but r1's bid would say it works again
    a.bid(bid("s1-0001", 1, "r1", 1.0))
    a.clock(2.0)
    assert of(a.take(), SendAward)[0].msg.robot == "r1"
