"""What ``btfleet router`` tells its user: the OS reason of a failure without Rust paths, and honest peering."""

from __future__ import annotations

import socket
import subprocess

from protocol.transport import EXIT_CONFIG, zenoh_reason
from tests.conftest import REPO, btfleet_cmd, free_port, read_line_with, wait_for


def test_zenoh_reason_drops_every_rust_source_location():
    text = (
        "Can not create a new TCP listener bound to tcp/127.0.0.1:1: [127.0.0.1:1: Address already in use "
        "(os error 98) at /root/.cargo/git/checkouts/zenoh-9c599d5ef3e0480e/cc83980/io/zenoh-link-commons/src/"
        "tcp.rs:61.] at /root/.cargo/git/checkouts/zenoh-9c599d5ef3e0480e/cc83980/io/zenoh-links/src/unicast.rs:338."
    )
    assert zenoh_reason(RuntimeError(text)) == (
        "Can not create a new TCP listener bound to tcp/127.0.0.1:1: [127.0.0.1:1: Address already in use "
        "(os error 98)]"
    )


def test_router_on_a_used_port_prints_one_line_with_the_os_reason():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        out = subprocess.run(btfleet_cmd("router", "--listen", f"tcp/127.0.0.1:{port}"), cwd=REPO,
                             capture_output=True, text=True, timeout=60)  # fmt: skip
    assert out.returncode == EXIT_CONFIG
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: cannot open the router on tcp/127.0.0.1:{port}")
    assert "Address already in use (os error 98)" in lines[0] and ".cargo" not in lines[0] and ".rs:" not in lines[0]


def test_router_connect_says_connecting_until_the_peer_answers_then_connected(spawn):
    peer = f"tcp/127.0.0.1:{free_port()}"
    router = spawn(btfleet_cmd("router", "--listen", f"tcp/127.0.0.1:{free_port()}", "--connect", peer))
    read_line_with(router, "router ready", timeout=30)

    def log() -> str:
        with open(router.stderr.name) as f:
            return f.read()

    wait_for(lambda: "connecting to" in log(), timeout=10, interval=0.1, what="the router's start line")
    assert f"connecting to {peer} (retrying until it answers)" in log() and "connected to" not in log()
    other = spawn(btfleet_cmd("router", "--listen", peer))
    read_line_with(other, "router ready", timeout=30)
    wait_for(lambda: "connected to router" in log(), timeout=30, interval=0.2, what="the link to the peer router")
