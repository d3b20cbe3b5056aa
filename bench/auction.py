"""Announce-to-award latency of a real station process with 20 scripted bidders on loopback.

Spawns a Zenoh router, a ``btfleet station`` process and one process holding
20 bidders (each its own Zenoh session), publishes the clock, then submits
tasks one at a time. An observer session notes when the round's announcement
and its award pass by; the difference is the latency (every robot answers, so
each round closes early). For comparison it measures a Zenoh round trip
between two processes through the same router (ping -> echo process -> back).
The last line is JSON.

Usage: python bench/auction.py [--tasks 200] [--bidders 20] [--sync FULL|NORMAL]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from protocol import keys  # noqa: E402
from protocol.keys import WORLD_ID  # noqa: E402
from protocol.messages import Award, Clock, Point, StepDone, TaskSubmission  # noqa: E402
from protocol.transport import Envelope, Node, TransportSettings, open_session  # noqa: E402
from tests.conftest import free_port, stop_all  # noqa: E402


def wait_line(proc: subprocess.Popen, text: str, timeout: float = 30) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if text in line:
            return
        if not line and proc.poll() is not None:
            break
    raise SystemExit(f"{proc.args[:4]} never printed {text!r}: {proc.stderr.read()[-2000:] if proc.stderr else ''}")


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def clock_thread(node: Node, stop: threading.Event) -> threading.Thread:
    """The world's clock at 20 Hz, real time (the station decides on events, not on ticks)."""

    def run() -> None:
        step = 0
        while not stop.wait(0.05):
            step += 1
            node.publish(keys.CLOCK, Clock(t=step * 0.05, step=step, dt=0.05))

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def measure_rtt(endpoint: str, n: int) -> list[float]:
    """Round trips of a small message: this process -> router -> echo process -> router -> back."""
    fleet = f"rtt{os.getpid()}"
    echo = subprocess.Popen(
        [sys.executable, "-m", "tests.protocol.peers.echo_peer", fleet, endpoint],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_line(echo, "echo ready")
        node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "robot", "pinger")
        node.subscribe(node.keys.key(keys.STEP_DONE, "echo"))
        out = []
        for i in range(n + 20):
            t0 = time.perf_counter()
            node.publish(keys.STEP_DONE, StepDone(participant="pinger", step=i))
            while True:
                node.inbox.wait(1.0)
                got = [e for e in node.inbox.drain() if isinstance(e, Envelope) and e.msg.step == i]
                if got:
                    break
                if time.perf_counter() - t0 > 2:
                    raise SystemExit("the echo process stopped answering")
            if i >= 20:  # warm-up first
                out.append((time.perf_counter() - t0) * 1e3)
        node.close()
        return out
    finally:
        echo.terminate()
        echo.wait(5)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--bidders", type=int, default=20)
    ap.add_argument("--sync", default="FULL")
    ap.add_argument("--smoke", action="store_true", help="10 tasks, 3 bidders: a check that it runs")
    args = ap.parse_args()
    if args.smoke:
        args.tasks, args.bidders = 10, 3

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    fleet = f"bench{os.getpid()}"
    router = open_session(TransportSettings(mode="router", listen=[endpoint]))
    tmp = tempfile.TemporaryDirectory()
    procs: list[subprocess.Popen] = []

    def spawn(cmd: list[str]) -> subprocess.Popen:
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
        procs.append(proc)
        return proc

    stop = threading.Event()
    try:
        station = spawn([sys.executable, str(REPO / "cli.py"), "station", "--fleet", fleet, "--connect", endpoint,
                         "--id", "s1", "--pose", "0,0", "--db", str(Path(tmp.name) / "s1.db"),
                         "--bounds", "-50,-50,50,50", "--sync", args.sync, "--log-level", "WARNING"])  # fmt: skip
        wait_line(station, "station s1 ready")
        swarm = spawn([sys.executable, "-m", "tests.station.peers.bidder", fleet, endpoint, "r",
                       "--swarm", str(args.bidders), "--step", "0.05"])  # fmt: skip
        wait_line(swarm, f"swarm of {args.bidders} ready")
        clock = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "world", WORLD_ID)
        clock_thread(clock, stop)
        obs = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "client", "bench")
        obs.subscribe([obs.keys.key(keys.ANNOUNCE, "s1"), obs.keys.key(keys.AWARD, "s1", "*")])
        time.sleep(1.0)  # let the station hear every bidder's liveliness and the clock
        latencies: list[float] = []
        for i in range(args.tasks):
            goal = Point(x=float(i % 40 - 20), y=float(i % 7))
            (reply,) = obs.query(keys.SUBMIT, "s1", TaskSubmission(start=Point(x=0, y=0), goal=goal), timeout=5)
            t_ann = None
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                obs.inbox.wait(0.5)
                now = time.perf_counter()
                for e in obs.inbox.drain():
                    if not isinstance(e, Envelope) or not e.msg.auction_id.startswith(reply.task_id + "/"):
                        continue
                    if isinstance(e.msg, Award):
                        if t_ann is not None:
                            latencies.append((now - t_ann) * 1e3)
                        deadline = 0
                    elif t_ann is None:
                        t_ann = now
            time.sleep(0.05)  # let the winner get going, as a robot would
        rtt = measure_rtt(endpoint, 200)
        result = {
            "bench": "auction",
            "bidders": args.bidders,
            "tasks": len(latencies),
            "sync": args.sync,
            "announce_to_award_ms_p50": round(statistics.median(latencies), 3),
            "announce_to_award_ms_p99": round(pct(latencies, 0.99), 3),
            "zenoh_rtt_ms_p50": round(statistics.median(rtt), 3),
            "zenoh_rtt_ms_p99": round(pct(rtt, 0.99), 3),
            "goal_p50_ms": 5.0,
        }
        result["ratio_p50_to_rtt"] = round(result["announce_to_award_ms_p50"] / result["zenoh_rtt_ms_p50"], 2)
        print(f"announce -> award with {args.bidders} bidders, {len(latencies)} rounds: "
              f"p50 {result['announce_to_award_ms_p50']} ms, p99 {result['announce_to_award_ms_p99']} ms")  # fmt: skip
        print(f"Zenoh round trip between two processes: p50 {result['zenoh_rtt_ms_p50']} ms, "
              f"p99 {result['zenoh_rtt_ms_p99']} ms")  # fmt: skip
        print(json.dumps(result))
        obs.close()
        clock.close()
    finally:
        stop.set()
        stop_all(procs)
        router.close()
        tmp.cleanup()


if __name__ == "__main__":
    main()
