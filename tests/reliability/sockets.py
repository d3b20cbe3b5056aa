"""Which addresses a process listens on, read from /proc (Linux): TCP sockets in LISTEN and bound UDP sockets."""

from __future__ import annotations

import ipaddress
import os


def _address(hex_addr: str) -> tuple[str, int]:
    host, port = hex_addr.split(":")
    raw = bytes.fromhex(host)
    if len(raw) == 4:
        ip = ipaddress.IPv4Address(raw[::-1])
    else:  # four little-endian 32-bit words
        ip = ipaddress.IPv6Address(b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4)))
    return str(ip), int(port, 16)


def listening(pid: int) -> list[tuple[str, str, int]]:
    """(protocol, address, port) of every socket of ``pid`` that accepts connections or datagrams."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for proto in ("tcp", "tcp6", "udp", "udp6"):
        with open(f"/proc/{pid}/net/{proto}") as f:
            for line in f.read().splitlines()[1:]:
                fields = line.split()
                listens = fields[3] == "0A" if proto.startswith("tcp") else fields[3] == "07"
                if fields[9] in inodes and listens:
                    out.append((proto, *_address(fields[1])))
    return out


def not_loopback(pid: int) -> list[tuple[str, str, int]]:
    """The listening sockets of ``pid`` that are reachable from other hosts."""
    return [s for s in listening(pid) if not ipaddress.ip_address(s[1]).is_loopback]


def port_free(port: int) -> bool:
    import socket

    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True
