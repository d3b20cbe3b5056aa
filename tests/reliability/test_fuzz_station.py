"""Fuzzing a station: every key it listens on and its three queryables get bad payloads over real Zenoh.

The inputs are found by asking Zenoh which keys the running station subscribes to. Each bad payload (and
each valid message that claims another sender than its key's speaker) must be refused and counted in the
``rejected`` counters the station publishes in its ``StationInfo``; queryables answer each with an
ErrorReply. The station must stay alive, keep accepting and listing tasks afterwards, and its memory
must not keep growing from the first half of the inputs to the second.
"""

from __future__ import annotations

import pytest

from protocol import keys
from protocol.codec import encode
from protocol.keys import Keys
from protocol.messages import Clock, DockAction, DockRequest, Point, StationInfo, TaskList, TaskQuery, TaskSubmission
from station.refusals import SENDER_FIELD
from tests.conftest import btfleet_cmd, wait_for
from tests.reliability.fuzzer import PER_KEY as N
from tests.reliability.fuzzer import SPEAKER, Fuzzer, assert_settled, discover, extra, in_parts, send_valid
from tests.reliability.payloads import bad_payloads, impostors

RSS_SLACK_KB = 8_000 if N <= 1000 else 12_000
EXPECTED = {
    "robot/bid", "robot/ack", "robot/help", "robot/progress", "robot/info", "robot/dock_request",
    "robot/announce", "robot/task_status", "station/task_status", "world/clock", "world/event",
    "station/submit?", "station/tasks?", "station/help?",
}  # fmt: skip


class StationWatch:
    """Drives the station's clock (as the world would) and reads the counters in its StationInfo."""

    def __init__(self, make_node) -> None:
        self.world = make_node("world", keys.WORLD_ID)
        self.node = make_node("client", "watch")
        self.node.subscribe(self.node.keys.key(keys.STATION_INFO, "s1"))
        self.t = 0.0
        self.info: StationInfo | None = None

    def tick(self) -> None:
        self.t += 1.0
        self.world.publish(keys.CLOCK, Clock(t=self.t, step=int(self.t * 20), dt=0.05))

    def poll(self) -> StationInfo | None:
        for env in self.node.inbox.drain():
            if isinstance(getattr(env, "msg", None), StationInfo):
                self.info = env.msg
        return self.info

    def rejected(self) -> int:
        self.poll()
        return sum(self.info.rejected.values()) if self.info else 0

    def wait(self, n: int, what: str) -> None:
        def reached():
            self.tick()
            return self.rejected() >= n

        wait_for(reached, timeout=30, interval=0.05, what=what)
        assert self.rejected() == n, f"{what}: {self.info.rejected}"


@pytest.mark.e2e
@pytest.mark.timeout(3600 if N > 1000 else 300)
def test_station_refuses_every_bad_input_and_keeps_serving(
    procs, router_endpoint, fleet, raw_session, make_node, tmp_path
):
    station = procs(
        btfleet_cmd(
            "station", "--fleet", fleet, "--connect", router_endpoint, "--id", "s1", "--pose", "2,8",
            "--bounds", "0,0,20,10", "--db", str(tmp_path / "s1.db"),
        ),
        "station",
    )  # fmt: skip
    station.wait_line("station s1 ready")
    targets = discover(raw_session, Keys(fleet), "station", "s1")
    assert {t.name for t in targets} == EXPECTED
    watch = StationWatch(make_node)
    watch.wait(0, "the station's first StationInfo")
    fuzz = Fuzzer(raw_session)
    corpus = {}
    for i, t in enumerate(targets):
        bad = [p for _, p in bad_payloads(t.topic.type, N, seed=100 + i)]
        field = SENDER_FIELD.get((t.role, t.topic.name))
        if field:  # valid messages that claim another sender than the key's speaker
            bad += [p for _, p in impostors(t.topic.type, field, SPEAKER, extra(N), seed=i)]
        if t.topic is keys.DOCK_REQUEST:  # a request for another station
            bad += [p for _, p in _other_station_docks(N // 10)]
        corpus[t] = bad
    expected, rss = 0, []
    for t, n in in_parts(fuzz, corpus, station.pid, rss):
        expected += n
        watch.wait(expected, f"the station to reject {n} bad inputs on {t.name}")
        assert station.alive(), station.stderr()[-3000:]
    reasons = watch.info.rejected
    assert any(k.endswith(": ProtocolError") for k in reasons) and reasons.get("bid: impersonation")
    assert reasons.get("dock_request: wrong station")
    assert_settled(rss, RSS_SLACK_KB, "station")

    # Valid messages with random contents (absurd but in-range values) must not break a handler either.
    send_valid(fuzz, targets, skip=(keys.CLOCK,))  # a random clock would only move the station's time
    watch.tick()
    wait_for(lambda: watch.poll() and watch.info.t == watch.t, timeout=10, what="a StationInfo after valid inputs")
    assert station.alive(), station.stderr()[-3000:]
    expected = watch.rejected()

    # Still serving: a valid task is accepted, listed and its clock followed.
    client = make_node("client", "probe")
    sub = TaskSubmission(start=Point(x=3, y=3), goal=Point(x=10, y=5), client_ref="probe-1")
    reply = wait_for(lambda: client.query(keys.SUBMIT, "s1", sub, timeout=3.0), what="a submit answer")[0]
    assert reply.ok, reply
    listed = client.query(keys.TASKS, "s1", TaskQuery(task_id=reply.task_id))
    assert isinstance(listed[0], TaskList) and [r.task.header.id for r in listed[0].tasks] == [reply.task_id]
    watch.tick()
    wait_for(lambda: watch.poll() and watch.info.t == watch.t, timeout=10, what="a StationInfo at the new tick")
    assert watch.rejected() == expected, "a valid input was rejected"
    err = station.stderr()
    assert "Traceback" not in err and "failed to handle" not in err, err[-3000:]
    assert station.stop() == 0
    print(f"station fuzz: {sum(map(len, corpus.values()))} inputs on {len(corpus)} keys, RSS {rss} KiB")


def _other_station_docks(n: int):
    return [("wrong_station", encode(DockRequest(robot=SPEAKER, station=f"s{i + 2}", action=DockAction.RESERVE)))
            for i in range(n)]  # fmt: skip
