"""A process that crashes on purpose: records each start, prints a line, exits with a status.

Usage: python -m tests.fleet.launch.procs.crasher RUNS_FILE STATUS [SECONDS]
"""

from __future__ import annotations

import sys
import time

if __name__ == "__main__":
    runs_file, status = sys.argv[1], int(sys.argv[2])
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
    with open(runs_file, "a") as f:
        f.write(f"{time.time()}\n")
    print(f"crasher run, exiting with {status}", flush=True)
    time.sleep(seconds)
    sys.exit(status)
