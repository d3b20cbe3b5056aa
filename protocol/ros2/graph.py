"""A process's presence in a ROS 2 graph over its own Zenoh session: nodes, publishers and subscriptions.

``RosGraph(session, domain)`` is what rmw_zenoh calls a context: entity ids count up across its nodes and
every entity declares its liveliness token (``names``), so ROS 2 tools list btfleet's nodes and topics.
Publishers attach rmw_zenoh's attachment to each sample; a latched (transient local) publisher is a
zenoh-ext AdvancedPublisher with a cache, and a latched subscription an AdvancedSubscriber that asks late
publishers for their history, as rmw_zenoh does.

Subscriptions listen on every type of their topic (``<domain>/<topic>/*/*``) and only enqueue what they
receive (``RosSample``, from a Zenoh thread); the process's main loop reads it with ``read``, which
refuses a sample of another type or type hash, or malformed CDR, with ``RosInputError``.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable

import zenoh
import zenoh.ext

from . import messages, names
from .names import QoS, Reliability, RosSample

#: Sporadic heartbeat of a reliable latched publisher (rmw_zenoh: lets subscribers recover a lost sample).
HEARTBEAT_S = 1.0


class RosInputError(ValueError):
    """A sample refused: ``kind`` is ``type``, ``type hash`` or ``malformed CDR``."""

    def __init__(self, kind: str, text: str) -> None:
        super().__init__(text)
        self.kind = kind


def read(sample: RosSample, typenames: tuple[str, ...]):
    """The message in ``sample`` if its key names one of ``typenames`` with that type's RIHS01 hash."""
    try:
        dds, type_hash = names.split_key(sample.key)
    except ValueError as exc:
        raise RosInputError("type", str(exc)) from None
    for typename in typenames:
        if names.dds_type_name(typename) == dds:
            expected = messages.TYPE_HASH[typename]
            if type_hash != expected:
                text = f"{typename} with type hash {type_hash[:20]}..., not {expected[:20]}..."
                raise RosInputError("type hash", text)
            try:
                return messages.decode(sample.payload, typename)
            except messages.RosDecodeError as exc:
                raise RosInputError("malformed CDR", str(exc)) from None
    raise RosInputError("type", f"type {dds}, expected {' or '.join(typenames)}")


class RosGraph:
    """The ROS 2 entities of one process on one Zenoh session (the session stays the caller's)."""

    def __init__(self, session: zenoh.Session, domain: int) -> None:
        if not 0 <= domain <= names.DOMAIN_MAX:
            raise ValueError(f"ROS domain {domain} is not in 0..{names.DOMAIN_MAX}")
        self.session, self.domain = session, domain
        self.zid = str(session.info.zid())
        self._ids = itertools.count()
        self._declared: list = []

    def node(self, ns: str, name: str) -> RosNode:
        return RosNode(self, names.namespace(ns), name)

    def _token(self, key: str) -> None:
        self._declared.append(self.session.liveliness().declare_token(key))

    def close(self) -> None:
        """Undeclare every token, publisher and subscriber (a ROS 2 tool then sees the nodes go)."""
        for item in reversed(self._declared):
            try:
                item.undeclare()
            except Exception:  # the session may already be closed
                pass
        self._declared.clear()


class RosNode:
    """One ROS 2 node: ``ros2 node list`` shows ``<namespace>/<name>``."""

    def __init__(self, graph: RosGraph, ns: str, name: str) -> None:
        self.graph, self.ns, self.name = graph, ns, name
        self.id = next(graph._ids)
        graph._token(names.node_token(graph.domain, graph.zid, self.id, ns, name))

    def _endpoint(self, kind: names.EntityKind, fqn: str, typename: str, qos: QoS) -> str:
        g = self.graph
        token = names.endpoint_token(g.domain, g.zid, self.id, next(g._ids), kind, self.ns, self.name, fqn,
                                     typename, messages.TYPE_HASH[typename], qos)  # fmt: skip
        g._token(token)
        return token

    def publisher(self, topic: str, typename: str, qos: QoS = names.QOS_DEFAULT) -> RosPublisher:
        """A publisher on ``topic`` (relative names are under the node's namespace)."""
        fqn = names.resolve(self.ns, topic)
        token = self._endpoint(names.EntityKind.PUBLISHER, fqn, typename, qos)
        key = names.topic_key(self.graph.domain, fqn, typename, messages.TYPE_HASH[typename])
        return RosPublisher(self.graph, key, qos, names.gid(token))

    def subscription(self, topic: str, typename: str, sink: Callable[[RosSample], None], tag: str = "",
                     qos: QoS = names.QOS_DEFAULT) -> str:  # fmt: skip
        """Deliver every sample on ``topic`` (any type: ``read`` refuses the wrong ones) to ``sink``, from a Zenoh
        thread. Returns the fully qualified topic name."""
        g = self.graph
        fqn = names.resolve(self.ns, topic)
        self._endpoint(names.EntityKind.SUBSCRIPTION, fqn, typename, qos)

        def on_sample(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.DELETE:
                return
            att = sample.attachment
            sink(RosSample(str(sample.key_expr), sample.payload.to_bytes(), att.to_bytes() if att is not None else None,
                           time.monotonic(), tag))  # fmt: skip

        key = names.topic_wildcard(g.domain, fqn)
        if qos.latched:
            sub = zenoh.ext.declare_advanced_subscriber(
                g.session, key, on_sample,
                history=zenoh.ext.HistoryConfig(detect_late_publishers=True, max_samples=qos.depth),
                recovery=zenoh.ext.RecoveryConfig(heartbeat=True, periodic_queries=None),
                subscriber_detection=True,
            )  # fmt: skip
        else:
            sub = g.session.declare_subscriber(key, zenoh.handlers.Callback(on_sample, indirect=False))
        g._declared.append(sub)
        return fqn


class RosPublisher:
    """Publishes CDR with rmw_zenoh's attachment (sequence number from 1, source timestamp, GID)."""

    def __init__(self, graph: RosGraph, key: str, qos: QoS, gid: bytes) -> None:
        self.key, self.gid, self.seq = key, gid, 0
        reliable = qos.reliability is Reliability.RELIABLE
        options = dict(
            congestion_control=zenoh.CongestionControl.DROP,
            reliability=zenoh.Reliability.RELIABLE if reliable else zenoh.Reliability.BEST_EFFORT,
        )
        if qos.latched:
            miss = zenoh.ext.MissDetectionConfig(heartbeat=None, sporadic_heartbeat=HEARTBEAT_S) if reliable else None
            self._pub = zenoh.ext.declare_advanced_publisher(
                graph.session, key, cache=zenoh.ext.CacheConfig(qos.depth), publisher_detection=True,
                sample_miss_detection=miss, **options,
            )  # fmt: skip
        else:
            self._pub = graph.session.declare_publisher(key, **options)
        graph._declared.append(self._pub)
        self._encoding = zenoh.Encoding("application/cdr")

    def put(self, msg) -> None:
        self.put_bytes(messages.encode(msg))

    def put_bytes(self, payload: bytes) -> None:
        self.seq += 1
        attachment = names.Attachment(self.seq, time.time_ns(), self.gid).encode()
        self._pub.put(payload, encoding=self._encoding, attachment=attachment)
