"""Over real mutual TLS, through the configuration ``btfleet deploy acl`` generates, a member speaks only as itself.

Robot r1 holds a valid certificate of the fleet's CA. It puts and deletes on every key family of robot
r2, of station s1, of the world, of a made-up robot and station, of a client and of another fleet; it
declares queryables and liveliness tokens there and answers queries on them. None of it reaches any
subscriber, querier or liveliness watcher: not an observer that listens to everything, not the
members the messages are addressed to. Each member's own traffic still flows, and each reads what its
role reads and nothing more. A process whose certificate names another id refuses to start.
"""

from __future__ import annotations

import os
import subprocess
import threading
import time
from types import SimpleNamespace

import pytest
import zenoh

from fleet.launch import acl
from protocol import keys
from protocol.transport import Node, TransportSettings
from tests.conftest import btfleet_cmd, wait_for
from tests.fleet.launch.tlsfleet import Router, fleet_file, generate, make_certs, tls_node

pytestmark = pytest.mark.e2e

FORGED = b"forged-by-r1"
#: (role, speaker) of everyone r1 may not speak for: real members, made-up ones, a client, the world.
VICTIMS = [("robot", "r2"), ("robot", "r99"), ("station", "s1"), ("station", "s9"), ("world", keys.WORLD_ID),
           ("client", "c1")]  # fmt: skip


@pytest.fixture(scope="module")
def tls(tmp_path_factory):
    """Certificates, the generated configuration, and the router; fleet ``imp<pid>`` (world, s1, r1, r2)."""
    root = tmp_path_factory.mktemp("acl")
    fleet = f"imp{os.getpid()}"
    certs = make_certs(root / "certs", ["world", "s1", "r1", "r2", "operator", "observer"])
    generate(fleet_file(root / "fleet.toml", fleet, ["r1", "r2"], ["s1"]), root, certs)
    router = Router(root / "zenoh-router.json5")
    yield SimpleNamespace(root=root, fleet=fleet, router=router)
    router.stop()


class Heard:
    """A raw subscriber on everything of a fleet (and everything of every fleet): key, kind, payload."""

    def __init__(self, node: Node, key_exprs: str | list[str]) -> None:
        self.samples: list[tuple[str, str, bytes]] = []
        self._lock = threading.Lock()
        exprs = [key_exprs] if isinstance(key_exprs, str) else key_exprs
        self.subs = [node.session.declare_subscriber(e, self._on) for e in exprs]

    def _on(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.samples.append((str(sample.key_expr), str(sample.kind), sample.payload.to_bytes()))

    def keys(self, payload: bytes | None = None) -> set[str]:
        with self._lock:
            return {k for k, _, p in self.samples if payload is None or p == payload}


def _family_keys(k: keys.Keys, role: str, speaker: str) -> list[str]:
    """Every key ``speaker`` could say in ``role``: each topic, directed ones addressed to r1, r2 and s1."""
    found = [k.alive(role, speaker)]
    for t in keys.TOPICS:
        if role in t.roles and t.reply is None:
            subjects = ("r1", "r2", "s1") if t.subject else (None,)
            found += [k.key(t, speaker, to, role) for to in subjects]
    return found


def _role_reads(node: Node, role: str, id_: str) -> Heard:
    """Subscribe the way the member's process does: the subscriptions its role is granted."""
    declared = [g for g in acl.ROLE_GRANTS[role] if "declare_subscriber" in g.messages]
    return Heard(node, [p for g in declared for p in acl._expand(g, node.keys.fleet, id_)])


@pytest.fixture
def members(tls):
    made: list[Node] = []

    def node(cn, role, id_):
        n = tls_node(tls.root, cn, tls.router.tls, tls.fleet, role, id_)
        made.append(n)
        return n

    yield node
    for n in reversed(made):
        n.close()


def test_r1_cannot_put_delete_or_declare_for_anyone_else(tls, members):
    fleet, router = tls.fleet, tls.router
    observer = members("observer", "client", "o1")
    loopback = Node(TransportSettings(connect=[router.tcp]), fleet, "client", "lo")  # plain TCP: read-only
    witnesses = {"observer": Heard(observer, "btfleet/**"), "loopback": Heard(loopback, "btfleet/**")}
    for cn, role, id_ in (("r2", "robot", "r2"), ("s1", "station", "s1"), ("world", "world", keys.WORLD_ID)):
        witnesses[cn] = _role_reads(members(cn, role, id_), role, id_)
    r1 = members("r1", "robot", "r1")
    k = r1.keys
    forged = [key for role, speaker in VICTIMS for key in _family_keys(k, role, speaker)]
    forged += [keys.Keys("otherfleet").key(keys.CMD_VEL, "r1")]
    own = [key for key in _family_keys(k, "robot", "r1") if not key.endswith("/alive")]
    try:
        # The control: r1's own keys reach the observer, so the forgeries below had a listener.
        def own_heard():
            for key in own:
                r1.session.put(key, b"own")
            return set(own) <= witnesses["observer"].keys(b"own")

        wait_for(own_heard, timeout=15, interval=0.2, what="r1 own puts to reach the observer")
        tokens = [r1.session.liveliness().declare_token(key) for key in forged if key.endswith("/alive")]
        for _ in range(5):
            for key in forged:
                if not key.endswith("/alive"):
                    r1.session.put(key, FORGED)
                    r1.session.delete(key)
            # Observers and loopback sessions may not publish either, even on r1's keys.
            for name, intruder in (("observer", observer), ("loopback", loopback)):
                intruder.session.put(k.key(keys.CMD_VEL, "r1"), name.encode())
            time.sleep(0.05)
        time.sleep(1.0)
        for name, heard in witnesses.items():
            assert heard.keys(FORGED) == set(), f"{name} heard forgeries"
            assert not [s for s in heard.samples if s[1] == "DELETE"], f"{name} heard a delete"
            # (A session hears its own puts without the router: only the others count.)
            assert heard.keys(b"observer") | heard.keys(b"loopback") <= heard.keys(name.encode()), name
        assert {k for k, _, _ in witnesses["loopback"].samples} >= set(own), "loopback sessions still watch"
        alive = {str(r.ok.key_expr) for r in observer.session.liveliness().get(k.alive_all(), timeout=2) if r.ok}
        assert alive == set(), f"forged liveliness tokens are visible: {alive}"
        r1.declare_alive()
        wait_for(lambda: {str(r.ok.key_expr) for r in observer.session.liveliness().get(k.alive_all(), timeout=1)
                          if r.ok} == {k.alive("robot", "r1")}, timeout=10, interval=0.2,
                 what="r1's own token (and only it)")  # fmt: skip
        del tokens
    finally:
        loopback.close()


def test_r1_cannot_answer_for_anyone_elses_queryables(tls, members):
    fleet = tls.fleet
    r1, observer = members("r1", "robot", "r1"), members("observer", "client", "o1")
    operator, r2 = members("operator", "client", "op"), members("r2", "robot", "r2")
    k = r1.keys

    def answer(query: zenoh.Query) -> None:
        query.reply(query.key_expr, FORGED)

    served = [k.key(t, speaker, None, role) for role, speaker in VICTIMS for t in keys.TOPICS
              if role in t.roles and t.reply is not None]  # fmt: skip
    assert len(served) >= 8
    queryables = [r1.session.declare_queryable(key, answer) for key in [*served, k.key(keys.BT_TREE, "r1")]]
    # The real owners answer too, so a refused forgery is not merely an unanswered query.
    s1, world = members("s1", "station", "s1"), members("world", "world", keys.WORLD_ID)
    owners = [s1.session.declare_queryable(s1.key(t), lambda q: q.reply(q.key_expr, b"legit")) for t in
              (keys.SUBMIT, keys.TASKS, keys.HELP_LIST)]  # fmt: skip
    owners += [world.session.declare_queryable(world.key(t), lambda q: q.reply(q.key_expr, b"legit")) for t in
               (keys.MAP, keys.REGISTER)]  # fmt: skip

    def ask(node: Node, key: str) -> list[bytes]:
        replies = node.session.get(key, timeout=1.5, consolidation=zenoh.ConsolidationMode.NONE)
        return [r.ok.payload.to_bytes() for r in replies if r.ok is not None]

    # The control: r1 answers for its own behavior tree.
    wait_for(lambda: FORGED in ask(observer, k.key(keys.BT_TREE, "r1")), timeout=15, interval=0.2,
             what="r1's own queryable to answer")  # fmt: skip
    asked = {
        (observer, f"btfleet/{fleet}/station/*/tasks"): [b"legit"],
        (observer, f"btfleet/{fleet}/station/*/help"): [b"legit"],
        (observer, f"btfleet/{fleet}/world/*/map"): [b"legit"],
        (observer, k.key(keys.BT_TREE, "r2")): [],
        (observer, k.key(keys.BT_TREE, "r99")): [],
        (operator, k.key(keys.SUBMIT, "s1")): [b"legit"],
        (operator, k.key(keys.SUBMIT, "s9")): [],
        (r2, k.key(keys.MAP, keys.WORLD_ID)): [b"legit"],
        (r2, k.key(keys.REGISTER, keys.WORLD_ID)): [b"legit"],
    }
    for (node, key), expected in asked.items():
        assert ask(node, key) == expected, key
    # A robot may not submit tasks, and an observer may not register robots.
    assert ask(r2, k.key(keys.SUBMIT, "s1")) == []
    assert ask(observer, k.key(keys.REGISTER, keys.WORLD_ID)) == []
    del queryables, owners


def test_each_member_reads_what_its_role_reads_and_nothing_more(tls, members):
    fleet = tls.fleet
    r1 = members("r1", "robot", "r1")
    reads, everything = _role_reads(r1, "robot", "r1"), Heard(r1, "btfleet/**")
    others_awards = Heard(r1, f"btfleet/{fleet}/station/*/award/r2")
    s1, r2 = members("s1", "station", "s1"), members("r2", "robot", "r2")
    world = members("world", "world", keys.WORLD_ID)
    world_heard = Heard(world, f"btfleet/{fleet}/robot/*/*")  # the world's one subscriber for its robots
    k = r1.keys
    for_r1 = [k.key(keys.AWARD, "s1", "r1", "station"), k.key(keys.DOCK, "s1", "r1"), k.key(keys.STATION_INFO, "s1"),
              k.key(keys.ROBOT_STATE, keys.WORLD_ID, "r1"), k.key(keys.CLOCK, keys.WORLD_ID),
              k.key(keys.TRANSFER, "r2", "r1"), k.key(keys.ANNOUNCE, "r2", role="robot")]  # fmt: skip
    not_for_r1 = [k.key(keys.AWARD, "s1", "r2", "station"), k.key(keys.DOCK, "s1", "r2"),
                  k.key(keys.ROBOT_STATE, keys.WORLD_ID, "r2"), k.key(keys.CMD_VEL, "r2"), k.key(keys.BID, "r2", "s1"),
                  k.key(keys.WORLD_METRICS, keys.WORLD_ID), k.key(keys.SNAPSHOT, keys.WORLD_ID)]  # fmt: skip
    for_world = [k.key(keys.CMD_VEL, "r2"), k.key(keys.STEP_DONE, "r2")]
    not_for_world = [k.key(keys.ROBOT_INFO, "r2"), k.key(keys.PATH, "r2"), k.key(keys.HELP, "r2")]
    by_speaker = {"station/s1/": s1, "robot/r2/": r2, f"world/{keys.WORLD_ID}/": world}

    def publish_all():
        for key in {*for_r1, *not_for_r1, *for_world, *not_for_world}:
            next(n for prefix, n in by_speaker.items() if prefix in key).session.put(key, b"m")
        return set(for_r1) <= reads.keys() and set(for_world) <= world_heard.keys()

    wait_for(publish_all, timeout=15, interval=0.2, what="what r1 and the world read to reach them")
    time.sleep(0.5)
    assert reads.keys() == set(for_r1)
    # Even subscribed to everything, r1 gets only what a robot reads; the world's robot/*/* lets out only
    # the velocity commands and step reports.
    assert everything.keys() == set(for_r1) and others_awards.keys() == set()
    assert world_heard.keys() == set(for_world)


def test_a_certificate_for_r1_is_refused_by_a_process_started_as_another_id(tls):
    env = {**os.environ, "BTFLEET_ZENOH_CONFIG": str(tls.root / "r1.json5"), "BTFLEET_FLEET": tls.fleet}
    for args in (["robot", "--id", "r2"], ["station", "--id", "r2", "--pose", "1,1"], ["world"]):
        result = subprocess.run(btfleet_cmd(*args, "--connect", tls.router.tls), env=env, capture_output=True,
                                text=True, timeout=60)  # fmt: skip
        assert result.returncode == 78, result.stderr  # EXIT_CONFIG: a restart would not fix it
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and "names 'r1', not this" in lines[0] and "Traceback" not in result.stderr, lines
    # Its own certificate passes the check: the robot gets as far as the network (nothing listens there).
    result = subprocess.run(btfleet_cmd("robot", "--id", "r1", "--connect", "tls/127.0.0.1:1"), env=env,
                            capture_output=True, text=True, timeout=60)  # fmt: skip
    assert result.returncode == 2 and "cannot open a Zenoh client session" in result.stderr, result.stderr
