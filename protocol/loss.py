"""Test-only message loss: a ``Node.send_filter`` that drops a seeded share of what a node sends.

The seed's stations and robots talked over UDP-like delivery. To prove the
auction copes, tests and benchmarks switch this on for any btfleet process
with environment variables (never in production):

- ``BTFLEET_TEST_LOSS``: the share to drop, 0..1 (unset or 0: off);
- ``BTFLEET_TEST_LOSS_TOPICS``: comma-separated topic names (default the auction keys
  ``announce,bid,award,ack``);
- ``BTFLEET_TEST_LOSS_SEED``: the run seed; each node draws from ``Random(f"{seed}/{role}/{id}")``.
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
