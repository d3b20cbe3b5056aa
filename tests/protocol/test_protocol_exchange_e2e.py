"""Two OS processes exchange every message family through a real ``btfleet router`` process."""

from __future__ import annotations

import sys

import pytest

from protocol import keys
from protocol.transport import Envelope, Node, TransportSettings
from tests.conftest import btfleet_cmd, free_port, read_line_with, wait_for
from tests.strategies import cannot_bid, minimal

pytestmark = pytest.mark.e2e


def _samples():
    """One message per published topic and role, plus an infinite "cannot" bid."""
    for topic in keys.TOPICS:
        if topic.reply is None:
            for role in topic.roles:
                yield topic, role, minimal(topic.type)
    yield keys.BID, "robot", cannot_bid("s1-0009/r2", round_=2, battery_pct=4)


def test_every_family_crosses_two_processes(spawn, fleet):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = spawn(btfleet_cmd("router", "--listen", endpoint))
    read_line_with(router, "router ready")
    echo = spawn([sys.executable, "-m", "tests.protocol.peers.echo_peer", fleet, endpoint])
    read_line_with(echo, "echo ready")

    node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "client", "tester")
    try:
        node.subscribe(f"btfleet/{fleet}/*/echo/**")
        samples = list(_samples())
        pending = {(t.name, role, i): msg for i, (t, role, msg) in enumerate(samples)}
        echoed: list[Envelope] = []

        def all_echoed():
            for i, (topic, role, msg) in enumerate(samples):
                if any(k[2] == i for k in pending):
                    subject = "x1" if topic.subject else None
                    node.session.put(node.keys.key(topic, f"p{i}", subject, role), __import__("protocol").encode(msg))
            echoed.extend(e for e in node.inbox.drain() if isinstance(e, Envelope))
            for env in echoed:
                for k, msg in list(pending.items()):
                    if (env.parts.topic.name, env.parts.role) == k[:2] and env.msg == msg:
                        del pending[k]
            return not pending

        wait_for(all_echoed, timeout=15, interval=0.2, what=f"echoes of {sorted(pending)}")

        for topic in (t for t in keys.TOPICS if t.reply is not None):
            for role in topic.roles:
                answers = node.query(topic, "echo", minimal(topic.type), timeout=5, role=role)
                assert answers == [minimal(topic.reply)], f"query {topic.name} as {role}"
    finally:
        node.close()
