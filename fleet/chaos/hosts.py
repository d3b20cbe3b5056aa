"""``btfleet chaos --hosts N``: a chaos run spread over two or three network-namespace hosts, with faults on
their links (``fleet/chaos/netns.py`` makes the hosts).

Placement, as ``deploy/two-host-a.toml`` and ``two-host-b.toml`` describe it:

- host A: router A, the world, the stations and the runner (the operator's process: it observes, submits
  and injects the faults). The runner moves itself into A's namespace before it opens any socket;
- host B (and C): a router that connects to router A over 198.18.7.0/24, and the robots (with three hosts
  the first half of the robots on B, the rest on C). A robot connects to its own host's router on loopback.

The routers connect over plain TCP, or over mutual TLS with the access-control configuration
(``deploy/zenoh-router.json5``, certificates from ``deploy/certs/make-test-certs.sh``) with ``--tls``.

Link faults (simulated seconds, read from the world's clock as the other chaos faults are):

- ``partition:b@T:S``: host B's ``eth0`` down at T, up again S seconds later;
- ``flap:b@T:S``: from T for S seconds, B's link goes down for 1 s every 5 s;
- ``link-loss:b=0.3@T:S``: 30 % of the packets B sends are dropped (nftables), for S seconds from T
  (without ``@``: the whole run); loss in one direction only;
- ``link-delay:b=200~50``: router B reaches router A through ``fleet/chaos/relay.py``, which holds every
  chunk 200 ms ± 50 ms in both directions (this kernel has no netem), for the whole run.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec

from fleet.chaos.injector import HELD, HOLDER_WAIT_S, Chaos
from fleet.chaos.netns import HOSTS_ENV, Namespace, Topology, require
from fleet.chaos.partition_checks import Reports
from fleet.chaos.plan import FaultPlan, FaultSpecError, parse_spec
from fleet.launch.spec import ProcessSpec, Ready
from protocol.transport import Node, TransportSettings

LINK_FAULTS = ("partition", "flap", "link-loss", "link-delay")
FLAP_DOWN_S, FLAP_EVERY_S = 1.0, 5.0
ROUTER_PORT, TLS_PORT, RELAY_PORT = 7447, 7448, 7500
REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class LinkFault:
    kind: str
    host: str
    at: float = 0.0
    seconds: float = math.inf
    value: float = 0.0
    jitter: float = 0.0

    def __str__(self) -> str:
        if self.kind == "link-delay":
            return f"link-delay:{self.host}={self.value:g}~{self.jitter:g}"
        value = f"={self.value:g}" if self.kind == "link-loss" else ""
        return f"{self.kind}:{self.host}{value}@{self.at:g}:{self.seconds:g}"


def split_spec(text: str, hosts: int) -> tuple[list[LinkFault], FaultPlan]:
    """The link faults of a spec, and the rest parsed as ``harness.parse_spec`` does."""
    links, rest = [], []
    for item in filter(None, (t.strip() for t in text.replace("\n", ";").split(";"))):
        kind = item.split(":", 1)[0].split("@", 1)[0]
        if kind in LINK_FAULTS:
            links.append(_link_fault(item, hosts))
        else:
            rest.append(item)
    return links, parse_spec("; ".join(rest) or "none")


def _link_fault(item: str, hosts: int) -> LinkFault:
    kind, _, tail = item.partition(":")
    head, _, when = tail.partition("@")
    host, _, value = head.partition("=")
    allowed = "bc"[: hosts - 1]
    if host not in allowed:
        raise FaultSpecError(f"fault {item!r}: host {host!r} is not one of the robots' hosts ({', '.join(allowed)})")
    try:
        if kind == "link-delay":
            delay, _, jitter = value.partition("~")
            fault = LinkFault(kind, host, value=float(delay), jitter=float(jitter or 0))
            if when or not (0 <= fault.jitter <= fault.value <= 10_000):
                raise ValueError
            return fault
        at_text, _, seconds_text = when.partition(":")
        at = float(at_text) if at_text else 0.0
        seconds = float(seconds_text) if seconds_text else (15.0 if kind != "link-loss" else math.inf)
        share = float(value) if kind == "link-loss" else 0.0
    except ValueError:
        raise FaultSpecError(
            f"fault {item!r}: expected partition:HOST@T:S, flap:HOST@T:S, link-loss:HOST=SHARE[@T:S] or "
            "link-delay:HOST=MS~JITTER_MS"
        ) from None
    if kind == "link-loss" and not 0 < share <= 1:
        raise FaultSpecError(f"fault {item!r}: loss share {share:g} is not in (0, 1]")
    if (kind == "link-loss") == bool(value) and 0 <= at <= 1e7 and seconds > 0:
        return LinkFault(kind, host, at, seconds, share)
    raise FaultSpecError(f"fault {item!r}: time {at:g} or duration {seconds:g} s is out of range")


@dataclass
class HostsPlan:
    hosts: int = 2
    tls: bool = False

    def names(self) -> tuple[str, ...]:
        return ("a", "b", "c")[: self.hosts]

    def robot_hosts(self, robots: list[str]) -> dict[str, str]:
        """robot -> host: all on B with two hosts, the first half on B and the rest on C with three."""
        if self.hosts == 2:
            return dict.fromkeys(robots, "b")
        half = (len(robots) + 1) // 2
        return {r: ("b" if i < half else "c") for i, r in enumerate(robots)}


def hosts_scenario(sc, topo: Topology, plan: HostsPlan, tls_dir: Path | None):
    """The scenario's commands for hosts: router A also listens on A's address; robots start on their host."""
    a = topo.addr("a")
    router = ["btfleet", "router", "--listen", "{endpoint}"]
    if plan.tls:
        router += ["--config", str(tls_dir / "router-a.json5"), "--listen", f"tls/{a}:{TLS_PORT}"]
    else:
        router += ["--listen", f"tcp/{a}:{ROUTER_PORT}"]
    robot = list(sc.commands.robot)
    if robot[:2] == ["btfleet", "robot"]:
        robot = [sys.executable, "-m", "robot_agent", *robot[2:]]
    robot = [sys.executable, "-m", "fleet.chaos.netns", "exec", "{id}", "--", *robot]
    commands = msgspec.structs.replace(sc.commands, router=router, robot=robot)
    return msgspec.structs.replace(sc, commands=commands)


def tls_configs(out: Path, topo: Topology, plan: HostsPlan) -> Path:
    """Test certificates (router A's valid for A's address) and each router's configuration file, made
    from ``deploy/zenoh-router.json5`` with the certificate paths pointing here."""
    certs = out / "certs"
    env = {"ROUTER_HOST": topo.addr("a"), "ROUTER_CN": "router-a", "PATH": "/usr/bin:/bin"}
    routers = [f"router-{h}" for h in plan.names()[1:]]
    subprocess.run(["bash", str(REPO / "deploy/certs/make-test-certs.sh"), str(certs), *routers], check=True,
                   capture_output=True, timeout=120, env=env)  # fmt: skip
    text = members_with((REPO / "deploy/zenoh-router.json5").read_text(), ["router-a", *routers])
    text = text.replace('"deploy/certs/', f'"{certs}/')
    (out / "router-a.json5").write_text(text)
    for name in routers:
        mine = text.replace(f'connect_certificate: "{certs}/router.pem"', f'connect_certificate: "{certs}/{name}.pem"')
        mine = mine.replace(f'connect_private_key: "{certs}/router-key.pem"',
                            f'connect_private_key: "{certs}/{name}-key.pem"')  # fmt: skip
        (out / f"{name}.json5").write_text(mine)
    return out


def members_with(config: str, names: list[str]) -> str:
    """The router configuration with ``names`` added to its TLS members' common names: the packaged file
    lists routers A and B, and a third host's router must be a member too, or its robots only observe."""
    found = re.search(r"cert_common_names: \[([^\]]*)\]", config)
    if found is None:
        raise ValueError("deploy/zenoh-router.json5 has no cert_common_names list for the TLS members")
    have = [n.strip().strip('"') for n in found.group(1).split(",") if n.strip()]
    listed = ", ".join(f'"{n}"' for n in have + [n for n in names if n not in have])
    return config.replace(found.group(0), f"cert_common_names: [{listed}]")


def robot_ids(sc) -> list[str]:
    """The run's robot ids before the layout exists: the [[robot]] tables, then r1, r2, ... (``generate``)."""
    ids = [r.id for r in sc.robot[: sc.robots]]
    n = 1
    while len(ids) < sc.robots:
        if f"r{n}" not in ids:
            ids.append(f"r{n}")
        n += 1
    return ids


class HostsChaos(Chaos):
    """``Chaos`` on namespace hosts: starts the other hosts' routers once router A is up, and injects the
    link faults at their simulated times."""

    def __init__(self, plan, seed: int, topo: Topology, hosts: HostsPlan, links: list[LinkFault],
                 placement: dict[str, str], tls_dir: Path | None) -> None:  # fmt: skip
        super().__init__(plan, seed)
        self.topo, self.hosts, self.links, self.placement, self.tls_dir = topo, hosts, links, placement, tls_dir
        self.link_state: dict[int, str] = {}
        #: (host, simulated time down, simulated time up) of each outage (partition or flap).
        self.outages: list[tuple[str, float, float]] = []
        self._down_since: dict[str, float] = {}
        self._began: dict[int, float] = {}
        self.reports: Reports | None = None
        #: robot -> the namespace its process was found in once the robots started (``ip netns identify``).
        self.seen_in: dict[str, str] = {}

    def started(self, run, stage: str) -> None:
        super().started(run, stage)
        if stage == "router":
            watch = Node(TransportSettings(mode="client", connect=[run.endpoint]), run.fleet, "client", "reports")
            self.reports = Reports(watch)
            run.start("hosts", self._remote_specs(run))

    def _remote_specs(self, run) -> list[ProcessSpec]:
        """Routers B (and C) on the runner's loopback port, each connecting to router A (through the delay
        relay where asked)."""
        port = run.endpoint.rsplit(":", 1)[1]
        a = self.topo.addr("a")
        proto, target = ("tls", TLS_PORT) if self.hosts.tls else ("tcp", ROUTER_PORT)
        logs = run.dir / "logs"
        specs = []
        for h in self.hosts.names()[1:]:
            ns = ["ip", "netns", "exec", self.topo.ns(h)]
            connect, after = f"{proto}/{a}:{target}", []
            delay = next((f for f in self.links if f.kind == "link-delay" and f.host == h), None)
            if delay is not None:
                relay = [*ns, sys.executable, "-m", "fleet.chaos.relay", "--listen", f"127.0.0.1:{RELAY_PORT}",
                         "--to", f"{a}:{target}", "--delay-ms", f"{delay.value:g}", "--jitter-ms",
                         f"{delay.jitter:g}", "--seed", str(run.sc.seed)]  # fmt: skip
                specs.append(ProcessSpec(name=f"relay@{h}", argv=relay, log=str(logs / f"relay@{h}.log"),
                                         ready=Ready(line="relay ready", timeout_s=30)))  # fmt: skip
                connect, after = f"{proto}/127.0.0.1:{RELAY_PORT}", [f"relay@{h}"]
            argv = [*ns, *run.aliases["btfleet"], "router", "--listen", f"tcp/127.0.0.1:{port}", "--connect", connect]
            if self.hosts.tls:
                argv += ["--config", str(self.tls_dir / f"router-{h}.json5")]
            specs.append(ProcessSpec(name=f"router@{h}", argv=argv, log=str(logs / f"router@{h}.log"), after=after,
                                     ready=Ready(line="router ready", timeout_s=30)))  # fmt: skip
        return specs

    def turn(self, run) -> None:
        super().turn(run)
        if self.reports is not None:
            self.reports.pump()
        if run.state.phase == "running":
            if not self.seen_in:  # every robot registered: each runs where it was placed
                for name, proc in run.procs.sups["robots"].procs.items():
                    out = subprocess.run(["ip", "netns", "identify", str(proc.pid)], capture_output=True, text=True)
                    self.seen_in[name.split("@", 1)[1]] = out.stdout.strip()
                for f in self.links:  # in the path from the start (the relay)
                    if f.kind == "link-delay":
                        self._note(run, run.obs.t, "link-delay", f"host {f.host}", ms=f.value, jitter_ms=f.jitter)
            t = run.obs.t
            for i, f in enumerate(self.links):
                if f.kind != "link-delay":
                    self._link(run, i, f, t)

    def _link(self, run, i: int, f: LinkFault, t: float) -> None:
        state = self.link_state.get(i, "pending")
        if state == "done" or t < f.at:
            return
        if (
            state == "pending"
            and f.kind != "link-loss"
            and not self._holder_on(run, f.host)
            and t < f.at + HOLDER_WAIT_S
        ):
            return  # an outage is about robots mid-task: wait for one on that host to hold a task
        if state == "pending":
            self.link_state[i] = state = "active"
            self._began[i] = t
        # Durations count from when the fault began (the runner polls; it may start late by a step or two).
        elapsed = t - self._began[i]
        over = elapsed >= f.seconds
        if f.kind == "link-loss":
            if not over and f.host not in self.topo.lossy:
                self.topo.loss(f.host, f.value)
                self._note(run, t, "link-loss", f"host {f.host}", share=f.value)
            elif over:
                self._note(run, t, "link-loss-over", f"host {f.host}", dropped=self.topo.dropped(f.host))
                self.topo.clear_loss(f.host)
                self.link_state[i] = "done"
            return
        # partition: down throughout; flap: down for FLAP_DOWN_S at the start of every FLAP_EVERY_S
        want_down = not over and (f.kind == "partition" or elapsed % FLAP_EVERY_S < FLAP_DOWN_S)
        if want_down and f.host not in self._down_since:
            self.topo.link(f.host, up=False)
            self._down_since[f.host] = t
            self._note(run, t, "link-down", f"host {f.host}", cause=str(f))
        elif not want_down and f.host in self._down_since:
            self._heal(run, f.host, t)
        if over and not want_down:
            self.link_state[i] = "done"

    def _holder_on(self, run, host: str) -> bool:
        on_host = {r for r, h in self.placement.items() if h == host}
        return any(v.state in HELD and v.robot in on_host for v in run.obs.tasks.values())

    def _heal(self, run, host: str, t: float) -> None:
        self.topo.link(host, up=True)
        since = self._down_since.pop(host)
        self.outages.append((host, since, t))
        self._note(run, t, "link-up", f"host {host}", down_s=round(t - since, 3))

    def stopping(self, run) -> None:
        for host in list(self._down_since):  # heal first: the final records come over the links
            self._heal(run, host, run.obs.t)
        for host in list(self.topo.lossy):
            self.topo.clear_loss(host)
        super().stopping(run)

    def stopped(self, run) -> None:
        super().stopped(run)
        if self.reports is not None:
            self.reports.close()
        if "hosts" in run.procs.sups:
            run.procs.stop_stage("hosts", run.sc.stop_grace_s)


def run_hosts(sc, results_dir: Path, spec: str, hosts: HostsPlan, on_line=None) -> dict[str, Any]:
    """One chaos run on namespace hosts; the result (also ``chaos.json``), with the partition invariants."""
    from fleet.chaos import harness, partition_checks
    from fleet.run.runner import Runner

    links, plan = split_spec(spec, hosts.hosts)
    require(nft=any(f.kind == "link-loss" for f in links))
    results_dir.mkdir(parents=True, exist_ok=True)
    topo = Topology(hosts.names())
    say = on_line or (lambda text: None)
    placement = hosts.robot_hosts(robot_ids(sc))
    with topo:
        say(
            f"hosts: {', '.join(f'{h}={topo.ns(h)} ({topo.addr(h)})' for h in hosts.names())}; robots: "
            + ", ".join(f"{r} on {h}" for r, h in placement.items())
            + ("; routers over mutual TLS" if hosts.tls else "")
        )
        tls_dir = tls_configs(results_dir / "tls", topo, hosts) if hosts.tls else None
        chaos = HostsChaos(plan, sc.seed, topo, hosts, links, placement, tls_dir)
        env = {**plan.env(sc.seed), HOSTS_ENV: ",".join(f"{r}={topo.ns(h)}" for r, h in placement.items())}
        with Namespace(topo.ns("a")):  # the runner is host A's operator: its sockets live there
            run = Runner(hosts_scenario(sc, topo, hosts, tls_dir), results_dir, on_line=on_line, hooks=chaos, env=env)
            code = run.run()
    if run.layout is None:
        invariants = [harness.Invariant("run set up", False, run.ended)]
    else:
        # The harness's claim spans run on across a partition; partition_checks' version ends them at the
        # lease (and checks the robot's own word that it held), so it replaces that one.
        base = [i for i in harness.check(run, chaos) if i.name != "no two robots hold the same task"]
        invariants = base + partition_checks.check(run, chaos)
    links_text = [str(f) for f in links] + ([str(plan)] if str(plan) != "none" else [])
    return harness.result_of(
        sc, "; ".join(links_text) or "none", run, code, chaos, invariants, results_dir,
        hosts=hosts.hosts, tls=hosts.tls, placement=placement, robots_found_in=chaos.seen_in,
        outages=[{"host": h, "from": round(a, 3), "to": round(b, 3)} for h, a, b in chaos.outages],
        convergence=partition_checks.convergence(run, chaos), namespaces_left=topo.exists(),
    )  # fmt: skip
