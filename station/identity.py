"""One live process per station id: a second ``btfleet station --id s1`` in the same fleet is refused.

Task ids come from the station's id (``s1-0007``) and every robot answers the station by id, so two live
processes with one id would hand out the same task ids from two databases and split the robots' answers.
Before it creates anything (its database included), a station asks the fleet's router for a liveliness token
of its own id. A token can outlive its process for a moment (the router has not yet seen a killed process's
connection close), so a station refuses only if the token is still there after ``SETTLE_S``; a hung
process keeps its token until its transport lease ends, and is refused like a live one until then.
Two stations started within the same instant can both miss each other: the check is for the mistake, not a
lock.
"""

from __future__ import annotations

import time

from protocol.transport import Node

#: Wall seconds a station waits for another process's token to go before it refuses to start.
SETTLE_S = 1.0


class IdTaken(RuntimeError):
    """Another live process of the fleet already is this station."""


def _token_alive(node: Node, station: str) -> bool:
    key = node.keys.alive("station", station)
    return any(reply.ok is not None for reply in node.session.liveliness().get(key, timeout=1.0))


def check_unique(node: Node, station: str, settle_s: float = SETTLE_S) -> None:
    """Raise ``IdTaken`` when another live process holds station id ``station`` in ``node``'s fleet."""
    deadline = time.monotonic() + settle_s
    while _token_alive(node, station):
        if time.monotonic() >= deadline:
            raise IdTaken(
                f"station id {station!r} is taken: another live station process has it in fleet "
                f"{node.keys.fleet!r}; give this station another --id, or stop the other one"
            )
        time.sleep(0.25)
