"""Dock queues: a full station gives waiting spots and places in line, moves robots up as docks free, re-sends a
reservation until it is acknowledged, and keeps its queue across a restart (its real SQLite store).

The last test runs the real StationServer over Zenoh: robots queued, the station stopped and started again on
the same database, and each robot hears its reservation again without asking.
"""

from __future__ import annotations

import math

import pytest

from protocol import keys
from protocol.messages import (
    DockGrant,
    DockRequest,
    DockReservation,
    MapInfo,
    OccupancyGrid,
    Point,
    Pose,
)
from protocol.transport import Envelope
from station.docks import Docks
from station.store import Store
from station.waiting import APPROACH_M, waiting_spots
from tests.station.helpers import ClockPublisher, InProcessStation, wait_until

POSE = Pose(x=3.0, y=5.0, theta=0.0)
DOCKS = [Point(x=4.5, y=3.8), Point(x=4.5, y=5.0), Point(x=4.5, y=6.2)]


def _grid() -> OccupancyGrid:
    """A 12 m x 10 m room at 0.1 m cells with a wall round it and a pillar at (1.5, 5)."""
    w, h = 120, 100
    cells = bytearray(w * h)
    for r in range(h):
        for c in range(w):
            if r in (0, h - 1) or c in (0, w - 1) or (14 <= c <= 16 and 48 <= r <= 52):
                cells[r * w + c] = 100
    return OccupancyGrid(info=MapInfo(name="room", resolution=0.1, width=w, height=h, origin=Pose(x=0, y=0)),
                         data=bytes(cells))  # fmt: skip


def _docks(state=None) -> Docks:
    d = Docks("s1", list(DOCKS), state)
    d.set_spots(waiting_spots(_grid(), POSE, DOCKS))
    return d


def _ask(docks: Docks, robot: str, t: float, acked: int = 0) -> list[DockReservation]:
    return docks.request(DockRequest(robot=robot, station="s1", acked=acked), t)


def test_waiting_spots_lie_clear_of_the_docks_approach_and_the_walls():
    spots = waiting_spots(_grid(), POSE, DOCKS)
    assert len(spots) >= 8
    for s in spots:
        assert min(math.dist((s.x, s.y), (d.x, d.y)) for d in DOCKS) > APPROACH_M + 0.25
        assert 0.5 <= s.x <= 11.5 and 0.5 <= s.y <= 9.5  # off the room's walls
        assert math.dist((s.x, s.y), (1.5, 5.0)) > 0.6  # and off the pillar
        assert not (4.0 <= s.x <= 7.0 and 3.0 <= s.y <= 7.0), "the lane in front of the docks stays free"
    assert spots == waiting_spots(_grid(), POSE, DOCKS), "the same map and pose give the same spots"
    assert len({(s.x, s.y) for s in spots}) == len(spots)


def test_a_full_station_queues_with_spots_and_moves_robots_up():
    docks = _docks()
    answers = {r: _ask(docks, r, 1.0)[0] for r in ("r1", "r2", "r3", "r4", "r5")}
    assert [answers[r].status for r in ("r1", "r2", "r3")] == [DockGrant.GRANTED] * 3
    assert {answers[r].dock for r in ("r1", "r2", "r3")} == {0, 1, 2}
    q4, q5 = answers["r4"], answers["r5"]
    assert (q4.status, q4.queue_position, q5.status, q5.queue_position) == (DockGrant.QUEUED, 1, DockGrant.QUEUED, 2)
    assert q4.wait_at is not None and q5.wait_at is not None and q4.wait_at != q5.wait_at
    assert q4.approach == DOCKS and q4.approach_m == APPROACH_M
    # A dock frees: r4 gets it, r5 moves up to place 1 and keeps its spot.
    out = docks.request(DockRequest(robot="r2", station="s1", action="release"), 5.0)
    by = {m.robot: m for m in out}
    assert by["r2"].status == DockGrant.RELEASED
    assert (by["r4"].status, by["r4"].dock, by["r4"].position) == (DockGrant.GRANTED, 1, DOCKS[1])
    assert (by["r5"].status, by["r5"].queue_position, by["r5"].wait_at) == (DockGrant.QUEUED, 1, q5.wait_at)
    assert by["r5"].rseq > q5.rseq


def test_a_queue_longer_than_the_spots_is_denied():
    docks = Docks("s1", list(DOCKS))
    docks.set_spots(waiting_spots(_grid(), POSE, DOCKS, count=2))
    statuses = [_ask(docks, f"r{i}", 1.0)[0].status for i in range(1, 7)]
    assert statuses == [DockGrant.GRANTED] * 3 + [DockGrant.QUEUED] * 2 + [DockGrant.DENIED]


def test_a_lost_reservation_is_re_sent_until_acknowledged():
    docks = _docks()
    for r in ("r1", "r2", "r3"):
        (granted,) = _ask(docks, r, 1.0)
        assert _ask(docks, r, 1.0, acked=granted.rseq) == []
    (first,) = _ask(docks, "r4", 1.0)  # suppose this answer is lost on the way
    assert docks.resend(1.5) == [], "not before resend_s"
    (again,) = docks.resend(2.0)
    assert (again.robot, again.status, again.rseq, again.wait_at) == ("r4", DockGrant.QUEUED, first.rseq, first.wait_at)
    (third,) = docks.resend(3.0)
    assert third.rseq == first.rseq
    assert _ask(docks, "r4", 3.1, acked=first.rseq) == [], "an acknowledging request needs no answer"
    assert docks.resend(10.0) == []
    # A grant pushed by a release is re-sent in the same way until it is acknowledged.
    out = docks.request(DockRequest(robot="r1", station="s1", action="release"), 11.0)
    (grant,) = [m for m in out if m.robot == "r4"]
    assert grant.status == DockGrant.GRANTED and grant.rseq > first.rseq
    assert [m.robot for m in docks.resend(12.0)] == ["r4"]
    _ask(docks, "r4", 12.1, acked=grant.rseq)
    assert docks.resend(20.0) == []


def test_a_restarted_station_keeps_its_queue_and_tells_everyone_again(tmp_path):
    store = Store(tmp_path / "s1.db", "s1")
    docks = _docks(store.docks())
    before = {r: _ask(docks, r, 1.0)[0] for r in ("r1", "r2", "r3", "r4", "r5", "r6")}
    with store.transaction():
        store.save_docks(docks.state)
    store.close()
    store = Store(tmp_path / "s1.db", "s1")
    again = _docks(store.docks())  # the restarted station: state from SQLite, spots from the same map
    store.close()
    out = {m.robot: m for m in again.resend(40.0)}
    assert set(out) == {"r1", "r2", "r3", "r4", "r5", "r6"}
    for r, old in before.items():
        new = out[r]
        assert (new.status, new.dock, new.queue_position, new.wait_at) == (old.status, old.dock, old.queue_position,
                                                                          old.wait_at)  # fmt: skip
        assert new.rseq > old.rseq, "numbers rise across the restart, so robots take the re-sent ones"


@pytest.fixture
def clock(router_endpoint, fleet):
    c = ClockPublisher(router_endpoint, fleet).start()
    yield c
    c.close()


def test_station_restart_with_robots_queued_over_zenoh(clock, router_endpoint, fleet, tmp_path, make_node):
    db = tmp_path / "s1.db"
    station = InProcessStation(router_endpoint, fleet, db, docks=1)
    robots = {r: make_node("robot", r) for r in ("r1", "r2", "r3")}
    for r, node in robots.items():
        node.subscribe([node.keys.key(keys.DOCK, "s1", subject=r, role="station")])
    heard: dict[str, list[DockReservation]] = {r: [] for r in robots}

    def listen():
        for r, node in robots.items():
            heard[r] += [e.msg for e in node.inbox.drain() if isinstance(e, Envelope)]
        return heard

    def ask_all():
        for r, node in robots.items():
            if not heard[r]:
                node.publish(keys.DOCK_REQUEST, DockRequest(robot=r, station="s1", t=clock.t), subject="s1")
        listen()
        return all(heard.values())

    try:
        wait_until(ask_all, 10, "answers to the three requests")
        first = {r: heard[r][-1] for r in robots}
        assert sorted(m.status for m in first.values()) == [DockGrant.GRANTED, DockGrant.QUEUED, DockGrant.QUEUED]
        for r, node in robots.items():  # acknowledged: the station stops re-sending
            node.publish(keys.DOCK_REQUEST, DockRequest(robot=r, station="s1", acked=first[r].rseq, t=clock.t),
                         subject="s1")  # fmt: skip
        station.close()
        for r in robots:
            heard[r] = []
        station = InProcessStation(router_endpoint, fleet, db, docks=1)

        def told_again():  # the old station's last re-sends may still arrive: the new one numbers higher
            listen()
            return all(any(m.rseq > first[r].rseq for m in heard[r]) for r in robots)

        wait_until(told_again, 15, "every robot told its reservation again after the restart")
        for r in robots:
            new = next(m for m in heard[r] if m.rseq > first[r].rseq)
            assert (new.status, new.dock, new.queue_position) == (first[r].status, first[r].dock,
                                                                  first[r].queue_position)  # fmt: skip
    finally:
        station.close()
