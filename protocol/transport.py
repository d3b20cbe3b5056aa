"""The one place that opens Zenoh sessions, plus the per-process inbox and node.

Settings come from CLI options and ``BTFLEET_*`` environment variables.
Multicast scouting is off unless asked for: endpoints are explicit.

Zenoh calls back on its own threads: subscribers on its network thread, in arrival order
(``indirect=False``), queryables and liveliness on Python threads of their own. ``Inbox``
turns those callbacks into one ordered, thread-safe queue that the process's single main
loop drains; payloads are decoded there, and bad ones are logged, counted and dropped.
"""

from __future__ import annotations

import collections
import json
import logging
import os
import re
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import zenoh

from .codec import ProtocolError, decode, encode
from .keys import KeyGrammarError, KeyParts, Keys, Topic
from .loss import loss_filter_from_env, message_faults_from_env
from .messages import Message

log = logging.getLogger("btfleet.transport")

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
#: Where a peer or router session listens when no endpoint is given: loopback only.
LOOPBACK_LISTEN = {"peer": "tcp/127.0.0.1:0", "router": DEFAULT_ROUTER}
MODES = ("client", "peer", "router")
#: Log the first this-many rejections of each kind, then every hundredth.
LOG_FIRST = 10


#: Exit status of every command that cannot open its session or reach the router.
EXIT_UNREACHABLE = 2
#: Exit status of a process whose configuration a restart would not fix (its listen endpoint is in use, say):
#: sysexits' EX_CONFIG. Supervisors do not restart it.
EXIT_CONFIG = 78
_RUST_SOURCE = re.compile(r"\s+at\s+\S+\.rs:\d+\.?")


class TransportError(RuntimeError):
    """Settings that cannot open a session, with the reason. ``exit_code`` is the status a command exits
    with: ``EXIT_CONFIG`` for settings a restart would not fix (the default), ``EXIT_UNREACHABLE`` when
    the session could not be opened (no router answers)."""

    def __init__(self, message: str, exit_code: int = EXIT_CONFIG) -> None:
        super().__init__(message)
        self.exit_code = exit_code


def zenoh_reason(exc: BaseException) -> str:
    """Zenoh's error text without the Rust source locations it appends (``at /root/.cargo/...rs:61.``)."""
    return _RUST_SOURCE.sub("", str(exc)).strip()


def _split(value: str | None) -> list[str]:
    return [v.strip() for v in (value or "").split(",") if v.strip()]


@dataclass
class TransportSettings:
    """How a process joins Zenoh. ``from_env`` reads ``BTFLEET_MODE``, ``BTFLEET_CONNECT``,
    ``BTFLEET_LISTEN``, ``BTFLEET_MULTICAST``, ``BTFLEET_LEASE_MS`` and ``BTFLEET_ZENOH_CONFIG``."""

    mode: str = "client"
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    multicast: bool = False
    #: Transport lease in ms: how long a hung peer stays "alive". Zenoh's default is 10 s.
    lease_ms: int | None = None
    #: A Zenoh JSON5 configuration file to start from (TLS certificates, access control); the
    #: settings above override it. See deploy/zenoh-router.json5 and deploy/zenoh-client.json5.
    config_file: str | None = None

    @classmethod
    def from_env(cls, env: dict[str, str] | None = None, **overrides: Any) -> TransportSettings:
        env = os.environ if env is None else env
        settings = cls(
            mode=env.get("BTFLEET_MODE", "client"),
            connect=_split(env.get("BTFLEET_CONNECT")),
            listen=_split(env.get("BTFLEET_LISTEN")),
            multicast=env.get("BTFLEET_MULTICAST", "0").lower() in ("1", "true", "yes", "on"),
            lease_ms=int(env["BTFLEET_LEASE_MS"]) if env.get("BTFLEET_LEASE_MS") else None,
            config_file=env.get("BTFLEET_ZENOH_CONFIG") or None,
        )
        for name, value in overrides.items():
            if value not in (None, [], ()):
                setattr(settings, name, list(value) if isinstance(value, tuple) else value)
        settings.validate()
        return settings

    def validate(self) -> None:
        if self.mode not in MODES:
            raise TransportError(f"unknown Zenoh mode {self.mode!r}: use one of {', '.join(MODES)}")
        for endpoint in [*self.connect, *self.listen]:
            if "/" not in endpoint:
                raise TransportError(f"endpoint {endpoint!r} needs a protocol, e.g. tcp/127.0.0.1:7447")
        if self.lease_ms is not None and not 100 <= self.lease_ms <= 600_000:
            raise TransportError(f"lease {self.lease_ms} ms is out of range 100..600000")

    def environment(self) -> dict[str, str]:
        """These settings as ``BTFLEET_*`` variables, for child processes."""
        env = {"BTFLEET_MODE": self.mode, "BTFLEET_CONNECT": ",".join(self.connect)}
        if self.listen:
            env["BTFLEET_LISTEN"] = ",".join(self.listen)
        if self.lease_ms:
            env["BTFLEET_LEASE_MS"] = str(self.lease_ms)
        if self.config_file:
            env["BTFLEET_ZENOH_CONFIG"] = self.config_file
        return env

    def zenoh_config(self) -> zenoh.Config:
        self.validate()
        # A configuration file may name its own endpoints: then there is no default router.
        connect = self.connect or ([DEFAULT_ROUTER] if self.mode == "client" and not self.config_file else [])
        cfg = self._base_config()
        cfg.insert_json5("mode", json.dumps(self.mode))
        cfg.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast))
        # Without this a session waits 500 ms for scouting before it opens.
        cfg.insert_json5("scouting/delay", "0")
        if connect:
            cfg.insert_json5("connect/endpoints", json.dumps(connect))
        if self.listen:
            cfg.insert_json5("listen/endpoints", json.dumps(self.listen))
        elif self.mode != "client" and not self.config_file:
            # Zenoh's own default listens on every interface (tcp/[::]:0, a router on [::]:7447): btfleet
            # listens on loopback unless told otherwise.
            cfg.insert_json5("listen/endpoints", json.dumps([LOOPBACK_LISTEN[self.mode]]))
        if self.mode != "client":
            # Peers behind a router hear each other only through gossip.
            cfg.insert_json5("scouting/gossip/enabled", "true")
        # Zenoh drops a message whose link queue stays full for 1 ms. In an auction burst (50 robots
        # bidding for 40 tasks at one step) a busy station's link stays full longer, and a bid lost there
        # reaches it only when re-sent: a lockstep run then diverges. Wait up to 100 ms, with more room.
        cfg.insert_json5("transport/link/tx/queue/congestion_control/drop/wait_before_drop", "100000")
        cfg.insert_json5("transport/link/tx/queue/size/data", "8")
        if self.lease_ms:
            cfg.insert_json5("transport/link/tx/lease", str(self.lease_ms))
            cfg.insert_json5("transport/link/tx/keep_alive", "4")
        return cfg

    def _base_config(self) -> zenoh.Config:
        if not self.config_file:
            return zenoh.Config()
        try:
            return zenoh.Config.from_file(self.config_file)
        except (zenoh.ZError, OSError, ValueError) as exc:
            raise TransportError(f"bad Zenoh configuration file {self.config_file}: {exc}") from exc


def open_session(settings: TransportSettings) -> zenoh.Session:
    """Open a Zenoh session; a failure names the endpoints it tried."""
    try:
        return zenoh.open(settings.zenoh_config())
    except zenoh.ZError as exc:
        where = ", ".join(settings.connect or settings.listen) or "(no endpoints)"
        reason = f"cannot open a Zenoh {settings.mode} session on {where}: {zenoh_reason(exc)}"
        raise TransportError(reason, EXIT_UNREACHABLE) from exc


def certificate_name_of(role: str, id_: str) -> str:
    """The TLS certificate common name a member must show: its id, and ``world`` for the (one) world."""
    return "world" if role == "world" else id_


def check_certificate(settings: TransportSettings, role: str, id_: str) -> None:
    """Refuse a process whose configured TLS certificate names someone else: the router would grant it
    that identity's rights, and the mistake would show only at the first denied put."""
    fields = ("connect_certificate",) if settings.mode == "client" else ("connect_certificate", "listen_certificate")
    cfg = settings._base_config() if settings.config_file else None
    for name in fields if cfg is not None else ():
        path = json.loads(cfg.get_json(f"transport/link/tls/{name}") or "null")
        if not path:
            continue
        import ssl  # only with a certificate: OpenSSL is 3 MB of every process's resident set

        try:  # CPython's own PEM decoder (what getpeercert uses): no extra dependency in every process
            subject = ssl._ssl._test_decode_cert(path)["subject"]  # type: ignore[attr-defined]
        except (OSError, ssl.SSLError, ValueError, KeyError) as exc:
            raise TransportError(f"cannot read the TLS certificate {path}: {exc}") from None
        cn = next((v for rdn in subject for k, v in rdn if k == "commonName"), None)
        expected = certificate_name_of(role, id_)
        if cn != expected:
            what = "name" if role == "world" else "--id"
            raise TransportError(
                f"TLS certificate {path} names {cn!r}, not this {role}'s {what} {expected!r}: "
                "each process shows its own certificate (common name = its id)"
            )


@dataclass
class Envelope:
    """One received message: its key, parsed key parts and decoded message.

    ``query`` is set for queryable requests; answer with ``Node.reply``.
    """

    key: str
    parts: KeyParts
    msg: Message
    query: Any = None


@dataclass
class LivelinessChange:
    """A liveliness token that appeared (``alive``) or vanished."""

    key: str
    role: str
    id: str
    alive: bool


class Inbox:
    """Thread-safe, ordered queue of raw samples, decoded when the main loop drains it."""

    def __init__(self, keys: Keys, name: str = "") -> None:
        self.keys = keys
        self.name = name
        self._queue: collections.deque = collections.deque()
        self._wakeup = threading.Event()
        self.received = 0
        #: Rejected payloads counted by reason class: "<topic>: <type>".
        self.rejected: collections.Counter[str] = collections.Counter()

    # Zenoh threads call these -------------------------------------------------
    def on_sample(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            return
        self._queue.append((str(sample.key_expr), sample.payload.to_bytes(), None))
        self._wakeup.set()

    def on_query(self, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        self._queue.append((str(query.key_expr), payload, query))
        self._wakeup.set()

    def on_liveliness(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        parts = key.split("/")
        alive = sample.kind == zenoh.SampleKind.PUT
        if len(parts) == 5:
            self._queue.append((key, LivelinessChange(key, parts[2], parts[3], alive), None))
            self._wakeup.set()

    def put(self, item: Any) -> None:
        """An item another vocabulary received (a ROS 2 sample): it keeps its place in arrival order."""
        self._queue.append(("", item, None))
        self._wakeup.set()

    # The main loop calls these -----------------------------------------------
    def wait(self, timeout: float | None = None) -> bool:
        """Block until something arrives (or ``timeout`` seconds pass)."""
        got = self._wakeup.wait(timeout)
        self._wakeup.clear()
        return got or bool(self._queue)

    def __len__(self) -> int:
        return len(self._queue)

    def drain(self, limit: int | None = None) -> list[Envelope | LivelinessChange]:
        """Everything received so far (at most ``limit`` items), in arrival order; malformed payloads are
        dropped and counted."""
        out: list[Envelope | LivelinessChange] = []
        while self._queue and (limit is None or len(out) < limit):
            key, payload, query = self._queue.popleft()
            if not isinstance(payload, bytes):  # a LivelinessChange, or an item given to ``put``
                out.append(payload)
                continue
            self.received += 1
            envelope = self._decode(key, payload, query)
            if envelope is not None:
                out.append(envelope)
        return out

    def _decode(self, key: str, payload: bytes, query: Any) -> Envelope | None:
        try:
            parts = self.keys.parse(key)
            return Envelope(key, parts, decode(payload, parts.topic.type, key), query)
        except (ProtocolError, KeyGrammarError) as exc:
            kind = type(exc).__name__
            where = f"{key.split('/')[4] if key.count('/') >= 4 else key}: {kind}"
            self.rejected[where] += 1
            n = self.rejected[where]
            # Every one is counted; the first few of each kind are logged, then every hundredth, so a
            # flood of bad input cannot flood the log.
            if n <= LOG_FIRST or n % 100 == 0:
                log.warning("%s dropped a message (%d %s so far): %s", self.name or "inbox", n, where, exc)
            if query is not None:
                _reply_error(query, str(exc))
            return None


def _reply_error(query: Any, text: str) -> None:
    from .messages import ErrorReply

    try:
        query.reply(query.key_expr, encode(ErrorReply(error=text)))
    finally:
        query.drop()


class Node:
    """One process's presence in a fleet: its session, keys, liveliness and inbox.

    ``Node(settings, "demo", "robot", "r1")`` opens a session; ``publish``,
    ``subscribe``, ``serve``, ``query`` and ``reply`` speak in topics, never raw keys.
    """

    def __init__(self, settings: TransportSettings, fleet: str, role: str, id_: str) -> None:
        self.keys = Keys(fleet)
        self.role, self.id = role, id_
        self.session = open_session(settings)
        self.inbox = Inbox(self.keys, f"{role} {id_}")
        self.sent = 0
        self._declared: list[Any] = []
        self._publishers: dict[str, Any] = {}
        self._keys: dict[tuple, str] = {}
        #: Test-only hook: called with (key, payload); returning False drops the message.
        #: ``BTFLEET_TEST_LOSS`` installs a seeded loss filter here (protocol.loss).
        self.send_filter: Callable[[str, bytes], bool] | None = loss_filter_from_env(f"{role}/{id_}")
        #: Test-only hook: called with (key, payload), returns the messages to put now (drop, delay,
        #: reorder). ``BTFLEET_TEST_FAULTS`` installs protocol.loss.MessageFaults here.
        self.send_faults: Callable[[str, bytes], list[tuple[str, bytes]]] | None = message_faults_from_env(
            f"{role}/{id_}"
        )

    def key(self, topic: Topic, subject: str | None = None) -> str:
        # Built and checked once per (topic, subject): a process publishes the same few keys every step.
        key = self._keys.get((topic.name, subject, topic.roles))
        if key is None:
            role = self.role if self.role in topic.roles else None
            key = self._keys[(topic.name, subject, topic.roles)] = self.keys.key(topic, self.id, subject, role)
        return key

    def publish(self, topic: Topic, msg: Message, subject: str | None = None) -> None:
        """Publish ``msg`` on the key this node speaks for ``topic``."""
        if not isinstance(msg, topic.type):
            raise TypeError(f"topic {topic.name!r} carries {topic.type.__name__}, not {type(msg).__name__}")
        key = self.key(topic, subject)
        payload = encode(msg)
        if self.send_filter is not None and not self.send_filter(key, payload):
            return
        for k, p in self.send_faults(key, payload) if self.send_faults is not None else [(key, payload)]:
            publisher = self._publishers.get(k)
            if publisher is None:
                publisher = self._publishers[k] = self.session.declare_publisher(k)
            publisher.put(p)
            self.sent += 1

    def subscribe(self, key_exprs: str | Iterable[str]) -> None:
        """Deliver samples on these key expressions into this node's inbox.

        The inbox is fed on Zenoh's network thread (``indirect=False``), not on a Python thread per
        subscriber: samples of all subscribers then reach the inbox in the order they arrived, so a bid
        published before its robot's StepDone is never behind the clock that StepDone released.
        """
        handler = zenoh.handlers.Callback(self.inbox.on_sample, indirect=False)
        for key_expr in [key_exprs] if isinstance(key_exprs, str) else key_exprs:
            self._declared.append(self.session.declare_subscriber(key_expr, handler))

    def watch_liveliness(self, role: str = "*") -> None:
        """Deliver appearing and vanishing liveliness tokens (current ones included) into the inbox."""
        self._declared.append(
            self.session.liveliness().declare_subscriber(
                self.keys.alive_all(role), self.inbox.on_liveliness, history=True
            )
        )

    def declare_alive(self) -> None:
        """Declare this process's liveliness token; it vanishes when the process dies."""
        self._declared.append(self.session.liveliness().declare_token(self.keys.alive(self.role, self.id)))

    def serve(self, topic: Topic) -> None:
        """Declare the queryable this node serves for ``topic``; requests arrive in the inbox."""
        self._declared.append(self.session.declare_queryable(self.key(topic), self.inbox.on_query))

    def reply(self, envelope: Envelope, msg: Message) -> None:
        """Answer a queryable request taken from the inbox."""
        try:
            envelope.query.reply(envelope.query.key_expr, encode(msg))
        finally:
            envelope.query.drop()

    def query(
        self, topic: Topic, speaker: str, request: Message, timeout: float = 2.0, role: str | None = None
    ) -> list[Message]:
        """Ask the queryable(s) of ``speaker`` (``"*"`` for all) and decode every answer.

        An answer of the wrong type comes back as ``ErrorReply``; undecodable ones raise ``ProtocolError``.
        """
        from .messages import ErrorReply

        key = self.keys.key(topic, speaker, None, role)
        answers: list[Message] = []
        # No consolidation: several speakers answer on the same (wildcard) key, and each answer counts.
        replies = self.session.get(
            key, payload=encode(request), timeout=timeout, consolidation=zenoh.ConsolidationMode.NONE
        )
        for reply in replies:
            if reply.ok is None:
                answers.append(ErrorReply(error=f"query {key} failed: {reply.err.payload.to_string()}"))
                continue
            data, rkey = reply.ok.payload.to_bytes(), str(reply.ok.key_expr)
            try:
                answers.append(decode(data, topic.reply, rkey))
            except ProtocolError:
                answers.append(decode(data, ErrorReply, rkey))
        return answers

    def close(self) -> None:
        """Undeclare everything and close the session (an open session can hang the exit)."""
        for item in reversed(self._declared + list(self._publishers.values())):
            try:
                item.undeclare()
            except Exception:  # already gone with a dying session
                pass
        self._declared.clear()
        self._publishers.clear()
        self.session.close()

    def __enter__(self) -> Node:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
