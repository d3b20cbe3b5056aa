"""Transport settings, real Zenoh sessions on loopback, the inbox, liveliness and queryables."""

from __future__ import annotations

import logging
import time

import msgspec
import pytest

from protocol import keys
from protocol.logs import setup_logging
from protocol.messages import ErrorReply, HelpCall, HelpReason, MapRequest, OccupancyGrid, Pose, StepDone
from protocol.transport import Envelope, LivelinessChange, TransportError, TransportSettings
from tests.conftest import wait_for
from tests.strategies import minimal


def test_settings_from_env_and_overrides():
    env = {"BTFLEET_MODE": "peer", "BTFLEET_CONNECT": "tcp/127.0.0.1:1, tcp/127.0.0.1:2", "BTFLEET_LEASE_MS": "900"}
    s = TransportSettings.from_env(env)
    assert (s.mode, s.connect, s.lease_ms, s.multicast) == ("peer", ["tcp/127.0.0.1:1", "tcp/127.0.0.1:2"], 900, False)
    s = TransportSettings.from_env(env, mode="client", connect=["tcp/127.0.0.1:3"])
    assert (s.mode, s.connect) == ("client", ["tcp/127.0.0.1:3"])
    assert TransportSettings.from_env(s.environment()).connect == ["tcp/127.0.0.1:3"]


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        (TransportSettings(mode="broker"), "unknown Zenoh mode 'broker'"),
        (TransportSettings(connect=["127.0.0.1:7447"]), "needs a protocol"),
        (TransportSettings(lease_ms=5), "out of range"),
    ],
)
def test_bad_settings_are_explained(settings, message):
    with pytest.raises(TransportError, match=message):
        settings.zenoh_config()


def test_publish_subscribe_through_router(make_node):
    a, b = make_node("robot", "r1"), make_node("station", "s1")
    b.subscribe(b.keys.any_speaker(keys.HELP))
    call = HelpCall(robot="r1", pose=Pose(x=1, y=2), reason=HelpReason.IMMOBILE, seq=3)

    def received():
        a.publish(keys.HELP, call)
        return [e for e in b.inbox.drain() if isinstance(e, Envelope)]

    got = wait_for(received, what="the help call")
    assert got[0].msg == call and got[0].key == "btfleet/" + a.keys.fleet + "/robot/r1/help"


def test_samples_of_two_subscribers_reach_the_inbox_in_the_order_sent_and_drain_in_bounded_shares(make_node):
    a, b = make_node("robot", "r1"), make_node("station", "s1")
    b.subscribe([b.keys.any_speaker(keys.HELP), b.keys.any_speaker(keys.STEP_DONE, role="robot")])
    got: list = []

    def both_heard():
        if not got:
            a.publish(keys.HELP, HelpCall(robot="r1", pose=Pose(x=0, y=0), reason=HelpReason.IMMOBILE, seq=0))
        got.extend(e for e in b.inbox.drain() if isinstance(e, Envelope))
        return got

    wait_for(both_heard, what="the first help call")  # both subscriptions are in place from here on
    got.clear()
    for i in range(200):  # alternate two subscribers' topics: one Python thread each would mix them up
        a.publish(keys.HELP, HelpCall(robot="r1", pose=Pose(x=0, y=0), reason=HelpReason.IMMOBILE, seq=i + 1))
        a.publish(keys.STEP_DONE, StepDone(participant="r1", step=i))
    wait_for(lambda: len(b.inbox) >= 400, what="400 samples")
    first = b.inbox.drain(limit=150)
    rest = b.inbox.drain()
    assert len(first) == 150 and len(first) + len(rest) >= 400
    late_probes = [e for e in first + rest if isinstance(e.msg, HelpCall) and e.msg.seq == 0]
    order = [(e.msg.seq, "help") if isinstance(e.msg, HelpCall) else (e.msg.step + 1, "done")
             for e in first + rest if e not in late_probes]  # fmt: skip
    assert order == [(i + 1, kind) for i in range(200) for kind in ("help", "done")]


def test_malformed_message_is_logged_counted_and_dropped(make_node, caplog):
    a, b = make_node("robot", "r1"), make_node("station", "s1")
    b.subscribe(b.keys.any_speaker(keys.HELP))
    good = HelpCall(robot="r1", pose=Pose(x=0, y=0), reason=HelpReason.OTHER)
    key = a.key(keys.HELP)
    caplog.set_level(logging.WARNING)

    got: list[Envelope] = []

    def received():  # until the subscription is live, a round's puts may be lost, so count over rounds
        a.session.put(key, b"\xc1garbage")
        a.session.put(key, msgspec.msgpack.encode({"robot": 5}))
        a.publish(keys.HELP, good)
        got.extend(e for e in b.inbox.drain() if isinstance(e, Envelope))
        return bool(got) and b.inbox.rejected["help: ProtocolError"] >= 2

    wait_for(received, what="the good help call and two bad ones counted")
    assert all(e.msg == good for e in got)
    assert "bad HelpCall on " + key in caplog.text


def test_liveliness_appears_and_vanishes(make_node):
    watcher = make_node("station", "s1")
    watcher.watch_liveliness("robot")
    robot = make_node("robot", "r7")
    robot.declare_alive()
    changes: list[LivelinessChange] = []

    def seen(alive: bool):
        changes.extend(c for c in watcher.inbox.drain() if isinstance(c, LivelinessChange))
        return any(c.id == "r7" and c.alive is alive for c in changes)

    wait_for(lambda: seen(True), what="r7's token")
    robot.close()
    wait_for(lambda: seen(False), what="r7's token to vanish")


def test_queryable_answers_from_the_main_loop(make_node):
    world, client = make_node("world", keys.WORLD_ID), make_node("client", "c1")
    world.serve(keys.MAP)
    grid = minimal(OccupancyGrid)
    import threading

    def serve_once():
        wait_for(lambda: len(world.inbox), what="the map query")
        for env in world.inbox.drain():
            world.reply(env, grid)

    thread = threading.Thread(target=serve_once)
    thread.start()
    answers = client.query(keys.MAP, keys.WORLD_ID, MapRequest(), timeout=5)
    thread.join()
    assert answers == [grid]


def test_bad_query_gets_an_error_reply(make_node):
    world, client = make_node("world", keys.WORLD_ID), make_node("client", "c1")
    world.serve(keys.MAP)
    import threading

    stop = threading.Event()

    def loop():
        while not stop.is_set():
            world.inbox.wait(0.05)
            world.inbox.drain()  # the bad request is answered with an ErrorReply and dropped

    thread = threading.Thread(target=loop)
    thread.start()
    try:
        # Ask again while nobody answers: the queryable reaches the router a little after serve() returns.
        deadline, replies = time.monotonic() + 10, []
        while not replies and time.monotonic() < deadline:
            replies = list(client.session.get(client.keys.key(keys.MAP, keys.WORLD_ID), payload=b"\x01\x02", timeout=2))
    finally:
        stop.set()
        thread.join()
    from protocol import decode

    answer = decode(replies[0].ok.payload.to_bytes(), ErrorReply)
    assert "bad MapRequest" in answer.error


def test_logging_plain_and_json(capsys):
    import io
    import json

    buf = io.StringIO()
    setup_logging("robot r3", "INFO", json_lines=True, stream=buf)
    logging.getLogger("x").info("won %s", "s1-0002")
    line = json.loads(buf.getvalue())
    assert line["process"] == "robot r3" and line["msg"] == "won s1-0002"
    buf = io.StringIO()
    setup_logging("station s1", "DEBUG", stream=buf)
    logging.getLogger("y").debug("hello")
    assert "DEBUG station s1: hello" in buf.getvalue()
    with pytest.raises(ValueError, match="unknown log level 'LOUD'"):
        setup_logging("x", "LOUD")
