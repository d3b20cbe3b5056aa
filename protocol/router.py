"""``btfleet router``: a Zenoh router as a Python session in router mode.

Robots, stations and the world connect to it as clients. Routers on several
hosts connect to each other to span machines.
"""

from __future__ import annotations

import logging
import signal
import threading

from .transport import TransportSettings, open_session

log = logging.getLogger("btfleet.router")
DEFAULT_LISTEN = "tcp/127.0.0.1:7447"


def run_router(listen: list[str], connect: list[str], stop: threading.Event | None = None) -> None:
    """Serve until SIGINT/SIGTERM (or ``stop`` is set), then close the session cleanly."""
    stop = stop or threading.Event()
    settings = TransportSettings(mode="router", listen=listen or [DEFAULT_LISTEN], connect=connect)
    session = open_session(settings)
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
