"""The station's auctions over real Zenoh with scripted bidders: the real StationServer on a thread."""

from __future__ import annotations

import math
from collections import Counter

import pytest

from protocol.loss import loss_filter
from protocol.messages import TaskState
from station.store import read_events
from tests.station.helpers import ClockPublisher, InProcessStation, records, submission, submit, wait_until
from tests.station.peers.bidder import Bidder


@pytest.fixture
def world(router_endpoint, fleet, make_node, tmp_path):
    """A test clock, a client node, and factories for stations and bidders; all closed at the end."""
    clock = ClockPublisher(router_endpoint, fleet).start()
    stations: list[InProcessStation] = []
    bidders: list[Bidder] = []

    class World:
        client = make_node("client", "tester")

        @staticmethod
        def station(id_: str = "s1", **cfg) -> InProcessStation:
            st = InProcessStation(router_endpoint, fleet, tmp_path / f"{id_}.db", id_, **cfg)
            stations.append(st)
            return st

        @staticmethod
        def bidder(robot: str, value=1.0, **kw) -> Bidder:
            b = Bidder(make_node("robot", robot), value=value, **kw).start()
            bidders.append(b)
            return b

        db = tmp_path

    yield World
    for b in bidders:
        b.stop()
    for st in stations:
        st.close()
    clock.close()


def _all(client, station="*", state=TaskState.COMPLETED, n=1):
    return lambda: (r := records(client, station)) and len(r) >= n and all(x.state == state for x in r.values()) and r


def test_lowest_bid_wins_task_is_committed_first_and_finished(world):
    bidders = [world.bidder("r1", 3.0), world.bidder("r2", 1.0), world.bidder("r3", 2.0)]
    world.station()
    reply = submit(world.client, "s1", submission())
    assert reply.ok and reply.task_id == "s1-0001"
    done = wait_until(_all(world.client), 10, "the task completed")
    assert done["s1-0001"].robot == "r2" and done["s1-0001"].round == 1
    assert [b.accepted for b in bidders] == [[], ["s1-0001/r1"], []]
    states = [e.state for e in read_events(world.db / "s1.db", "s1-0001")]
    assert states[:4] == ["queued", "auctioning", "auctioning", "assigned"] and states[-1] == "completed"


def test_tie_goes_to_the_lower_robot_id(world):
    b9, b2 = world.bidder("r9", 2.0), world.bidder("r2", 2.0)
    world.station()
    submit(world.client, "s1", submission())
    wait_until(lambda: b2.accepted, 5, "an award")
    assert b2.accepted == ["s1-0001/r1"] and b9.accepted == []


def test_early_close_once_every_live_robot_answered(world):
    from station.rounds import AuctionConfig

    b1, _ = world.bidder("r1", 1.0), world.bidder("r2", 2.0)
    world.station(auction=AuctionConfig(bid_window_s=600.0))  # a window nobody waits out
    submit(world.client, "s1", submission())
    wait_until(lambda: b1.accepted, 5, "an award well before the 600 s window")
    assert b1.awards[0].t < 5.0, f"awarded at sim t={b1.awards[0].t}, not closed early"


def test_late_bids_are_ignored(world):
    late = world.bidder("r1", 0.1, bid_t=1e6)  # stamped after any deadline
    ontime = world.bidder("r2", 5.0)
    world.station()
    submit(world.client, "s1", submission())
    wait_until(lambda: ontime.accepted, 5, "the on-time bidder's award")
    assert late.awards == []


def test_no_finite_bid_keeps_the_task_queued_with_back_off(world):
    world.bidder("r1", math.inf)
    world.station()
    submit(world.client, "s1", submission())
    wait_until(lambda: (r := records(world.client)) and r["s1-0001"].round >= 4, 10, "four rounds")
    events = read_events(world.db / "s1.db", "s1-0001")
    backoffs = [float(e.reason.rsplit("back-off ", 1)[1].split(" s")[0]) for e in events if "back-off" in e.reason]
    assert backoffs[:3] == [0.5, 1.0, 2.0]
    assert records(world.client)["s1-0001"].state in (TaskState.QUEUED, TaskState.AUCTIONING)
    late_comer = world.bidder("r2", 4.0)
    wait_until(_all(world.client), 15, "the task completed once a robot can do it")
    assert late_comer.completed == ["s1-0001"]


def test_decline_and_missing_ack_move_to_the_next_bidder(world):
    decliner = world.bidder("r1", 1.0, decline=True)
    mute = world.bidder("r2", 2.0, ack=False)
    taker = world.bidder("r3", 3.0)
    world.station()
    submit(world.client, "s1", submission())
    wait_until(_all(world.client), 15, "the task completed")
    assert decliner.declined == ["s1-0001/r1"] and taker.completed == ["s1-0001"]
    assert len(mute.awards) == 8, "the award was re-sent award_attempts times to the silent robot"
    reasons = " | ".join(e.reason for e in read_events(world.db / "s1.db", "s1-0001"))
    assert "r1 declined round 1" in reasons and "no acknowledgement from r2" in reasons


def test_twenty_percent_loss_still_assigns_every_task_exactly_once(world):
    bidders = [world.bidder(f"r{i}", 1.0 + i) for i in range(1, 6)]
    for b in bidders:
        b.node.send_filter = loss_filter(0.2, seed=f"7/{b.id}")
        b.step_s = 0.1
    st = world.station()
    st.server.node.send_filter = loss_filter(0.2, seed="7/s1")
    ids = [submit(world.client, "s1", submission(goal=(i, i))).task_id for i in range(8)]
    done = wait_until(_all(world.client, n=8), 30, "all 8 tasks completed under 20 % loss")
    completers = Counter(t for b in bidders for t in b.completed)
    assert sorted(completers) == sorted(ids) and set(completers.values()) == {1}
    accepts = Counter(a.split("/")[0] for b in bidders for a in b.accepted)
    assert accepts == Counter(ids), f"a task was accepted more than once: {accepts}"
    assert all(done[i].robot in {b.id for b in bidders} for i in ids)


def test_two_stations_share_robots_without_a_double_assignment(world):
    bidders = [world.bidder(f"r{i}", float(i), step_s=0.3) for i in range(1, 4)]
    world.station("s1")
    world.station("s2")
    ids = [submit(world.client, s, submission(goal=(i, 1))).task_id for i in range(3) for s in ("s1", "s2")]
    wait_until(_all(world.client, n=6), 30, "all 6 tasks of both stations completed")
    completers = Counter(t for b in bidders for t in b.completed)
    assert sorted(completers) == sorted(ids) and set(completers.values()) == {1}
    accepts = Counter(a.split("/")[0] for b in bidders for a in b.accepted)
    assert accepts == Counter(ids), f"double assignment: {accepts}"
    # Each robot worked its tasks one after another: its accepts and completions alternate.
    for b in bidders:
        assert [a.split("/")[0] for a in b.accepted] == b.completed


def test_bad_submissions_get_clear_errors_and_change_nothing(world):
    world.station()
    cases = [
        (submission(goal=(50, 0)), "goal", "outside the map"),
        (submission(start=(-30, 0)), "start", "outside the map"),
        (submission(requirements=["lift", "lift"]), "requirements", "twice"),
    ]
    for sub, field, text in cases:
        reply = submit(world.client, "s1", sub)
        assert not reply.ok and reply.field == field and text in reply.error, reply
    # A malformed payload: the schema's capability syntax is checked before anything else.
    key = world.client.keys.key(__import__("protocol").keys.SUBMIT, "s1")
    raw = __import__("msgspec").msgpack.encode({"start": {"x": 0, "y": 0}, "goal": {"x": 1, "y": 1},
                                                "requirements": ["Lift!"]})  # fmt: skip
    (answer,) = list(world.client.session.get(key, payload=raw, timeout=3))
    text = answer.ok.payload.to_bytes().decode("latin-1")
    assert "requirements" in text and "TaskSubmission" in text
    assert records(world.client) == {}
    assert read_events(world.db / "s1.db") == []
    assert submit(world.client, "s1", submission()).task_id == "s1-0001", "refusals used no id"


def test_retried_submission_with_the_same_client_ref_is_accepted_once(world):
    world.station()
    first = submit(world.client, "s1", submission(client_ref="job-42"))
    again = submit(world.client, "s1", submission(client_ref="job-42"))
    assert first.task_id == again.task_id == "s1-0001" and len(records(world.client)) == 1
