"""The third-party ROS 2 side of the tests: ``zenoh-ros2-sdk`` (a pure-Python rmw_zenoh), kept offline.

The SDK clones message definitions from GitHub by default. Here it gets ``.msg`` files written from
rosbags' Jazzy type store instead (``write_msg_files``), so it computes type hashes and decodes CDR from
the real definitions without the network. ``RosPeer`` opens the SDK's one session on a test's router and
closes it (and forgets the SDK's singletons) at the end.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype

STORE = get_typestore(Stores.ROS2_JAZZY)


def _field_type(node) -> str:
    kind, desc = node
    if kind == Nodetype.BASE:
        name, bound = desc
        return f"{name}<={bound}" if bound else name
    if kind == Nodetype.NAME:
        package, _, name = desc.split("/")
        return f"{package}/{name}"
    sub, length = desc
    if kind == Nodetype.ARRAY:
        return f"{_field_type(sub)}[{length}]"
    return f"{_field_type(sub)}[<={length}]" if length else f"{_field_type(sub)}[]"


def msg_text(typename: str) -> str:
    """The ``.msg`` definition of ``typename`` as rosbags knows it (constants, then fields)."""
    consts, fields = STORE.fielddefs[typename]
    lines = [f"{ctype} {name}={value}" for name, ctype, value in consts]
    lines += [f"{_field_type(node)} {name}" for name, node in fields]
    return "\n".join(lines) + "\n"


def _dependencies(typename: str, seen: set[str]) -> None:
    if typename in seen:
        return
    seen.add(typename)

    def walk(node) -> None:
        kind, desc = node
        if kind == Nodetype.NAME:
            _dependencies(desc, seen)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            walk(desc[0])

    for _, node in STORE.fielddefs[typename][1]:
        walk(node)


def write_msg_files(root: Path, typenames) -> list[str]:
    """``<root>/<package>/msg/<Name>.msg`` for every type and everything it uses; returns the types written."""
    seen: set[str] = set()
    for t in typenames:
        _dependencies(t, seen)
    for t in sorted(seen):
        package, _, name = t.split("/")
        path = root / package / "msg" / f"{name}.msg"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(msg_text(t))
    return sorted(seen)


class RosPeer:
    """The SDK's session on ``router`` (``tcp/127.0.0.1:PORT``), with definitions from ``msg_dir``."""

    def __init__(self, router: str, msg_dir: Path) -> None:
        import zenoh_ros2_sdk
        from zenoh_ros2_sdk import message_registry, session

        host, port = router.removeprefix("tcp/").rsplit(":", 1)
        self.host, self.port = host, int(port)
        message_registry._registry = None
        message_registry.get_registry(str(msg_dir))
        session.ZenohSession._instance = None
        self.sdk = zenoh_ros2_sdk
        self.session = session.ZenohSession.get_instance(self.host, self.port)
        self._closing: list = []

    def topics(self, domain: int = 0) -> dict[str, list[str]]:
        found = self.sdk.get_topic_names_and_types(domain, self.host, self.port, timeout=1.0)
        return dict(found)

    def subscribe(self, topic: str, typename: str, *, latched: bool = False, domain: int = 0):
        """A subscription; returns (list of received messages, a lock over it)."""
        from zenoh_ros2_sdk.qos import QosDurability, QosProfile

        got: list = []
        lock = threading.Lock()

        def on_msg(msg) -> None:
            with lock:
                got.append(msg)

        qos = QosProfile(durability=QosDurability.TRANSIENT_LOCAL, history_depth=1) if latched else None
        sub = self.sdk.ROS2Subscriber(topic, typename, on_msg, domain_id=domain, router_ip=self.host,
                                      router_port=self.port, qos=qos)  # fmt: skip
        self._closing.append(sub)
        return got, lock

    def publisher(self, topic: str, typename: str, domain: int = 0):
        pub = self.sdk.ROS2Publisher(topic, typename, domain_id=domain, router_ip=self.host, router_port=self.port)
        self._closing.append(pub)
        return pub

    def close(self) -> None:
        for item in reversed(self._closing):
            item.close()
        self.session.close()
        time.sleep(0.05)
