"""A fleet member: holds a liveliness token and publishes StepDone every 0.2 s until SIGTERM.

Fleet and router come from BTFLEET_FLEET / BTFLEET_CONNECT, as for every btfleet process.
Usage: python -m tests.fleet.launch.procs.member ROLE ID
"""

from __future__ import annotations

import os
import signal
import sys
import time

from protocol import keys
from protocol.messages import StepDone
from protocol.transport import Node, TransportSettings

if __name__ == "__main__":
    role, id_ = sys.argv[1], sys.argv[2]
    stop = False

    def on_term(*_):
        global stop
        stop = True

    signal.signal(signal.SIGTERM, on_term)
    node = Node(TransportSettings.from_env(), os.environ["BTFLEET_FLEET"], role, id_)
    node.declare_alive()
    print(f"member {role}/{id_} alive", flush=True)
    step = 0
    try:
        while not stop:
            node.publish(keys.STEP_DONE, StepDone(participant=id_, role=role, step=step))
            print(f"tick {step}", flush=True)
            step += 1
            time.sleep(0.2)
    finally:
        node.close()
