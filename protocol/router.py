"""``btfleet router``: a Zenoh router as a Python session in router mode.

Robots, stations and the world connect to it as clients. Routers on several
hosts connect to each other to span machines.
"""

from __future__ import annotations

import json
import logging
import signal
import threading

import zenoh

from .transport import TransportError, TransportSettings, zenoh_reason

log = logging.getLogger("btfleet.router")
DEFAULT_LISTEN = "tcp/127.0.0.1:7447"


def run_router(
    listen: list[str], connect: list[str], stop: threading.Event | None = None, config_file: str | None = None
) -> None:
    """Serve until SIGINT/SIGTERM (or ``stop`` is set), then close the session cleanly.

    ``config_file`` is a Zenoh JSON5 configuration (TLS, access control, its own endpoints);
    ``listen`` and ``connect`` override its endpoints when given.
    """
    stop = stop or threading.Event()
    default = [] if config_file else [DEFAULT_LISTEN]
    settings = TransportSettings(mode="router", listen=listen or default, connect=connect, config_file=config_file)
    cfg = settings.zenoh_config()
    endpoints = settings.listen or json.loads(cfg.get_json("listen/endpoints") or "[]")
    if isinstance(endpoints, dict):  # a mode-dependent value: {router: [...], peer: [...]}
        endpoints = endpoints.get("router") or []
    try:
        session = zenoh.open(cfg)
    except zenoh.ZError as exc:
        where = ", ".join(endpoints) or "(no endpoints)"
        raise TransportError(f"cannot open the router on {where}: {zenoh_reason(exc)}") from exc
    settings.listen = endpoints
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    # Zenoh connects in the background and keeps retrying an endpoint with nothing listening yet.
    peers = f", connecting to {', '.join(connect)} (retrying until it answers)" if connect else ""
    log.info("listening on %s%s", ", ".join(settings.listen), peers)
    print(f"router ready on {', '.join(settings.listen)}", flush=True)
    try:
        linked: set[str] = set()
        while not stop.wait(0.5):
            if connect:
                linked = _log_links(session, linked)
    finally:
        session.close()
        log.info("stopped")


def _log_links(session: zenoh.Session, before: set[str]) -> set[str]:
    """Log each router this one links to or loses (what ``--connect`` reached, once it answers)."""
    now = {str(z) for z in session.info.routers_zid()}
    for zid in sorted(now - before):
        log.info("connected to router %s", zid)
    for zid in sorted(before - now):
        log.info("lost router %s (retrying)", zid)
    return now
