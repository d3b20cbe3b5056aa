"""A real second process for the contract test: echoes every message family back.

A message heard on ``<role>/<speaker>/<topic>[/<subject>]`` is re-encoded and
published again with speaker ``echo``. Each query topic is served as ``echo``:
a request equal to ``minimal(request type)`` is answered with ``minimal(reply
type)``, anything else with an ErrorReply.

Usage: python -m tests.protocol.peers.echo_peer FLEET ENDPOINT
"""

from __future__ import annotations

import signal
import sys

from protocol import encode, keys
from protocol.messages import ErrorReply
from protocol.transport import Node, TransportSettings
from tests.listen import envelopes
from tests.strategies import minimal

ECHO = "echo"


def main(fleet: str, endpoint: str) -> None:
    node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "client", ECHO)
    running = True

    def stop(*_):
        nonlocal running
        running = False

    signal.signal(signal.SIGTERM, stop)
    node.subscribe(node.keys.everything())
    queries = [t for t in keys.TOPICS if t.reply is not None]
    queryables = [  # kept referenced: a dropped queryable is undeclared
        node.session.declare_queryable(node.keys.key(topic, ECHO, role=role), node.inbox.on_query)
        for topic in queries
        for role in topic.roles
    ]
    print("echo ready", flush=True)
    while running:
        for item in envelopes(node, 0.2):
            parts = item.parts
            if item.query is not None:
                ok = item.msg == minimal(parts.topic.type)
                answer = minimal(parts.topic.reply) if ok else ErrorReply(error=f"unexpected {item.msg!r}")
                node.reply(item, answer)
                continue
            if parts.speaker == ECHO:
                continue
            key = node.keys.key(parts.topic, ECHO, parts.subject, parts.role)
            node.session.put(key, encode(item.msg))
    for q in queryables:
        q.undeclare()
    node.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
