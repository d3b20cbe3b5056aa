"""Fuzzing a robot: every key it listens on and its tree queryable get bad payloads over real Zenoh.

The robot declares its subscriptions before it waits for the world, so its inputs are discovered while
it is alone; then a real world starts and the robot registers and runs. Each bad payload (and each valid
message that claims another sender than its key's speaker) must be refused and counted in the
``rejected`` counters of its ``RobotInfo``. Afterwards the robot must still bid on a real announcement
and serve its tree, survive valid messages with random contents without a handler error, and its memory
must not keep growing from the first half of the inputs to the second.
"""

from __future__ import annotations

import pytest

from protocol import keys
from protocol.keys import Keys
from protocol.messages import AuctionAnnouncement, Bid, BtTree, BtTreeRequest, Point, RobotInfo, TaskHeader
from robot_agent.dispatch import SPEAKER_FIELD as _SPEAKER_FIELD
from tests.conftest import btfleet_cmd, wait_for
from tests.reliability.fuzzer import PER_KEY as N
from tests.reliability.fuzzer import SPEAKER, Fuzzer, assert_settled, discover, extra, in_parts, send_valid
from tests.reliability.payloads import bad_payloads, impostors
from tests.world_server.conftest import ARENA

RSS_SLACK_KB = 10_000 if N <= 1000 else 16_000
EXPECTED = {
    "world/clock", "world/state", "station/announce", "robot/announce", "station/award", "robot/award",
    "robot/bid", "robot/ack", "robot/transfer", "robot/transfer_ack", "station/task_status", "robot/task_status",
    "station/dock", "station/info", "robot/intent", "robot/bt_tree?",
}  # fmt: skip


class RobotWatch:
    """Reads the robot's RobotInfo (its counters) and its bids."""

    def __init__(self, make_node) -> None:
        self.node = make_node("client", "watch")
        self.node.subscribe([self.node.keys.key(keys.ROBOT_INFO, "r1"), self.node.keys.key(keys.BID, "r1", "s9")])
        self.info: RobotInfo | None = None
        self.bids: list[Bid] = []

    def poll(self) -> None:
        for env in self.node.inbox.drain():
            msg = getattr(env, "msg", None)
            if isinstance(msg, RobotInfo):
                self.info = msg
            elif isinstance(msg, Bid):
                self.bids.append(msg)

    def rejected(self) -> int:
        self.poll()
        return sum(self.info.rejected.values()) if self.info else 0

    def wait(self, n: int, what: str) -> None:
        wait_for(lambda: self.rejected() >= n, timeout=30, interval=0.05, what=what)
        assert self.rejected() == n, f"{what}: {self.info.rejected}"


@pytest.mark.e2e
@pytest.mark.timeout(3600 if N > 1000 else 300)
def test_robot_refuses_every_bad_input_and_keeps_working(procs, router_endpoint, fleet, raw_session, make_node):
    common = ["--fleet", fleet, "--connect", router_endpoint]
    world = procs(btfleet_cmd("world", *common, "--map", str(ARENA), "--speed", "2"), "world")
    world.wait_line("world ready")
    # The robot asks for the map before it subscribes, so the world runs first: what it matches alone
    # (its robot/*/* subscriber) is told apart from what the robot adds.
    by_world = {t.name for t in discover(raw_session, Keys(fleet), "robot", "r1")}
    robot = procs(btfleet_cmd("robot", "--id", "r1", "--spawn", "3,3,0", *common), "robot")

    def robot_inputs():
        found = discover(raw_session, Keys(fleet), "robot", "r1")
        return found if {t.name for t in found} >= EXPECTED else None

    targets = wait_for(robot_inputs, timeout=60, interval=0.5, what="the robot's subscriptions")
    assert {t.name for t in targets} - by_world <= EXPECTED, sorted({t.name for t in targets})
    assert {t.name for t in targets} == EXPECTED | by_world
    watch = RobotWatch(make_node)
    wait_for(lambda: watch.poll() or watch.info, timeout=60, what="the robot's first RobotInfo")
    base = watch.rejected()
    fuzz = Fuzzer(raw_session)
    corpus = {}
    for i, t in enumerate(targets):
        bad = [p for _, p in bad_payloads(t.topic.type, N, seed=200 + i)]
        field = _SPEAKER_FIELD.get(t.topic.name) if t.role != "world" and t.name in EXPECTED else None
        if field in t.topic.type.__struct_fields__:  # valid messages that claim another sender
            bad += [p for _, p in impostors(t.topic.type, field, SPEAKER, extra(N), seed=i)]
        corpus[t] = bad
    expected, rss = base, []
    for t, n in in_parts(fuzz, corpus, robot.pid, rss):
        if t.name in EXPECTED:  # the others only the world reads
            expected += n
        watch.wait(expected, f"the robot to reject {n} bad inputs on {t.name}")
        assert robot.alive(), robot.stderr()[-3000:]
    reasons = watch.info.rejected
    assert any(k.endswith(": ProtocolError") for k in reasons) and reasons.get("award: speaker mismatch")
    assert_settled(rss, RSS_SLACK_KB, "robot")

    # Still working: it bids on a real announcement and serves its tree.
    station = make_node("station", "s9")
    header = TaskHeader(id="s9-0001", auctioneer="s9", owner_station="s9", start=Point(x=5, y=3), goal=Point(x=8, y=4))

    def bid_heard():
        t = watch.info.t if watch.info else 0.0
        ann = AuctionAnnouncement(auction_id="s9-0001/r1", round=1, auctioneer="s9", task=header, deadline=t + 30, t=t)
        station.publish(keys.ANNOUNCE, ann)
        watch.poll()
        return any(b.auction_id == "s9-0001/r1" for b in watch.bids)

    wait_for(bid_heard, timeout=30, interval=0.3, what="the robot's bid after the fuzzing")
    tree = make_node("client", "probe").query(keys.BT_TREE, "r1", BtTreeRequest(), role="robot")
    assert isinstance(tree[0], BtTree) and tree[0].nodes
    assert watch.rejected() == expected, "a valid input was rejected"

    # Valid messages with random contents must not break a handler (the robot counts such errors too).
    send_valid(fuzz, targets, skip=(keys.CLOCK, keys.ROBOT_STATE))  # those only move its time or its pose
    wait_for(lambda: watch.poll() or robot.alive(), timeout=5, what="the robot to settle")
    assert robot.alive(), robot.stderr()[-3000:]
    errors = [line for line in robot.stderr().splitlines() if "dropped a message on" in line]
    assert not errors, "\n".join(errors[:10])
    assert "Traceback" not in robot.stderr(), robot.stderr()[-4000:]
    assert robot.stop() == 0
    print(f"robot fuzz: {sum(map(len, corpus.values()))} inputs on {len(corpus)} keys, RSS {rss} KiB")
