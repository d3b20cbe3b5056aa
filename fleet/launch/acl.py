"""Least privilege for a fleet: the Zenoh router's access control, generated from a fleet file's members.

Every key says who speaks (``btfleet/<fleet>/<role>/<speaker>/<topic>[/<subject>]``, ``protocol.keys``),
so each TLS identity (certificate common name = its id; the world's is ``world``) is granted:

- **publish**: puts on its own keys only, for the topics its role speaks (``protocol.keys.TOPICS``);
- **alive**: its own liveliness token;
- **serve**: queryables on its own keys, and replies to the queries that reach them;
- **read**: subscriptions, and the samples let out to it, on what its role reads and nothing more;
- **ask**: the queries its role makes (the world's map and registrations);
- **watch**: the liveliness tokens its role follows.

Observers keep the read-only rights of ``deploy/zenoh-router.json5``; operators may also submit tasks;
the routers' own links carry everything. Loopback TCP sessions are observers. The default is deny.
``ROLE_GRANTS`` is the one statement of these rules: the router configuration and the table in
``docs/security.md`` are both generated from it.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from fleet.launch.spec import Plan
from protocol import keys
from protocol.keys import Topic, check_name
from protocol.transport import certificate_name_of

MEMBER_ROLES = ("world", "station", "robot")
#: Certificate names of the identities that are not fleet members, unless told otherwise.
ROUTERS, OPERATORS, OBSERVERS = ("router-a", "router-b"), ("operator",), ("observer",)
#: Zenoh's own names of what a rule can allow (Zenoh 1.x access control).
_DECLARE_ALL = ("declare_subscriber", "declare_queryable", "liveliness_token", "declare_liveliness_subscriber")
#: Read-only queryables (none changes anything): what observers may ask.
READ_ONLY = (keys.MAP, keys.TASKS, keys.HELP_LIST, keys.BT_TREE)


class AclError(ValueError):
    """A fleet whose members cannot be given an access control (the message names what is wrong)."""


@dataclass(frozen=True)
class Grant:
    """One kind of right of a role: Zenoh messages in one flow, on key patterns under ``btfleet/<fleet>/``.

    ``{id}`` in a pattern is the member's speaker id (``main`` for the world)."""

    what: str
    flow: str
    messages: tuple[str, ...]
    keys: tuple[str, ...]


@dataclass(frozen=True)
class Member:
    """One fleet member: its fleet, role, speaker id, and the certificate common name it must show."""

    fleet: str
    role: str
    id: str
    process: str = ""

    @property
    def cn(self) -> str:
        return certificate_name_of(self.role, self.id)


def _own(role: str, topic: Topic) -> str:
    return f"{role}/{{id}}/{topic.name}" + ("/*" if topic.subject else "")


def _from(role: str, topic: Topic, to_me: bool = False) -> str:
    """``role/*/topic``, or ``role/*/topic/{id}`` for a directed message addressed to the member."""
    return f"{role}/*/{topic.name}" + ("/{id}" if to_me else "/*" if topic.subject else "")


def _speaks(role: str) -> tuple[str, ...]:
    return tuple(_own(role, t) for t in keys.TOPICS if role in t.roles and t.reply is None)


def _serves(role: str) -> tuple[Topic, ...]:
    return tuple(t for t in keys.TOPICS if role in t.roles and t.reply is not None)


def _grants(
    role: str, reads: Sequence[str], asks: Sequence[Topic], watches: Sequence[str], declares: Sequence[str] = ()
) -> list[Grant]:
    """A role's grants; ``declares`` are the subscriptions it may declare when they differ from ``reads``."""
    served = _serves(role)
    # A query on role/*/topic reaches every queryable of that topic, and Node.reply answers on the query's key.
    answers = tuple(p for t in served for p in (f"{role}/{{id}}/{t.name}", f"{role}/*/{t.name}"))
    grants = [
        Grant("publish", "ingress", ("put",), _speaks(role)),
        Grant("alive", "ingress", ("liveliness_token",), (f"{role}/{{id}}/alive",)),
        Grant("serve", "ingress", ("declare_queryable",), tuple(f"{role}/{{id}}/{t.name}" for t in served)),
        Grant("serve", "egress", ("query",), answers),
        Grant("serve", "ingress", ("reply",), answers),
        Grant("read", "ingress", ("declare_subscriber",), tuple(declares or reads)),
        Grant("read", "egress", ("put",), tuple(reads)),
        Grant("ask", "ingress", ("query",), tuple(f"world/{keys.WORLD_ID}/{t.name}" for t in asks)),
        Grant("ask", "egress", ("reply",), tuple(f"world/{keys.WORLD_ID}/{t.name}" for t in asks)),
        Grant("watch", "ingress", ("declare_liveliness_subscriber", "liveliness_query"), tuple(watches)),
        Grant("watch", "egress", ("liveliness_token",), tuple(watches)),
    ]
    return [g for g in grants if g.keys]


_WORLD = f"world/{keys.WORLD_ID}"
_CLOCK = f"{_WORLD}/{keys.CLOCK.name}"
#: Task statuses, stations' and robots': every station and robot follows both.
_STATUSES = (_from("station", keys.TASK_STATUS), _from("robot", keys.TASK_STATUS))
#: What each member role may do. What a role reads mirrors the subscriptions of its process
#: (robot_agent.agent, station.server, world_server.server); the fleet test proves nothing is missing.
ROLE_GRANTS: dict[str, list[Grant]] = {
    "world": _grants(
        "world",
        reads=(_from("robot", keys.CMD_VEL), *(_from(r, keys.STEP_DONE) for r in ("robot", "station", "client"))),
        # One subscriber on robot/*/* keeps a robot's cmd_vel and step_done in order; only those two are let out.
        declares=("robot/*/*", _from("station", keys.STEP_DONE), _from("client", keys.STEP_DONE)),
        asks=(),
        watches=("robot/*/alive", "station/*/alive"),
    ),
    "station": _grants(
        "station",
        reads=(
            _CLOCK,
            f"{_WORLD}/{keys.WORLD_EVENT.name}",
            *(_from("robot", t, to_me=True) for t in (keys.BID, keys.AWARD_ACK, keys.PROGRESS, keys.DOCK_REQUEST)),
            _from("robot", keys.HELP),
            _from("robot", keys.ROBOT_INFO),
            *_STATUSES,
            _from("robot", keys.ANNOUNCE),
        ),
        asks=(keys.MAP,),
        watches=("robot/*/alive",),
    ),
    "robot": _grants(
        "robot",
        reads=(
            _CLOCK,
            f"{_WORLD}/{keys.ROBOT_STATE.name}/{{id}}",
            _from("station", keys.ANNOUNCE),
            _from("robot", keys.ANNOUNCE),
            _from("station", keys.AWARD, to_me=True),
            *(_from("robot", t, to_me=True) for t in (keys.AWARD, keys.BID, keys.AWARD_ACK)),
            *(_from("robot", t, to_me=True) for t in (keys.TRANSFER, keys.TRANSFER_ACK)),
            *_STATUSES,
            _from("station", keys.DOCK, to_me=True),
            _from("station", keys.STATION_INFO),
            _from("robot", keys.INTENT),  # neighbours' pose, velocity and path, for reciprocal avoidance
        ),
        asks=(keys.MAP, keys.REGISTER),
        watches=("robot/*/alive",),
    ),
}
#: Members learn who listens and serves (the router tells a client which subscribers match its
#: publishers); that is routing, not data, and observers see it too.
ROUTING = Grant("routing", "egress", ("declare_subscriber", "declare_queryable"), ("**",))
_READ_QUERIES = tuple(f"{t.roles[0]}/*/{t.name}" for t in READ_ONLY)
OBSERVER_GRANTS = [
    Grant("read", "ingress", ("declare_subscriber", "liveliness_query", "declare_liveliness_subscriber"), ("**",)),
    Grant("ask", "ingress", ("query",), _READ_QUERIES),
    Grant("read", "egress", ("put", "delete", "reply", *_DECLARE_ALL, "liveliness_query"), ("**",)),
]
OPERATOR_GRANTS = [*OBSERVER_GRANTS, Grant("ask", "ingress", ("query",), (f"station/*/{keys.SUBMIT.name}",))]


def member_of(argv: Sequence[str], alive: str | None, fleet: str, process: str = "") -> Member | None:
    """The member a supervised command line runs (``btfleet robot --id r1``, ``python -m robot_agent``), if any."""
    words = list(argv)
    role = None
    if "-m" in words[:-1]:
        module = words[words.index("-m") + 1]
        rest = words[words.index("-m") + 2 :]
        if module == "cli" and rest:
            role = {"robot": "robot", "station": "station", "world": "world"}.get(rest[0])
        elif module in ("robot_agent", "station", "world_server"):
            role = {"robot_agent": "robot", "world_server": "world"}.get(module, module)
    fleet = _option(words, "--fleet") or fleet
    if role is None:
        if not alive or "/" not in alive:
            return None
        role, id_ = alive.split("/", 1)
        if role not in MEMBER_ROLES:
            return None
    elif role == "world":
        id_ = keys.WORLD_ID
    else:
        id_ = _option(words, "--id")
        if not id_:
            raise AclError(f"process {process or ' '.join(words)}: a {role} needs --id ID to be given its own rights")
    try:
        check_name(f"{role} id", id_)
        check_name("fleet name", fleet)
    except ValueError as exc:
        raise AclError(f"process {process}: {exc}") from None
    return Member(fleet, role, id_, process)


def _option(words: list[str], name: str) -> str | None:
    for i, word in enumerate(words):
        if word == name and i + 1 < len(words):
            return words[i + 1]
        if word.startswith(name + "="):
            return word.split("=", 1)[1]
    return None


def members(plans: Iterable[Plan]) -> list[Member]:
    """Every world, station and robot the plans run; one certificate name is one identity."""
    found: list[Member] = []
    for plan in plans:
        for spec in plan.processes:
            member = member_of(spec.argv, spec.alive, spec.env.get("BTFLEET_FLEET", plan.name), spec.name)
            if member is None or member in found:
                continue
            for other in found:
                # The same robot in two fleets is one identity with both fleets' rights; anything else clashes.
                if other.cn == member.cn and (other.role != member.role or other.fleet == member.fleet):
                    raise AclError(
                        f"processes {other.process} and {member.process} would share the certificate name {member.cn!r}"
                    )
            found.append(member)
    if not found:
        raise AclError("the fleet file runs no world, station or robot: there is no member to give rights to")
    return found


def _rule(rule_id: str, grant: Grant, patterns: Iterable[str], flows: Sequence[str] = ()) -> dict:
    return {
        "id": rule_id,
        "permission": "allow",
        "flows": list(flows or [grant.flow]),
        "messages": list(grant.messages),
        "key_exprs": sorted(set(patterns)),
    }


def _expand(grant: Grant, fleet: str, id_: str) -> list[str]:
    return [f"{keys.ROOT}/{fleet}/{p.replace('{id}', id_)}" for p in grant.keys]


def _any_fleet(grant: Grant) -> list[str]:
    """Observers' patterns hold in every fleet; ``**`` is all of ``btfleet/**``, as in deploy/zenoh-router.json5."""
    return [f"{keys.ROOT}/**" if p == "**" else f"{keys.ROOT}/*/{p}" for p in grant.keys]


def _check_names(found: Sequence[Member], **names: Sequence[str]) -> None:
    for kind, values in names.items():
        for name in values:
            if name == "*":
                raise AclError(f"--{kind[:-1]} '*': name one certificate, not a wildcard")
            try:
                check_name("certificate name", name)
            except ValueError as exc:
                raise AclError(f"--{kind[:-1]} {name!r}: {exc}") from None
            if any(m.cn == name for m in found):
                raise AclError(f"--{kind[:-1]} {name!r} is also the certificate name of a fleet member")


def access_control(
    found: Sequence[Member],
    routers: Sequence[str] = ROUTERS,
    operators: Sequence[str] = OPERATORS,
    observers: Sequence[str] = OBSERVERS,
) -> dict:
    """Zenoh's ``access_control`` section for these members (default deny)."""
    _check_names(found, routers=routers, operators=operators, observers=observers)
    root = keys.ROOT
    everything = Grant("all", "ingress", ("put", "delete", "query", "reply", *_DECLARE_ALL, "liveliness_query"), ())
    watch = [f"observer-{i}" for i in range(len(OBSERVER_GRANTS))]
    rules = [
        _rule("router-all", everything, [f"{root}/**"], flows=("ingress", "egress")),
        *(_rule(f"observer-{i}", g, _any_fleet(g)) for i, g in enumerate(OBSERVER_GRANTS)),
        _rule("operator-submit", OPERATOR_GRANTS[-1], _any_fleet(OPERATOR_GRANTS[-1])),
    ]
    # Processes on the router's own host over plain loopback TCP have no certificate: they may only watch.
    subjects = [{"id": "loopback", "interfaces": ["lo"], "link_protocols": ["tcp"]}]
    policies = [{"id": "loopback", "rules": watch, "subjects": ["loopback"]}]
    for kind, names, granted in (
        ("routers", routers, ["router-all"]),
        ("operators", operators, [*watch, "operator-submit"]),
        ("observers", observers, watch),
    ):
        if names:
            subjects.append({"id": kind, "link_protocols": ["tls"], "cert_common_names": list(names)})
            policies.append({"id": kind, "rules": granted, "subjects": [kind]})
    for fleet in sorted({m.fleet for m in found}):
        rules.append(_rule(f"{fleet}:routing", ROUTING, _expand(ROUTING, fleet, "")))
    for m in found:
        name = f"{m.fleet}:{m.role}:{m.id}"
        mine = [
            _rule(f"{name}:{g.what}:{g.flow}:{g.messages[0]}", g, _expand(g, m.fleet, m.id))
            for g in ROLE_GRANTS[m.role]
        ]
        rules += mine
        subject = f"cn:{m.cn}"
        if subject not in {s["id"] for s in subjects}:
            subjects.append({"id": subject, "link_protocols": ["tls"], "cert_common_names": [m.cn]})
        policies.append({"id": name, "rules": [f"{m.fleet}:routing", *(r["id"] for r in mine)], "subjects": [subject]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def router_config(acl: dict, certs: str = "deploy/certs", listen: Sequence[str] = ("tls/127.0.0.1:7448",)) -> dict:
    """A whole router configuration: mutual TLS with the fleet CA's certificates in ``certs``, and ``acl``."""
    tls = {
        "root_ca_certificate": f"{certs}/ca.pem",
        "listen_certificate": f"{certs}/router.pem",
        "listen_private_key": f"{certs}/router-key.pem",
        "connect_certificate": f"{certs}/router.pem",
        "connect_private_key": f"{certs}/router-key.pem",
        "enable_mtls": True,
        "verify_name_on_connect": True,
        "close_link_on_expiration": True,
    }
    return {
        "mode": "router",
        "listen": {"endpoints": list(listen)},
        "scouting": {"delay": 0, "multicast": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
        "access_control": acl,
    }


def client_config(cn: str, certs: str = "deploy/certs") -> dict:
    """The configuration of one process that joins over mutual TLS with the certificate of ``cn``."""
    tls = {
        "root_ca_certificate": f"{certs}/ca.pem",
        "connect_certificate": f"{certs}/{cn}.pem",
        "connect_private_key": f"{certs}/{cn}-key.pem",
        "enable_mtls": True,
        "verify_name_on_connect": True,
    }
    return {"mode": "client", "scouting": {"multicast": {"enabled": False}}, "transport": {"link": {"tls": tls}}}


HEADER = """// Generated by `btfleet deploy acl` from {sources}: do not edit, generate again.
// Each fleet member may speak only as itself (docs/security.md): the certificate common name
// of a TLS session decides its rights, and everything not granted is denied.
"""


def write_json5(path: Path, config: dict, sources: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER.format(sources=sources) + json.dumps(config, indent=2) + "\n")


def write_all(
    found: Sequence[Member],
    router_file: Path,
    clients: Path | None,
    sources: str,
    certs: str = "deploy/certs",
    listen: Sequence[str] = ("tls/127.0.0.1:7448",),
    routers: Sequence[str] = ROUTERS,
    operators: Sequence[str] = OPERATORS,
    observers: Sequence[str] = OBSERVERS,
) -> list[Path]:
    """Write the router configuration, and with ``clients`` each identity's client configuration there."""
    control = access_control(found, routers, operators, observers)
    for endpoint in listen:
        if "/" not in endpoint:
            raise AclError(f"--listen {endpoint!r} needs a protocol, e.g. tls/0.0.0.0:7448")
    write_json5(router_file, router_config(control, certs, listen), sources)
    written = [router_file]
    for cn in [*dict.fromkeys(m.cn for m in found), *operators, *observers] if clients is not None else []:
        written.append(clients / f"{cn}.json5")
        write_json5(written[-1], client_config(cn, certs), sources)
    return written


def _patterns(role: str, what: str, flow: str, message: str) -> list[str]:
    speaker = keys.WORLD_ID if role == "world" else "{id}"
    found = (g for g in ROLE_GRANTS[role] if g.what == what and g.flow == flow and message in g.messages)
    return [p.replace("{id}", speaker) for g in found for p in g.keys]


#: The columns of the permissions table: (heading, [(what, flow, message) whose keys it lists]).
_COLUMNS = (
    ("publish", [("publish", "ingress", "put"), ("alive", "ingress", "liveliness_token")]),
    ("read", [("read", "egress", "put")]),
    ("answer", [("serve", "ingress", "declare_queryable")]),
    ("ask", [("ask", "ingress", "query")]),
    ("watch", [("watch", "ingress", "liveliness_query")]),
)


def permissions_table() -> str:
    """The Markdown table of what each role may publish, read, answer, ask and watch (docs/security.md).

    Keys count from ``btfleet/<fleet>/``; ``{id}`` is the member's own id."""

    def cell(patterns: Iterable[str]) -> str:
        return "<br>".join(f"`{p}`" for p in patterns) or "-"

    rows = ["| role | " + " | ".join(c for c, _ in _COLUMNS) + " |", "|" + " --- |" * (len(_COLUMNS) + 1)]
    for role in MEMBER_ROLES:
        cells = [cell(p for spec in specs for p in _patterns(role, *spec)) for _, specs in _COLUMNS]
        rows.append(f"| {role} | " + " | ".join(cells) + " |")
    for name, grants in (("observer", OBSERVER_GRANTS), ("operator", OPERATOR_GRANTS)):
        asks = [p for g in grants if g.what == "ask" for p in g.keys]
        rows.append(f"| {name} | - | everything | - | {cell(asks)} | everything |")
    return "\n".join(rows) + "\n"
