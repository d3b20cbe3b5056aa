"""Charging docks, help calls, lockstep and the world's map, against the real StationServer over Zenoh."""

from __future__ import annotations

import msgspec
import pytest

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.messages import (
    Clock,
    ClockMode,
    DockAction,
    DockGrant,
    DockRequest,
    DockReservation,
    HelpCall,
    HelpList,
    HelpQuery,
    HelpReason,
    MapInfo,
    OccupancyGrid,
    Point,
    Pose,
    StationInfo,
    StationSite,
    StepDone,
    TaskState,
)
from protocol.transport import Envelope
from tests.station.helpers import ClockPublisher, InProcessStation, records, submission, submit, wait_until
from tests.station.peers.bidder import Bidder


@pytest.fixture
def clock(router_endpoint, fleet):
    c = ClockPublisher(router_endpoint, fleet).start()
    yield c
    c.close()


@pytest.fixture
def station(router_endpoint, fleet, tmp_path):
    made = []

    def make(**cfg):
        st = InProcessStation(router_endpoint, fleet, tmp_path / "s1.db", **cfg)
        made.append(st)
        return st

    yield make
    for st in made:
        st.close()


def _answers(node, kind):
    return [e.msg for e in node.inbox.drain() if isinstance(e, Envelope) and isinstance(e.msg, kind)]


def test_docks_are_granted_queued_released_and_freed_on_death(clock, station, make_node):
    station(docks=2)
    watcher = make_node("client", "watch")
    watcher.subscribe([watcher.keys.any_speaker(keys.DOCK, role="station"), watcher.keys.key(keys.STATION_INFO, "s1")])
    robots = {r: make_node("robot", r) for r in ("r1", "r2", "r3")}
    for r in robots.values():
        r.declare_alive()
    got: dict[str, DockReservation] = {}

    def ask(robot, action=DockAction.RESERVE):
        def answered():
            robots[robot].publish(keys.DOCK_REQUEST, DockRequest(robot=robot, station="s1", action=action),
                                  subject="s1")  # fmt: skip
            got.update({m.robot: m for m in _answers(watcher, DockReservation)})
            return got.get(robot) if got.get(robot) and (got[robot].status == DockGrant.RELEASED) == (
                action == DockAction.RELEASE) else None  # fmt: skip

        return wait_until(answered, 5, f"the station's answer to {robot}")

    assert (ask("r1").status, ask("r1").dock) == (DockGrant.GRANTED, 0), "asking twice gives the same dock"
    assert (ask("r2").status, ask("r2").dock) == (DockGrant.GRANTED, 1)
    third = ask("r3")
    assert (third.status, third.queue_position) == (DockGrant.QUEUED, 1)
    got.clear()
    assert ask("r1", DockAction.RELEASE).status == DockGrant.RELEASED
    wait_until(lambda: got.update({m.robot: m for m in _answers(watcher, DockReservation)}) or
               (got.get("r3") and got["r3"].status == DockGrant.GRANTED), 5, "r3 promoted")  # fmt: skip
    assert got["r3"].dock == 0
    robots["r2"].close()  # death frees its dock

    def free_docks():
        infos = _answers(watcher, StationInfo)
        return infos and infos[-1].docks_free == 1

    wait_until(free_docks, 5, "r2's dock freed after its liveliness vanished")


def test_help_call_is_recorded_and_the_callers_task_reassigned(clock, station, make_node):
    station()
    caller = Bidder(make_node("robot", "r1"), value=1.0, step_s=50.0).start()
    helper = Bidder(make_node("robot", "r2"), value=9.0, step_s=0.1).start()
    client = make_node("client", "c")
    try:
        submit(client, "s1", submission())
        wait_until(lambda: records(client)["s1-0001"].robot == "r1", 5, "r1 holding the task")
        call = HelpCall(
            robot="r1", pose=Pose(x=2.5, y=1.5), reason=HelpReason.IMMOBILE, text="wheel", task_id="s1-0001"
        )
        caller.silent = True  # a robot calling for help does nothing else (seed 3.2.1)
        for seq in range(3):
            caller.node.publish(keys.HELP, msgspec.structs.replace(call, seq=seq))
        done = wait_until(lambda: (r := records(client)["s1-0001"]).state == TaskState.COMPLETED and r, 10,
                          "the task finished by r2")  # fmt: skip
        assert (done.robot, done.round) == ("r2", 2) and caller.dropped == ["s1-0001/r1"]
        (hl,) = [a for a in client.query(keys.HELP_LIST, "*", HelpQuery(), timeout=2) if isinstance(a, HelpList)]
        (rec,) = hl.calls
        assert (rec.robot, rec.reason, rec.x, rec.y, rec.task_id, rec.text) == ("r1", "immobile", 2.5, 1.5,
                                                                               "s1-0001", "wheel")  # fmt: skip
        assert rec.count == 3 and not rec.resolved
    finally:
        caller.stop()
        helper.stop()


def test_lockstep_clock_gets_step_done_after_each_step(station, make_node):
    station()
    world = make_node("world", WORLD_ID)
    world.subscribe(world.keys.key(keys.STEP_DONE, "s1", role="station"))

    def stepped():
        world.publish(keys.CLOCK, Clock(t=0.1, step=7, dt=0.1, mode=ClockMode.LOCKSTEP))
        return [m for m in _answers(world, StepDone) if m.step == 7]

    (done, *_) = wait_until(stepped, 5, "StepDone for step 7")
    assert (done.participant, done.role) == ("s1", "station")


def test_without_bounds_the_station_checks_tasks_against_the_worlds_map(clock, station, make_node):
    world = make_node("world", WORLD_ID)
    world.serve(keys.MAP)
    cells = bytearray(10 * 10)
    cells[3 * 10 + 4] = 100  # the cell at x 4..5, y 3..4 is a wall
    grid = OccupancyGrid(
        info=MapInfo(name="tiny", resolution=1.0, width=10, height=10, origin=Pose(x=0, y=0)),
        data=bytes(cells),
        stations=[StationSite(id="s1", pose=Pose(x=1, y=1), docks=[Point(x=1, y=2), Point(x=2, y=2)])],
    )
    station(bounds=None)
    client = make_node("client", "c")

    def serve_map():
        for e in world.inbox.drain():
            if isinstance(e, Envelope) and e.query is not None:
                world.reply(e, grid)
        reply = submit(client, "s1", submission(start=(1, 1), goal=(4.5, 3.5)))
        return reply if "world's map has not answered" not in reply.error else None

    wall = wait_until(serve_map, 10, "the station to learn the map")
    assert not wall.ok and wall.field == "goal" and "occupied cell of map 'tiny'" in wall.error
    outside = submit(client, "s1", submission(start=(1, 1), goal=(12, 3)))
    assert not outside.ok and "outside the map (x 0..10, y 0..10)" in outside.error
    assert submit(client, "s1", submission(start=(1, 1), goal=(8, 8))).task_id == "s1-0001"
