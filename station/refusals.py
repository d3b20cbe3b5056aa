"""What a station refuses after decoding, and why, counted by "<topic>: <reason>".

A message whose sender field names someone other than its key's speaker is an impersonation (any member
could otherwise bid or report as another robot); a dock request for another station is refused too.
"""

from __future__ import annotations

import collections
import logging

from protocol import keys
from protocol.transport import Envelope

#: Log the first this-many refusals of each kind, then every hundredth.
LOG_FIRST = 10
#: The field of each message a robot or station sends that names its sender: it must be the key's speaker.
SENDER_FIELD = {
    ("robot", "bid"): "robot",
    ("robot", "ack"): "robot",
    ("robot", "progress"): "robot",
    ("robot", "dock_request"): "robot",
    ("robot", "help"): "robot",
    ("robot", "info"): "robot",
    ("robot", "task_status"): "robot",
    ("robot", "announce"): "auctioneer",
    ("station", "task_status"): "station",
}


def sender_problem(item: Envelope, station: str) -> tuple[str, str] | None:
    """(kind, text) when a message claims a sender other than its key's speaker, or is for another station."""
    msg, parts = item.msg, item.parts
    field_name = SENDER_FIELD.get((parts.role, parts.topic.name))
    claimed = getattr(msg, field_name, None) if field_name else None
    if field_name and claimed is not None and claimed != parts.speaker:
        return "impersonation", f"{parts.role} {parts.speaker!r} sent a {type(msg).__name__} as {claimed!r}"
    if parts.topic is keys.DOCK_REQUEST and msg.station != station:
        return "wrong station", f"dock request for station {msg.station!r} sent to {station}"
    return None


class Refusals:
    """Counts of refused inputs by "<topic>: <reason>", logged at first and then every hundredth."""

    def __init__(self, log: logging.Logger) -> None:
        self.log = log
        self.counts: collections.Counter[str] = collections.Counter()

    def add(self, topic: str, kind: str, text: str) -> None:
        where = f"{topic}: {kind}"
        self.counts[where] += 1
        n = self.counts[where]
        if n <= LOG_FIRST or n % 100 == 0:
            self.log.warning("refused %s (%d %s so far)", text, n, where)
