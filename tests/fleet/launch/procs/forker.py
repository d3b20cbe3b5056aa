"""A process with a child of its own (in its process group), to prove that nothing outlives a stop.

Prints ``forker <pid> grandchild <pid>`` and waits.
Usage: python -m tests.fleet.launch.procs.forker
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

if __name__ == "__main__":
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    print(f"forker {os.getpid()} grandchild {child.pid}", flush=True)
    while True:
        time.sleep(1)
