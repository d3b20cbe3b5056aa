"""Run the dashboard: bind the socket first (so a busy port is a clear error), then serve with uvicorn.

``serve`` prints ``dashboard ready http://HOST:PORT/ fleet F`` once the server listens, which tests and
``btfleet run --dashboard`` wait for. SIGINT/SIGTERM stop it cleanly; the Zenoh session is closed.
"""

from __future__ import annotations

import asyncio
import ipaddress
import socket
import sys
from typing import Any

from fleet.dashboard.app import make_app
from fleet.dashboard.bridge import FleetBridge
from protocol.transport import TransportSettings


class DashboardError(RuntimeError):
    """Settings the dashboard refuses, with the reason."""


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_exposure(host: str, allow_remote: bool, token: str | None) -> None:
    """Binding beyond loopback needs both an explicit flag and a token of at least 16 characters."""
    if is_loopback(host):
        return
    if not allow_remote:
        raise DashboardError(
            f"--host {host} would expose the fleet's dashboard beyond this machine: "
            "pass --allow-remote and --token (or BTFLEET_DASHBOARD_TOKEN) to do so"
        )
    if not token or len(token) < 16:
        raise DashboardError("--allow-remote needs --token (or BTFLEET_DASHBOARD_TOKEN) of at least 16 characters")


def bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise DashboardError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def serve(
    settings: TransportSettings,
    fleet: str,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    token: str | None = None,
    allow_remote: bool = False,
    rate: float = 15.0,
    mounts: dict[str, Any] | None = None,
) -> None:
    """Serve the dashboard of ``fleet`` until interrupted."""
    import uvicorn

    check_exposure(host, allow_remote, token)
    sock = bind(host, port)
    bound_port = sock.getsockname()[1]
    shown = f"[{host}]" if ":" in host else host
    bridge = FleetBridge(settings, fleet)

    def ready() -> None:
        print(f"dashboard ready http://{shown}:{bound_port}/ fleet {fleet}", flush=True)

    app = make_app(bridge, rate=rate, token=token, loopback_only=is_loopback(host), mounts=mounts, on_ready=ready)
    config = uvicorn.Config(app, log_level="warning", lifespan="on", ws_max_size=1 << 20, access_log=False)
    server = uvicorn.Server(config)
    try:
        asyncio.run(server.serve(sockets=[sock]))
    finally:
        sock.close()
    sys.stdout.flush()
