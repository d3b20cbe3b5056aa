"""The namespace hosts and their link faults, measured: a partition cuts a host off and healing restores
it, the nftables loss drops the share asked in one direction only, and the relay that stands in for netem
(missing in this kernel) really adds its delay to a round trip."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import pytest

from fleet.chaos.netns import NetnsError, Topology, require

pytestmark = [pytest.mark.netns]

UDP_SENDER = """
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
for i in range(int(sys.argv[2])):
    s.sendto(str(i).encode(), (sys.argv[1], 9999))
    time.sleep(0.0005)
"""
UDP_COUNTER = """
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind((sys.argv[1], 9999))
s.settimeout(20)  # the sender starts up first; then 1.5 s of silence ends the count
n = 0
print("listening", flush=True)
try:
    while True:
        s.recv(100)
        n += 1
        s.settimeout(1.5)
except TimeoutError:
    pass
print(n, flush=True)
"""


def _ping(topo: Topology, src: str, dst: str) -> bool:
    return topo.run_in(src, ["ping", "-c", "1", "-W", "1", topo.addr(dst)]).returncode == 0


def test_hosts_are_made_with_test_addresses_and_removed(hosts2):
    names = hosts2.exists()
    assert names == sorted([hosts2.ns("a"), hosts2.ns("b"), hosts2.switch])
    addr = hosts2.run_in("b", ["ip", "-4", "-o", "addr", "show", "eth0"]).stdout
    assert "198.18.7.2/24" in addr
    routes = hosts2.run_in("b", ["ip", "route"]).stdout
    assert "default" not in routes, "nothing may route out of the test's hosts"
    assert _ping(hosts2, "a", "b")
    hosts2.down()
    assert hosts2.exists() == []


def test_topology_is_removed_when_the_set_up_fails(netns_ok):
    topo = Topology(("a", "b"), tag="fail")
    topo.made.append("btfleet-fail-never-made")  # a half-made topology: down() must still clean up
    topo.down()
    bad = Topology(("a", "a"), tag="dup")  # the second host cannot be added: the first must go too
    with pytest.raises(NetnsError):
        bad.up()
    assert bad.exists() == []


def test_partition_cuts_a_host_off_and_healing_restores_it(hosts2):
    assert _ping(hosts2, "a", "b")
    hosts2.link("b", up=False)
    assert not hosts2.link_up("b")
    assert not _ping(hosts2, "a", "b") and not _ping(hosts2, "b", "a")
    hosts2.link("b", up=True)
    time.sleep(0.2)
    assert hosts2.link_up("b")
    assert _ping(hosts2, "a", "b")


def _udp(topo: Topology, src: str, dst: str, n: int) -> int:
    counter = subprocess.Popen(["ip", "netns", "exec", topo.ns(dst), sys.executable, "-c", UDP_COUNTER,
                                topo.addr(dst)], stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert counter.stdout.readline().strip() == "listening"
    topo.run_in(src, [sys.executable, "-c", UDP_SENDER, topo.addr(dst), str(n)], timeout=60)
    out, _ = counter.communicate(timeout=30)
    return int(out.split()[-1])


def test_loss_drops_the_share_asked_in_one_direction_only(hosts2):
    assert _ping(hosts2, "b", "a") and _ping(hosts2, "a", "b")  # neighbours resolved: count only the rule
    hosts2.loss("b", 0.3)
    n = 2000
    b_to_a = _udp(hosts2, "b", "a", n)
    a_to_b = _udp(hosts2, "a", "b", n)
    dropped = hosts2.dropped("b")
    print(f"30 % loss on b: {b_to_a}/{n} b->a arrived, {a_to_b}/{n} a->b, {dropped} dropped by the rule")
    assert 0.62 * n <= b_to_a <= 0.78 * n  # 70 % expected; binomial sd is 1 %
    assert a_to_b == n, "the loss is on b's sends only"
    assert abs(dropped - (n - b_to_a)) <= 5
    hosts2.clear_loss("b")
    assert _udp(hosts2, "b", "a", 500) == 500


ECHO = """
import socket, sys
srv = socket.create_server((sys.argv[1], 9100))
print("listening", flush=True)
c, _ = srv.accept()
while data := c.recv(100):
    c.sendall(data)
"""
ROUND_TRIPS = """
import socket, sys, time
s = socket.create_connection((sys.argv[1], int(sys.argv[2])))
s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
out = []
for i in range(int(sys.argv[3])):
    t = time.monotonic()
    s.sendall(b"x")
    s.recv(1)
    out.append(time.monotonic() - t)
print(" ".join(f"{x:.4f}" for x in out))
"""


def _round_trips(topo: Topology, host: str, port: int, n: int) -> list[float]:
    echo = subprocess.Popen(["ip", "netns", "exec", topo.ns("a"), sys.executable, "-c", ECHO, topo.addr("a")],
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert echo.stdout.readline().strip() == "listening"
        out = topo.run_in("b", [sys.executable, "-c", ROUND_TRIPS, host, str(port), str(n)], timeout=60)
        assert out.returncode == 0, out.stderr
        return [float(x) for x in out.stdout.split()]
    finally:
        echo.kill()
        echo.wait()


def test_relay_adds_its_delay_and_jitter_to_a_round_trip(hosts2):
    direct = _round_trips(hosts2, hosts2.addr("a"), 9100, 20)
    relay = subprocess.Popen(["ip", "netns", "exec", hosts2.ns("b"), sys.executable, "-m", "fleet.chaos.relay",
                              "--listen", "127.0.0.1:9200", "--to", f"{hosts2.addr('a')}:9100", "--delay-ms", "200",
                              "--jitter-ms", "50", "--seed", "3"], stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert "relay ready" in relay.stdout.readline()
        slow = _round_trips(hosts2, "127.0.0.1", 9200, 20)
    finally:
        relay.terminate()
        relay.wait(5)
    base, added = statistics.median(direct), statistics.median(slow) - statistics.median(direct)
    print(f"round trip direct {1000 * base:.2f} ms (median); through the relay {1000 * min(slow):.0f} to "
          f"{1000 * max(slow):.0f} ms, {1000 * added:.0f} ms added (median)")  # fmt: skip
    assert base < 0.02
    # two crossings of 200 +- 50 ms each: never under 300 ms, about 400 ms added in the middle
    assert min(slow) >= 0.29, slow
    assert 0.33 <= added <= 0.47 and max(slow) - min(slow) > 0.03, "the delay is there, and the jitter shows"


def test_missing_root_is_a_clear_failure_not_a_skip(monkeypatch):
    monkeypatch.setattr("os.geteuid", lambda: 1000)
    with pytest.raises(NetnsError, match="need root"):
        require()


@pytest.mark.parametrize(
    ("args", "error"),
    [
        (["--hosts", "4"], "--hosts 4: give --hosts 2 or 3"),
        (["--tls"], "--tls needs it"),
        (["--hosts", "2", "--faults", "partition:c@10:5"], "host 'c' is not one of the robots' hosts (b)"),
        (["--hosts", "3", "--faults", "link-loss:b=1.5"], "loss share 1.5 is not in (0, 1]"),
        (["--hosts", "2", "--faults", "link-delay:b=200~300"], "expected partition:HOST@T:S"),
        (["--hosts", "2", "--faults", "flap:b@x"], "expected partition:HOST@T:S"),
        (["--faults", "partition:b@10:5"], "unknown kind 'partition'"),
    ],
)
def test_bad_host_options_are_one_line_errors(tmp_path, args, error):
    from tests.conftest import btfleet_cmd

    out = subprocess.run(btfleet_cmd("chaos", *args, "--results", str(tmp_path / "r")), capture_output=True,
                         text=True, timeout=60)  # fmt: skip
    assert out.returncode == 2 and error in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists(), "nothing started"
