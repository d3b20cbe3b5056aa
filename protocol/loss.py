"""Test-only message loss: a ``Node.send_filter`` that drops a seeded share of what a node sends.

The dissertation's stations and robots talked over UDP-like delivery. To prove the
auction copes, tests and benchmarks switch this on for any btfleet process
with environment variables (never in production):

- ``BTFLEET_TEST_LOSS``: the share to drop, 0..1 (unset or 0: off);
- ``BTFLEET_TEST_LOSS_TOPICS``: comma-separated topic names (default the auction keys
  ``announce,bid,award,ack``);
- ``BTFLEET_TEST_LOSS_SEED``: the run's random seed; each node draws from ``Random(f"{seed}/{role}/{id}")``.

``MessageFaults`` generalises the loss to drop, delay and reorder (``BTFLEET_TEST_FAULTS``, e.g.
``drop=0.2,delay=0.1,reorder=0.05``); the chaos harness (``btfleet chaos``) sets it for every process.
"""

from __future__ import annotations

import logging
import os
import random
from collections.abc import Callable, Mapping

log = logging.getLogger("btfleet.loss")

#: The keys an auction travels on.
AUCTION_TOPICS = ("announce", "bid", "award", "ack")


def loss_filter(rate: float, topics: tuple[str, ...] = AUCTION_TOPICS, seed: str = "0") -> Callable[[str, bytes], bool]:
    """A filter that returns False (drop) for a share ``rate`` of the messages on ``topics``."""
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"loss rate {rate} is not between 0 and 1")
    rng = random.Random(seed)
    wanted = frozenset(topics)

    def keep(key: str, payload: bytes) -> bool:
        parts = key.split("/")
        if len(parts) < 5 or parts[4] not in wanted:
            return True
        return rng.random() >= rate

    return keep


def loss_filter_from_env(name: str, env: Mapping[str, str] | None = None) -> Callable[[str, bytes], bool] | None:
    """The filter the ``BTFLEET_TEST_LOSS*`` variables ask for, or None when they ask for none."""
    env = os.environ if env is None else env
    rate = float(env.get("BTFLEET_TEST_LOSS") or 0)
    if rate <= 0:
        return None
    topics = tuple(t.strip() for t in env.get("BTFLEET_TEST_LOSS_TOPICS", ",".join(AUCTION_TOPICS)).split(","))
    seed = f"{env.get('BTFLEET_TEST_LOSS_SEED', '0')}/{name}"
    log.warning("test-only loss: dropping %.0f %% of %s sent by %s", rate * 100, ",".join(topics), name)
    return loss_filter(rate, tuple(t for t in topics if t), seed)


class MessageFaults:
    """Test-only faults on what one node sends: drop, delay or reorder a seeded share of chosen topics.

    Delays and reorders count in the node's own sends, not in wall time, so a lockstep run stays
    reproducible: a delayed message goes out after ``hold`` more messages of this node; a reordered one
    goes out right after the next message (the two swap). Called with (key, payload), it returns the
    messages to put now, in order. Messages still held when the node stops sending are lost.
    """

    def __init__(
        self,
        drop: float = 0.0,
        delay: float = 0.0,
        reorder: float = 0.0,
        hold: int = 5,
        topics: tuple[str, ...] = AUCTION_TOPICS,
        seed: str = "0",
    ) -> None:
        for name, share in (("drop", drop), ("delay", delay), ("reorder", reorder)):
            if not 0.0 <= share <= 1.0:
                raise ValueError(f"{name} share {share} is not between 0 and 1")
        if drop + delay + reorder > 1.0:
            raise ValueError(f"drop + delay + reorder = {drop + delay + reorder:g} is more than 1")
        if not 1 <= hold <= 10_000:
            raise ValueError(f"hold {hold} is not in 1..10000 messages")
        self.drop, self.delay, self.reorder, self.hold = drop, delay, reorder, hold
        self.topics = frozenset(topics)
        self.rng = random.Random(seed)
        self._held: list[list] = []  # [sends left, key, payload]
        self.counts = {"dropped": 0, "delayed": 0, "reordered": 0}

    def __call__(self, key: str, payload: bytes) -> list[tuple[str, bytes]]:
        for item in self._held:
            item[0] -= 1
        due = [(k, p) for n, k, p in self._held if n <= 0]
        self._held = [item for item in self._held if item[0] > 0]
        parts = key.split("/")
        if len(parts) < 5 or parts[4] not in self.topics:
            return [(key, payload), *due]
        r = self.rng.random()
        if r < self.drop:
            self.counts["dropped"] += 1
            return due
        if r < self.drop + self.delay:
            self.counts["delayed"] += 1
            self._held.append([self.hold, key, payload])
            return due
        if r < self.drop + self.delay + self.reorder:
            self.counts["reordered"] += 1
            self._held.append([1, key, payload])
            return due
        return [(key, payload), *due]


def parse_faults(text: str) -> dict[str, float]:
    """``drop=0.2,delay=0.1,reorder=0.05,hold=5`` -> its numbers; a clear ValueError otherwise."""
    out: dict[str, float] = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep or name not in ("drop", "delay", "reorder", "hold"):
            raise ValueError(f"fault {item!r}: use drop=SHARE, delay=SHARE, reorder=SHARE or hold=N")
        try:
            out[name] = int(value) if name == "hold" else float(value)
        except ValueError:
            raise ValueError(f"fault {item!r}: {value!r} is not a number") from None
    return out


def message_faults_from_env(name: str, env: Mapping[str, str] | None = None) -> MessageFaults | None:
    """The faults ``BTFLEET_TEST_FAULTS`` asks for (with ``BTFLEET_TEST_FAULT_TOPICS`` and
    ``BTFLEET_TEST_FAULT_SEED``), or None when it is unset."""
    env = os.environ if env is None else env
    spec = env.get("BTFLEET_TEST_FAULTS", "")
    if not spec.strip():
        return None
    topics = tuple(t.strip() for t in env.get("BTFLEET_TEST_FAULT_TOPICS", ",".join(AUCTION_TOPICS)).split(","))
    seed = f"{env.get('BTFLEET_TEST_FAULT_SEED', '0')}/{name}"
    faults = MessageFaults(**parse_faults(spec), topics=tuple(t for t in topics if t), seed=seed)
    log.warning("test-only faults: %s on %s sent by %s", spec, ",".join(faults.topics), name)
    return faults
