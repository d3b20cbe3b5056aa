"""What a test's Zenoh node heard: its inbox's decoded messages, and waiting on a condition while polling.

The test-side peers (``ScriptedStation``, ``WorldClient``) and the benches' stand-in participants share
these instead of each draining and filtering the inbox its own way.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from protocol.transport import Envelope, Node


def envelopes(node: Node, timeout: float = 0.0) -> list[Envelope]:
    """The messages ``node`` received (after waiting up to ``timeout`` s for one): decoded envelopes only."""
    if timeout:
        node.inbox.wait(timeout)
    return [item for item in node.inbox.drain() if isinstance(item, Envelope)]


def poll_until(poll: Callable[[float], None], predicate, timeout: float, what: str, interval: float, who: str = ""):
    """Poll (``poll(0)``, then ``poll(interval)`` between checks) until ``predicate()`` is truthy; return it.

    Raises AssertionError naming ``who`` and ``what`` once ``timeout`` wall seconds have passed."""
    deadline = time.monotonic() + timeout
    poll(0.0)
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"{who + ': ' if who else ''}timed out after {timeout} s waiting for {what}")
        poll(interval)
