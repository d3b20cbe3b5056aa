"""A process that ignores SIGTERM, so only the SIGKILL after the grace period stops it.

Usage: python -m tests.fleet.launch.procs.stubborn
"""

from __future__ import annotations

import signal
import time

if __name__ == "__main__":
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    print("stubborn ready, ignoring SIGTERM", flush=True)
    while True:
        time.sleep(1)
