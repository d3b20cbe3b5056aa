"""Message dispatch: each input goes to the skill that owns its topic; what the skill decides is applied.

A message whose key names another speaker than its body claims is refused and counted; so is one that
breaks its handler (logged, and the robot carries on). The world's clock, the robot's own state, station
infos and tree queries are the agent's; announcements and awards go to the bidder, bids and
acknowledgements of a transfer round to the transfer, a ``TaskTransfer`` and task statuses to the
executor (and the transfer), dock answers to the recharger.
"""

from __future__ import annotations

import collections
import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from protocol import keys
from protocol.lockstep import Roster
from protocol.messages import Clock, RobotIntent, RobotState, StationInfo
from protocol.transport import Envelope, LivelinessChange

from .commitment import Commitment
from .context import RobotFacts
from .lease import OwnerLease
from .skills import Skills

if TYPE_CHECKING:
    from .planning import Planner

log = logging.getLogger("btfleet.robot")

#: Who claims to speak must be who the message says it is from.
SPEAKER_FIELD = {"bid": "robot", "ack": "robot", "transfer_ack": "robot", "announce": "auctioneer",
                 "award": "auctioneer", "transfer": "from_robot", "dock": "station", "info": "station",
                 "intent": "robot"}  # fmt: skip


class Dispatcher:
    """Routes one robot's inputs. ``on_clock``, ``on_state`` and ``serve_tree`` are the agent's own;
    ``planner`` is told where stations are (a station the map does not show becomes a return target), and
    ``station_moved`` then drops the CanReturn check computed before."""

    def __init__(
        self,
        facts: RobotFacts,
        roster: Roster,
        skills: Skills,
        commitment: Commitment,
        planner: Planner,
        handler_errors: collections.Counter[str],
        *,
        on_clock: Callable[[Clock], None],
        on_state: Callable[[RobotState], None],
        serve_tree: Callable[[Envelope], None],
        station_moved: Callable[[], None],
        on_intent: Callable[[RobotIntent], None] | None = None,
    ) -> None:
        self.facts = facts
        self.roster = roster
        self.commitment = commitment
        self.planner = planner
        self.station_moved = station_moved
        #: What a handler refused or failed on, by topic and why (``RobotInfo.rejected``).
        self.handler_errors = handler_errors
        s, apply = skills, commitment.apply_all
        self._handlers: dict[keys.Topic, Callable[[Envelope], None]] = {
            keys.CLOCK: lambda env: on_clock(env.msg),
            keys.ROBOT_STATE: lambda env: on_state(env.msg) if env.msg.robot == facts.id else None,
            keys.ANNOUNCE: lambda env: s.bidder.on_announce(env.msg, env.parts.role),
            keys.AWARD: lambda env: s.bidder.on_award(env.msg),
            keys.BID: lambda env: s.transfer.on_bid(env.msg),
            keys.AWARD_ACK: lambda env: apply(s.transfer.on_ack(env.msg)),
            keys.TRANSFER: lambda env: s.executor.on_transfer(env.msg),
            keys.TRANSFER_ACK: lambda env: apply(s.transfer.on_transfer_ack(env.msg)),
            keys.TASK_STATUS: self._task_status(s),
            keys.DOCK: lambda env: s.recharger.on_reservation(env.msg),
            keys.STATION_INFO: lambda env: self._station_info(env.msg, s.executor.lease),
            keys.BT_TREE: serve_tree,
        }
        if on_intent is not None:  # neighbours' intents (robot_agent.neighbours)
            self._handlers[keys.INTENT] = lambda env: on_intent(env.msg)

    def _task_status(self, s: Skills) -> Callable[[Envelope], None]:
        def handle(env: Envelope) -> None:
            msg, role, speaker = env.msg, env.parts.role, env.parts.speaker
            self.commitment.apply_all(s.executor.on_status(msg, role, speaker))
            self.commitment.apply_all(s.transfer.on_status(msg, role, speaker))

        return handle

    def dispatch(self, item: Envelope | LivelinessChange) -> None:
        """Handle one input; a message must never take the robot down."""
        try:
            if isinstance(item, LivelinessChange):
                if item.role == "robot":
                    self.roster.liveliness(item.id, item.alive)
                    if not item.alive:
                        self.facts.alive_robots.discard(item.id)
                return
            self._handle(item)
        except Exception as exc:
            where = getattr(item, "key", "?")
            self.handler_errors[f"{where.split('/')[4] if where.count('/') >= 4 else where}: {type(exc).__name__}"] += 1
            log.exception("dropped a message on %s: %s", where, exc)

    def _handle(self, env: Envelope) -> None:
        msg, parts = env.msg, env.parts
        topic = parts.topic
        field_name = SPEAKER_FIELD.get(topic.name)
        if field_name and parts.role != "world" and getattr(msg, field_name, parts.speaker) != parts.speaker:
            self.handler_errors[f"{topic.name}: speaker mismatch"] += 1
            log.warning("dropped %s on %s: it claims to come from %s", type(msg).__name__, env.key,
                        getattr(msg, field_name))  # fmt: skip
            if env.query is not None:
                env.query.drop()
            return
        handler = self._handlers.get(topic)
        if handler is not None:
            handler(env)

    def _station_info(self, info: StationInfo, lease: OwnerLease) -> None:
        """A station's pose and free docks (and a word that renews the lease on its tasks); a station the map
        does not show becomes a return target too."""
        lease.heard_from(info.station, info.t)
        self.facts.stations[info.station] = info
        where = (info.pose.x, info.pose.y)
        known = self.planner.stations.get(info.station)
        if known is None or math.dist(known, where) > 0.05:
            self.planner.stations[info.station] = where
            self.planner._fields.pop(info.station, None)  # its distance field is recomputed on demand
            self.station_moved()
