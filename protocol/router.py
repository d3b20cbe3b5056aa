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

from .transport import TransportError, TransportSettings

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
        raise TransportError(f"cannot open the router on {', '.join(endpoints) or '(no endpoints)'}: {exc}") from exc
    settings.listen = endpoints
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    log.info("listening on %s%s", ", ".join(settings.listen), f", connected to {', '.join(connect)}" if connect else "")
    print(f"router ready on {', '.join(settings.listen)}", flush=True)
    try:
        while not stop.wait(0.5):
            pass
    finally:
        session.close()
        log.info("stopped")
