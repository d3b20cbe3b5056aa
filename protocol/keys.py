"""Every Zenoh key expression btfleet uses, built from one namespace per fleet.

A key says who speaks: ``btfleet/<fleet>/<role>/<speaker>/<topic>[/<subject>]``,
where the subject is whom a directed message is for (the auctioneer of a bid,
the robot of an award). Access control can then grant each role exactly the
keys it publishes. No other module writes a key string by hand.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

from .messages import (
    AuctionAnnouncement,
    Award,
    AwardAck,
    Bid,
    BtBlackboard,
    BtStatus,
    BtTree,
    BtTreeRequest,
    Clock,
    DockRequest,
    DockReservation,
    HelpCall,
    HelpList,
    HelpQuery,
    MapRequest,
    Message,
    OccupancyGrid,
    PlannedPath,
    RegistrationReply,
    RobotInfo,
    RobotIntent,
    RobotRegistration,
    RobotState,
    StationInfo,
    StepDone,
    SubmitReply,
    TaskList,
    TaskProgress,
    TaskQuery,
    TaskStatus,
    TaskSubmission,
    TaskTransfer,
    TransferAck,
    VelocityCommand,
    WorldEvent,
    WorldMetrics,
    WorldSnapshot,
)

ROOT = "btfleet"
#: The world's speaker id: there is one world per fleet.
WORLD_ID = "main"
ROLES = ("world", "robot", "station", "client")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


@dataclass(frozen=True)
class Topic:
    """One kind of key: who may speak on it, what it carries, and what it is for.

    ``subject`` names the extra key segment of directed messages; ``reply`` is
    the answer type of a queryable (then ``type`` is the request).
    """

    name: str
    type: type[Message]
    roles: tuple[str, ...]
    subject: str | None = None
    reply: type[Message] | None = None


# World
CLOCK = Topic("clock", Clock, ("world",))
ROBOT_STATE = Topic("state", RobotState, ("world",), subject="robot")
SNAPSHOT = Topic("snapshot", WorldSnapshot, ("world",))
WORLD_EVENT = Topic("event", WorldEvent, ("world",))
WORLD_METRICS = Topic("metrics", WorldMetrics, ("world",))
MAP = Topic("map", MapRequest, ("world",), reply=OccupancyGrid)
REGISTER = Topic("register", RobotRegistration, ("world",), reply=RegistrationReply)
# Robots
CMD_VEL = Topic("cmd_vel", VelocityCommand, ("robot",))
BID = Topic("bid", Bid, ("robot",), subject="auctioneer")
AWARD_ACK = Topic("ack", AwardAck, ("robot",), subject="auctioneer")
HELP = Topic("help", HelpCall, ("robot",))
PROGRESS = Topic("progress", TaskProgress, ("robot",), subject="station")
ROBOT_INFO = Topic("info", RobotInfo, ("robot",))
BT_STATUS = Topic("bt_status", BtStatus, ("robot",))
BT_TREE = Topic("bt_tree", BtTreeRequest, ("robot",), reply=BtTree)
BT_BLACKBOARD = Topic("bt_blackboard", BtBlackboard, ("robot",))
PATH = Topic("path", PlannedPath, ("robot",))
#: Pose, velocity and the next metres of path, for neighbours within a few metres (robot_agent.neighbours).
INTENT = Topic("intent", RobotIntent, ("robot",))
DOCK_REQUEST = Topic("dock_request", DockRequest, ("robot",), subject="station")
TRANSFER = Topic("transfer", TaskTransfer, ("robot",), subject="robot")
TRANSFER_ACK = Topic("transfer_ack", TransferAck, ("robot",), subject="robot")
# Auctioneers: stations, and robots that transfer their task
ANNOUNCE = Topic("announce", AuctionAnnouncement, ("station", "robot"))
AWARD = Topic("award", Award, ("station", "robot"), subject="robot")
TASK_STATUS = Topic("task_status", TaskStatus, ("station", "robot"))
# Stations
STATION_INFO = Topic("info", StationInfo, ("station",))
DOCK = Topic("dock", DockReservation, ("station",), subject="robot")
SUBMIT = Topic("submit", TaskSubmission, ("station",), reply=SubmitReply)
TASKS = Topic("tasks", TaskQuery, ("station",), reply=TaskList)
HELP_LIST = Topic("help", HelpQuery, ("station",), reply=HelpList)
# Lockstep: every participant reports the end of its step (clients: a run's observer holds the clock too)
STEP_DONE = Topic("step_done", StepDone, ("robot", "station", "client"))

TOPICS: tuple[Topic, ...] = tuple(v for v in dict(globals()).values() if isinstance(v, Topic))
#: (role, topic name) -> Topic, for decoding a key back to its message type.
_BY_ROLE_AND_NAME = {(role, t.name): t for t in TOPICS for role in t.roles}


class KeyGrammarError(ValueError):
    """A key or key segment that btfleet's grammar does not allow."""


@dataclass(frozen=True)
class KeyParts:
    """A parsed key: fleet, role, speaker, topic and optional subject."""

    fleet: str
    role: str
    speaker: str
    topic: Topic
    subject: str | None


def check_name(kind: str, value: str) -> str:
    """Return ``value`` if it is a valid fleet or id segment, else raise naming ``kind``."""
    if value != "*" and not _NAME.match(value):
        raise KeyGrammarError(
            f"invalid {kind} {value!r}: use 1-64 letters, digits, '_', '.' or '-', starting with a letter or digit"
        )
    return value


@dataclass(frozen=True)
class Keys:
    """Key builder for one fleet namespace: ``Keys("demo").key(BID, "r1", "s1")``."""

    fleet: str

    def __post_init__(self) -> None:
        check_name("fleet name", self.fleet)

    @property
    def namespace(self) -> str:
        return f"{ROOT}/{self.fleet}"

    def key(self, topic: Topic, speaker: str, subject: str | None = None, role: str | None = None) -> str:
        """The key on which ``speaker`` (in ``role``, default the topic's first) says ``topic``.

        Pass ``"*"`` as speaker or subject for a subscription wildcard.
        """
        role = role or topic.roles[0]
        if role not in topic.roles:
            raise KeyGrammarError(
                f"role {role!r} does not speak on topic {topic.name!r} (allowed: {', '.join(topic.roles)})"
            )
        check_name(f"{role} id", speaker)
        base = f"{self.namespace}/{role}/{speaker}/{topic.name}"
        if topic.subject is None:
            if subject is not None:
                raise KeyGrammarError(f"topic {topic.name!r} takes no subject, got {subject!r}")
            return base
        if subject is None:
            raise KeyGrammarError(f"topic {topic.name!r} needs a {topic.subject} id as subject")
        return f"{base}/{check_name(topic.subject + ' id', subject)}"

    def any_speaker(self, topic: Topic, subject: str | None = None, role: str | None = None) -> str:
        """Wildcard over every speaker of ``topic`` (and every subject when it has one and none is given)."""
        if topic.subject is not None and subject is None:
            subject = "*"
        return self.key(topic, "*", subject, role)

    def alive(self, role: str, id_: str) -> str:
        """The liveliness token key of one process."""
        if role not in ROLES:
            raise KeyGrammarError(f"unknown role {role!r} (known: {', '.join(ROLES)})")
        return f"{self.namespace}/{role}/{check_name(role + ' id', id_)}/alive"

    def alive_all(self, role: str = "*") -> str:
        """Wildcard over the liveliness tokens of one role, or of every role."""
        return f"{self.namespace}/{role}/*/alive"

    def everything(self) -> str:
        return f"{self.namespace}/**"

    def parse(self, key: str) -> KeyParts:
        """Split a key of this fleet into its parts; raise ``KeyGrammarError`` saying what does not fit.

        Every message received is parsed, and a process hears the same few keys step after step: the
        parts of good keys are remembered (``KeyParts`` is immutable), bad keys are checked every time."""
        return _parse(self.fleet, str(key))

    def _parse(self, key: str) -> KeyParts:
        parts = key.split("/")
        if len(parts) < 5 or parts[0] != ROOT or parts[1] != self.fleet:
            raise KeyGrammarError(
                f"key {key!r} is not of the form {self.namespace}/<role>/<speaker>/<topic>[/<subject>]"
            )
        role, speaker, name, rest = parts[2], parts[3], parts[4], parts[5:]
        topic = _BY_ROLE_AND_NAME.get((role, name))
        if topic is None:
            raise KeyGrammarError(f"key {key!r}: role {role!r} has no topic {name!r}")
        if len(rest) != (1 if topic.subject else 0):
            raise KeyGrammarError(
                f"key {key!r}: topic {name!r} expects {'one subject' if topic.subject else 'no subject'}"
            )
        # A speaker or subject btfleet could never have built is refused ("*" stays: a query may ask many).
        for kind, value in ((f"{role} id", speaker), (f"{topic.subject} id", rest[0] if rest else "x")):
            if value != "*" and not _NAME.match(value):
                raise KeyGrammarError(f"key {key!r}: invalid {kind} {value[:80]!r}")
        return KeyParts(self.fleet, role, speaker, topic, rest[0] if rest else None)


@functools.lru_cache(maxsize=4096)
def _parse(fleet: str, key: str) -> KeyParts:
    return Keys(fleet)._parse(key)  # an error is raised, not remembered
