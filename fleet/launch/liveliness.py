"""Who is alive in a fleet right now: one liveliness query through the fleet's router.

Every btfleet process holds a token ``btfleet/<fleet>/<role>/<id>/alive``; a killed
process's token vanishes at once, a hung one when its transport lease ends.
``btfleet ps`` matches these tokens against the processes it supervises.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Liveliness:
    """The answer of one query: ``role/id`` of each token, or why there is none."""

    tokens: set[str] = field(default_factory=set)
    error: str | None = None


def query(fleet: str, connect: list[str], timeout: float = 1.0) -> Liveliness:
    """Ask the routers in ``connect`` for every liveliness token of ``fleet``."""
    from protocol.keys import Keys
    from protocol.transport import TransportError, TransportSettings, open_session

    keys = Keys(fleet)
    try:
        session = open_session(TransportSettings(mode="client", connect=list(connect)))
    except TransportError as exc:
        return Liveliness(error=str(exc))
    try:
        tokens = set()
        for reply in session.liveliness().get(keys.alive_all(), timeout=timeout):
            if reply.ok is not None:
                parts = str(reply.ok.key_expr).split("/")
                if len(parts) == 5:
                    tokens.add(f"{parts[2]}/{parts[3]}")
        return Liveliness(tokens=tokens)
    finally:
        session.close()
