"""Hosts as Linux network namespaces: two or three "hosts" joined by veth pairs through a bridge, and the
faults of their links (down/up, packet loss with nftables).

The topology (``Topology``) is made by the test or by ``btfleet chaos --hosts`` and removed by it, even
on failure:

- one namespace per host (``btfleet-<pid>-a``, ``-b``, ``-c``), each with ``lo`` and ``eth0``;
- a switch namespace (``btfleet-<pid>-sw``) holding the bridge ``br0``; every host's ``eth0`` is one end
  of a veth pair whose other end (``p-a``, ...) is a port of the bridge;
- addresses from 198.18.0.0/15 (RFC 2544, reserved for network tests): host A is 198.18.7.1/24, B .2,
  C .3. They exist only inside these namespaces, and nothing routes out of them (no default route, the
  switch namespace has no uplink).

Faults on host X's link (all run as ``ip -n NS ...`` or ``ip netns exec NS nft ...``, so they work from
inside any namespace):

- ``down``/``up``: ``ip link set eth0 down|up`` in X (a full partition of X);
- ``loss``: an nftables table in the switch's bridge that drops a share of the frames X sends
  (``iifname "p-x" numgen random mod 100 < N drop``): loss on the wire, in one direction only, which
  the sender does not notice (a drop in X's own output hook would fail its ``send`` with EPERM).

This kernel has no ``netem`` qdisc (``tc qdisc add ... netem`` answers "Specified qdisc kind is unknown"),
so delay and jitter come from a userspace relay (``fleet/chaos/relay.py``) between the routers.

``python -m fleet.chaos.netns exec ID -- ARGV`` runs ARGV in the namespace of the host that
``BTFLEET_NETNS_HOSTS`` (``r1=NS,r2=NS``) names for ID: the robots' command template uses it, so each
robot starts on its own host.
"""

from __future__ import annotations

import ctypes
import itertools
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field

SUBNET = "198.18.7"
PREFIX = "btfleet-"
HOSTS = ("a", "b", "c")
CLONE_NEWNET = 0x40000000
#: Environment variable of the robot -> namespace map read by ``exec``.
HOSTS_ENV = "BTFLEET_NETNS_HOSTS"


class NetnsError(RuntimeError):
    """The namespaces cannot be made here (not root, no ``ip netns``, no nft), with what is missing."""


def _run(argv: list[str], stdin: str | None = None, check: bool = True) -> subprocess.CompletedProcess:
    out = subprocess.run(argv, input=stdin, capture_output=True, text=True, timeout=30)
    if check and out.returncode != 0:
        raise NetnsError(f"`{' '.join(argv)}` failed: {(out.stderr or out.stdout).strip() or out.returncode}")
    return out


def require(nft: bool = False) -> None:
    """Fail with a clear message where namespaces cannot be made (the tests must fail there, not skip)."""
    if os.geteuid() != 0:
        raise NetnsError("network namespaces need root (run the netns tests as root, as CI does)")
    if shutil.which("ip") is None:
        raise NetnsError("`ip` (iproute2) is not installed: apt-get install -y iproute2")
    probe = _run(["ip", "netns", "list"], check=False)
    if probe.returncode != 0:
        raise NetnsError(f"`ip netns` does not work here: {probe.stderr.strip()}")
    if nft and shutil.which("nft") is None:
        raise NetnsError("`nft` (nftables) is not installed: apt-get install -y nftables")


def stale_namespaces() -> list[str]:
    """Namespaces of ours whose creating process is gone (a run killed before it could clean up)."""
    out = _run(["ip", "netns", "list"], check=False).stdout
    stale = []
    for line in out.splitlines():
        name = line.split()[0] if line.split() else ""
        if not name.startswith(PREFIX):
            continue
        pid = re.match(r"\d+", name[len(PREFIX) :])
        if pid and not os.path.exists(f"/proc/{pid.group()}"):
            stale.append(name)
    return stale


@dataclass
class Topology:
    """Two or three hosts on one bridge; ``up()`` makes them, ``down()`` removes every namespace made."""

    hosts: tuple[str, ...] = ("a", "b")
    tag: str = field(default_factory=lambda: str(os.getpid()))
    made: list[str] = field(default_factory=list)
    #: host -> whether its nftables loss table is in place.
    lossy: set[str] = field(default_factory=set)

    def ns(self, host: str) -> str:
        return f"{PREFIX}{self.tag}-{host}"

    @property
    def switch(self) -> str:
        return f"{PREFIX}{self.tag}-sw"

    def addr(self, host: str) -> str:
        return f"{SUBNET}.{HOSTS.index(host) + 1}"

    def up(self) -> Topology:
        require()
        for name in stale_namespaces():
            _run(["ip", "netns", "del", name], check=False)
        try:
            self._add(self.switch)
            sw = ["ip", "-n", self.switch]
            _run([*sw, "link", "add", "br0", "type", "bridge"])
            _run([*sw, "link", "set", "br0", "up"])
            for h in self.hosts:
                ns = self.ns(h)
                self._add(ns)
                _run([*sw, "link", "add", f"p-{h}", "type", "veth", "peer", "name", "eth0", "netns", ns])
                _run([*sw, "link", "set", f"p-{h}", "master", "br0", "up"])
                _run(["ip", "-n", ns, "addr", "add", f"{self.addr(h)}/24", "dev", "eth0"])
                _run(["ip", "-n", ns, "link", "set", "eth0", "up"])
                _run(["ip", "-n", ns, "link", "set", "lo", "up"])
        except BaseException:
            self.down()
            raise
        return self

    def _add(self, name: str) -> None:
        _run(["ip", "netns", "add", name])
        self.made.append(name)

    def down(self) -> list[str]:
        """Remove every namespace this topology made (their veths go with them); the names removed."""
        removed = []
        for name in reversed(self.made):
            if _run(["ip", "netns", "del", name], check=False).returncode == 0:
                removed.append(name)
        self.made.clear()
        self.lossy.clear()
        return removed

    def exists(self) -> list[str]:
        names = {ln.split()[0] for ln in _run(["ip", "netns", "list"], check=False).stdout.splitlines() if ln.split()}
        return sorted(n for n in names if n.startswith(f"{PREFIX}{self.tag}-"))

    def __enter__(self) -> Topology:
        return self.up()

    def __exit__(self, *exc) -> None:
        self.down()

    # Faults ------------------------------------------------------------------------------------------
    def link(self, host: str, up: bool) -> None:
        """Host ``host``'s link up or down (down: a full partition of that host)."""
        _run(["ip", "-n", self.ns(host), "link", "set", "eth0", "up" if up else "down"])

    def link_up(self, host: str) -> bool:
        out = _run(["ip", "-n", self.ns(host), "-o", "link", "show", "eth0"]).stdout
        return "state UP" in out or ",UP" in out.split(">")[0]

    def loss(self, host: str, share: float) -> None:
        """Drop ``share`` of the frames ``host`` sends, in the bridge (so on the wire: the sender does not
        know); frames to ``host`` pass (0 removes the rule)."""
        require(nft=True)
        self.clear_loss(host)
        if share <= 0:
            return
        pct = max(1, min(100, round(share * 100)))
        rules = (
            f"table bridge btfault_{host} {{\n  chain lossy {{\n"
            "    type filter hook forward priority 0; policy accept;\n"
            f'    iifname "p-{host}" numgen random mod 100 < {pct} counter drop\n  }}\n}}\n'
        )
        _run(["ip", "netns", "exec", self.switch, "nft", "-f", "-"], stdin=rules)
        self.lossy.add(host)

    def clear_loss(self, host: str) -> None:
        if host in self.lossy:
            _run(["ip", "netns", "exec", self.switch, "nft", "delete", "table", "bridge", f"btfault_{host}"],
                 check=False)  # fmt: skip
            self.lossy.discard(host)

    def dropped(self, host: str) -> int:
        """Frames the loss rule of ``host`` dropped so far (its nftables counter)."""
        out = _run(["ip", "netns", "exec", self.switch, "nft", "list", "table", "bridge", f"btfault_{host}"],
                   check=False)  # fmt: skip
        words = out.stdout.split()
        return next((int(n) for w, n in itertools.pairwise(words) if w == "packets"), 0)

    def run_in(self, host: str, argv: list[str], **kwargs) -> subprocess.CompletedProcess:
        """Run a short command in ``host``'s namespace."""
        return subprocess.run(["ip", "netns", "exec", self.ns(host), *argv], capture_output=True, text=True,
                              timeout=kwargs.pop("timeout", 30), **kwargs)  # fmt: skip


class Namespace:
    """Move the calling process (its main thread, and every thread and child it makes afterwards) into a
    network namespace, and back. Call it before any socket is opened: sockets stay where they were made."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._home: int | None = None

    def __enter__(self) -> Namespace:
        self._home = os.open("/proc/self/ns/net", os.O_RDONLY)
        _setns(f"/run/netns/{self.name}")
        return self

    def __exit__(self, *exc) -> None:
        if self._home is not None:
            _setns_fd(self._home)
            os.close(self._home)
            self._home = None


def _setns(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        _setns_fd(fd)
    finally:
        os.close(fd)


def _setns_fd(fd: int) -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.setns(fd, CLONE_NEWNET) != 0:
        err = ctypes.get_errno()
        raise NetnsError(f"setns: {os.strerror(err)}")


def host_map(env: dict[str, str] | None = None) -> dict[str, str]:
    """``BTFLEET_NETNS_HOSTS`` (``r1=NS,r2=NS``) as a dict."""
    text = (env if env is not None else os.environ).get(HOSTS_ENV, "")
    return dict(item.split("=", 1) for item in text.split(",") if "=" in item)


def main(argv: list[str]) -> int:
    """``exec ID -- ARGV``: run ARGV in ID's namespace (``ip netns exec``, which execs, so the pid stays)."""
    if len(argv) < 4 or argv[0] != "exec" or argv[2] != "--":
        print("usage: python -m fleet.chaos.netns exec ID -- ARGV...", file=sys.stderr)
        return 2
    ns = host_map().get(argv[1])
    if ns is None:
        print(f"error: {HOSTS_ENV} names no host for {argv[1]!r}", file=sys.stderr)
        return 2
    os.execvp("ip", ["ip", "netns", "exec", ns, *argv[3:]])
    return 0  # not reached


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
