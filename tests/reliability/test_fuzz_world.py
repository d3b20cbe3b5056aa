"""Fuzzing the world: every key it listens on and both its queryables get bad payloads over real Zenoh.

The inputs are found by asking Zenoh which keys the running world subscribes to (``fuzzer.discover``).
Each bad payload must be refused, counted and announced as a REJECTED event; queryables answer each
with an ErrorReply. The world must stay alive, keep serving a real robot afterwards, and its memory must
not keep growing from the first half of the inputs to the second.
"""

from __future__ import annotations

import json
import math
import time

import pytest

from protocol import keys
from protocol.keys import Keys
from protocol.messages import OccupancyGrid, VelocityCommand, WorldEventKind
from tests.conftest import btfleet_cmd, wait_for
from tests.reliability.fuzzer import PER_KEY as N
from tests.reliability.fuzzer import SPEAKER, Fuzzer, assert_settled, discover, extra, in_parts, send_valid
from tests.reliability.payloads import bad_payloads, impostors
from tests.world_server.client import WorldClient
from tests.world_server.conftest import ARENA

#: The world reads its queryables' requests, velocity commands and every StepDone; the rest of what its
#: one ``robot/*/*`` subscriber matches it drops unread.
READ_TOPICS = (keys.CMD_VEL, keys.STEP_DONE)
MUST_READ = {"robot/cmd_vel", "robot/step_done", "station/step_done", "world/map?", "world/register?"}
#: RSS growth allowed from the middle of the run to its end (KiB): caches settle, a leak would not.
RSS_SLACK_KB = 8_000 if N <= 1000 else 12_000


def _last(details: list[str]) -> str:
    import collections

    return str(collections.Counter(d.split(" (")[1].split(")")[0] if " (" in d else d[:40] for d in details[-400:]))


class Rejections:
    """Counts the world's REJECTED events."""

    def __init__(self, make_node) -> None:
        self.node = make_node("client", "watch")
        self.node.subscribe(self.node.keys.key(keys.WORLD_EVENT, keys.WORLD_ID))
        self.count = 0
        self.details: list[str] = []

    def poll(self) -> int:
        for env in self.node.inbox.drain():
            if getattr(env, "msg", None) is not None and env.msg.kind == WorldEventKind.REJECTED:
                self.count += 1
                self.details.append(env.msg.detail)
        return self.count

    def wait(self, n: int, what: str, exact: bool) -> None:
        """Until ``n`` REJECTED events arrived, or (a long run, where the world's best-effort events can be
        dropped under the flood) until they stop coming; the exact count is the world's own, at the end."""
        if exact:
            wait_for(lambda: self.poll() >= n, timeout=30, interval=0.05, what=what)
            assert self.poll() == n, f"{what}: {self.count} rejections, expected {n}: {_last(self.details)}"
            return
        last, still = -1, 0
        while still < 10 and self.poll() < n:
            still = still + 1 if self.count == last else 0
            last = self.count
            time.sleep(0.1)


@pytest.mark.e2e
@pytest.mark.timeout(3600 if N > 1000 else 300)
def test_world_refuses_every_bad_input_and_keeps_serving(procs, router_endpoint, fleet, raw_session, make_node):
    world = procs(
        btfleet_cmd("world", "--fleet", fleet, "--connect", router_endpoint, "--map", str(ARENA), "--speed", "4"),
        "world",
    )
    world.wait_line("world ready")
    targets = discover(raw_session, Keys(fleet), "world", keys.WORLD_ID)
    names = {t.name for t in targets}
    assert names >= MUST_READ, f"discovered {sorted(names)}"
    read = {t.name for t in targets if t.query or t.topic in READ_TOPICS}
    rejections = Rejections(make_node)
    fuzz = Fuzzer(raw_session)
    corpus = {}
    for i, t in enumerate(targets):
        bad = [p for _, p in bad_payloads(t.topic.type, N, seed=i)]
        if t.topic is keys.CMD_VEL:  # valid commands for another robot than the key's speaker
            bad += [p for _, p in impostors(VelocityCommand, "robot", SPEAKER, extra(N), seed=i)]
        corpus[t] = bad
    expected, rss = 0, []
    for t, n in in_parts(fuzz, corpus, world.pid, rss):
        if t.name in read:
            expected += n
            rejections.wait(expected, f"the world to reject {n} bad inputs on {t.name}", N <= 1000)
        assert world.alive(), world.stderr()[-3000:]
    rejections.poll()
    assert rejections.count == expected or (N > 1000 and rejections.count >= expected * 0.5), rejections.count
    assert any("undecodable message" in d for d in rejections.details)
    assert_settled(rss, RSS_SLACK_KB, "world")

    # Valid messages with random contents (absurd but in-range values) must not break a handler either.
    bad_total, seen = expected, rejections.count
    send_valid(fuzz, targets)
    wait_for(lambda: rejections.poll() and len(world.stderr()) >= 0, timeout=2, what="the world to settle")
    assert world.alive(), world.stderr()[-3000:]
    expected += rejections.poll() - seen
    seen = rejections.count

    # Still serving: a real robot registers, gets the map and drives.
    robot = WorldClient(router_endpoint, fleet, "probe1")
    try:
        assert robot.register().accepted
        assert isinstance(robot.get_map(), OccupancyGrid)

        def moving():
            robot.command(0.3, 0.0)
            robot.poll(0.05)
            return any(s.velocity.v > 0.1 for s in robot.states.values())

        wait_for(moving, timeout=15, interval=0.01, what="the probe robot to move after the fuzzing")
    finally:
        robot.close()
    assert rejections.poll() == seen, "a valid command was rejected"
    assert world.stop() == 0
    metrics = next(line for line in world.stdout().splitlines() if line.startswith("world metrics"))
    rejected = json.loads(metrics.split(" ", 2)[2])["rejected_commands"]
    # Every bad input is in the world's own count; in CI the events it published add up to it exactly.
    assert rejected >= bad_total and (N > 1000 or rejected == expected), (rejected, bad_total, expected)
    assert "Traceback" not in world.stderr()
    print(f"world fuzz: {sum(map(len, corpus.values()))} inputs on {len(corpus)} keys, RSS {rss} KiB")
    assert not math.isnan(rss[1])
