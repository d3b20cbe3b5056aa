"""rmw_zenoh's wire conventions (ROS 2 Jazzy and later), as facts: names, key expressions, tokens, QoS, attachment.

No ROS 2 installation is needed: a ROS 2 node on rmw_zenoh is a Zenoh session that

- publishes CDR on ``<domain_id>/<fully qualified name without its leading />/<DDS type name>/<RIHS01 hash>``,
  e.g. ``0/tb1/odom/nav_msgs::msg::dds_::Odometry_/RIHS01_3cc9...``;
- declares one liveliness token per node (``NN``), publisher (``MP``) and subscription (``MS``) under
  ``@ros2_lv/<domain_id>/<session zid>/<node id>/<entity id>/<kind>/<enclave>/<namespace>/<node name>``,
  the endpoints followed by ``/<topic>/<DDS type name>/<type hash>/<QoS>``; names there are "mangled",
  ``/`` written as ``%`` (the root namespace and an empty enclave are ``%``). ``ros2 node list`` and
  ``ros2 topic list -t`` read these tokens;
- attaches to every sample its sequence number (from 1), the source timestamp (ns since the epoch, the
  system clock) and the 16-byte source GID, serialised as zenoh-ext does: two little-endian i64 and a
  length-prefixed byte sequence;
- encodes QoS in the tokens as ``<reliability>:<durability>:<history kind>,<depth>:<deadline>:<lifespan>:
  <liveliness>``, a field left empty where it is the default (reliable, volatile, keep-last); transient
  local ("latched", ``/map``) is a zenoh-ext AdvancedPublisher with a cache of ``depth`` samples and
  publisher detection (plus sporadic heartbeats when reliable), which late AdvancedSubscribers query.

This module has no dependency beyond the standard library; messages and hashes are in ``messages``.
"""

from __future__ import annotations

import enum
import re
import struct
from dataclasses import dataclass

ADMIN_SPACE = "@ros2_lv"
GID_SIZE = 16
#: ROS_DOMAIN_ID's range for rmw_zenoh (the DDS port arithmetic limit that ROS keeps for every RMW).
DOMAIN_MAX = 232
_TOKEN = r"[A-Za-z_][A-Za-z0-9_]*"
_FQN = re.compile(rf"^(/{_TOKEN})+$")
_RELATIVE = re.compile(rf"^{_TOKEN}(/{_TOKEN})*$")


class RosNameError(ValueError):
    """A ROS 2 name that breaks the naming rules (tokens of letters, digits and ``_``, not led by a digit)."""


def namespace(text: str) -> str:
    """A node namespace, absolute: ``tb1`` and ``/tb1/`` give ``/tb1``; empty or ``/`` is the root."""
    text = text.strip()
    if text in ("", "/"):
        return "/"
    ns = "/" + text.strip("/")
    if not _FQN.match(ns):
        raise RosNameError(f"namespace {text!r} is not a ROS 2 name (letters, digits and '_' between '/')")
    return ns


def resolve(ns: str, name: str) -> str:
    """The fully qualified topic name: ``name`` if absolute, else under ``ns`` (``~`` is not supported)."""
    if name.startswith("/"):
        if not _FQN.match(name):
            raise RosNameError(f"topic {name!r} is not a ROS 2 name (letters, digits and '_' between '/')")
        return name
    if not _RELATIVE.match(name):
        raise RosNameError(f"topic {name!r} is not a ROS 2 name (letters, digits and '_' between '/')")
    return f"{namespace(ns).rstrip('/')}/{name}"


def mangle(name: str) -> str:
    """A name as it stands in a liveliness token: ``/`` as ``%``; empty or the root is ``%``."""
    return "%" if name in ("", "/") else name.replace("/", "%")


def dds_type_name(typename: str) -> str:
    """``nav_msgs/msg/Odometry`` -> ``nav_msgs::msg::dds_::Odometry_``."""
    package, kind, name = typename.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def topic_key(domain: int, fqn: str, typename: str, type_hash: str) -> str:
    """The data key expression of a topic."""
    return f"{domain}/{fqn.lstrip('/')}/{dds_type_name(typename)}/{type_hash}"


def topic_wildcard(domain: int, fqn: str) -> str:
    """Every type on topic ``fqn``: a subscriber sees samples of another type or hash too, and refuses them."""
    return f"{domain}/{fqn.lstrip('/')}/*/*"


def split_key(key: str) -> tuple[str, str]:
    """(DDS type name, type hash) of a data key expression."""
    parts = key.rsplit("/", 2)
    if len(parts) != 3:
        raise ValueError(f"{key!r} is not a ROS 2 topic key")
    return parts[1], parts[2]


class Reliability(enum.IntEnum):
    RELIABLE = 1
    BEST_EFFORT = 2


class Durability(enum.IntEnum):
    TRANSIENT_LOCAL = 1
    VOLATILE = 2


@dataclass(frozen=True)
class QoS:
    """The QoS policies btfleet uses: keep-last ``depth``, reliability and durability."""

    depth: int = 10
    reliability: Reliability = Reliability.RELIABLE
    durability: Durability = Durability.VOLATILE

    @property
    def latched(self) -> bool:
        return self.durability is Durability.TRANSIENT_LOCAL

    def token(self) -> str:
        """The QoS field of a liveliness token, e.g. ``::,10:,:,:,,`` (defaults elided, as rmw_zenoh does)."""
        rel = "" if self.reliability is Reliability.RELIABLE else str(int(self.reliability))
        dur = "" if self.durability is Durability.VOLATILE else str(int(self.durability))
        return f"{rel}:{dur}:,{self.depth}:,:,:,,"


#: ROS 2's own profiles for the topics btfleet speaks (rclcpp's defaults, SensorDataQoS, tf2 and map_server).
QOS_DEFAULT = QoS(10)
QOS_SENSOR = QoS(5, Reliability.BEST_EFFORT)
QOS_TF = QoS(100)
QOS_MAP = QoS(1, Reliability.RELIABLE, Durability.TRANSIENT_LOCAL)
QOS_CLOCK = QoS(1, Reliability.BEST_EFFORT)


class EntityKind(enum.StrEnum):
    NODE = "NN"
    PUBLISHER = "MP"
    SUBSCRIPTION = "MS"


def node_token(domain: int, zid: str, node_id: int, ns: str, name: str) -> str:
    """The liveliness token of a node (``ros2 node list`` shows ``<ns>/<name>``)."""
    return f"{ADMIN_SPACE}/{domain}/{zid}/{node_id}/{node_id}/NN/%/{mangle(ns)}/{name}"


def endpoint_token(
    domain: int, zid: str, node_id: int, entity_id: int, kind: EntityKind, ns: str, node: str,
    fqn: str, typename: str, type_hash: str, qos: QoS,
) -> str:  # fmt: skip
    """The liveliness token of a publisher or subscription (``ros2 topic list -t`` shows it)."""
    return (
        f"{ADMIN_SPACE}/{domain}/{zid}/{node_id}/{entity_id}/{kind}/%/{mangle(ns)}/{node}/"
        f"{mangle(fqn)}/{dds_type_name(typename)}/{type_hash}/{qos.token()}"
    )


def gid(token: str) -> bytes:
    """A 16-byte GID for the entity whose liveliness token is ``token`` (unique as the token is)."""
    import hashlib  # here: OpenSSL stays out of processes that never name a ROS 2 entity

    return hashlib.sha256(token.encode()).digest()[:GID_SIZE]


@dataclass(frozen=True)
class Attachment:
    """What rmw_zenoh attaches to each sample."""

    sequence: int
    source_timestamp_ns: int
    source_gid: bytes

    def encode(self) -> bytes:
        return struct.pack("<qqB", self.sequence, self.source_timestamp_ns, len(self.source_gid)) + self.source_gid

    @classmethod
    def decode(cls, data: bytes) -> Attachment:
        """Raises ``ValueError`` on a short or malformed attachment."""
        if len(data) < 17:
            raise ValueError(f"attachment of {len(data)} bytes (at least 17)")
        seq, stamp = struct.unpack_from("<qq", data)
        n, shift, i = 0, 0, 16
        while True:  # the GID's length, a LEB128 varint
            if i >= len(data) or shift > 28:
                raise ValueError("attachment: truncated GID length")
            byte = data[i]
            n |= (byte & 0x7F) << shift
            i += 1
            if byte < 0x80:
                break
            shift += 7
        if len(data) != i + n:
            raise ValueError(f"attachment: GID of {len(data) - i} bytes where the length says {n}")
        return cls(seq, stamp, bytes(data[i:]))


@dataclass
class RosSample:
    """One received sample, as it came (decoded later, on the main loop)."""

    key: str
    payload: bytes
    attachment: bytes | None
    #: ``time.monotonic()`` at arrival.
    received: float
    #: What the subscription was for (a feature name or a robot id), given by whoever subscribed.
    tag: str = ""
