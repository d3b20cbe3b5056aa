"""What the ROS 2 path adds to a velocity command, cmd_vel to the world, against btfleet's own path in the same run.

One real router (a router-mode Zenoh session on a free loopback port), a real world server speaking ROS 2
(``ServerOptions(ros2=True)``, the paper map, free-running) in a thread, and one robot registered with it.
The robot's two platforms send alternately, a few milliseconds apart, each command with a velocity no
other command has:

- native: ``ZenohWorldPlatform.send_velocity`` (a msgspec ``VelocityCommand`` on btfleet's key);
- ROS 2: ``Ros2Platform.send_velocity`` (a CDR ``geometry_msgs/Twist`` with rmw_zenoh's attachment on
  ``0/<id>/cmd_vel/...``), which the world checks (type, hash) and decodes on its main loop.

The latency of a command is from just before ``send_velocity`` to the moment the world's main loop applies
it (``World.command``, wrapped here to take the time). Both paths go through the same router, the same
inbox and the same loop, so the difference is what the ROS 2 path adds. The goal is at most 1 ms at p50.

Usage: ``python bench/ros2.py [--commands 2000] [--gap-ms 5]``; ``--smoke`` sends 200. The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from fleet.run.procs import free_port  # noqa: E402
from protocol import keys  # noqa: E402
from protocol.messages import RegistrationReply, RobotRegistration  # noqa: E402
from protocol.transport import Node, TransportSettings, open_session  # noqa: E402
from robot_agent.platforms.ros2 import Ros2Platform, Ros2Settings  # noqa: E402
from robot_agent.platforms.world import ZenohWorldPlatform  # noqa: E402
from world_server.maps import load_map  # noqa: E402
from world_server.server import ServerOptions, WorldServer  # noqa: E402
from world_server.world import World  # noqa: E402

GOAL_P50_MS = 1.0


def percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, round(q * (len(values) - 1)))]


def run(commands: int, gap_s: float) -> dict:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(TransportSettings(mode="router", listen=[endpoint]))
    settings = TransportSettings(mode="client", connect=[endpoint])
    fleet = f"bench-ros2-{free_port()}"
    world = World(load_map("paper"), seed=0)
    server = WorldServer(world, settings, fleet, ServerOptions(ros2=True))
    applied: dict[float, float] = {}
    command = world.command

    def timed_command(robot_id: str, v: float, w: float):
        applied[v] = time.perf_counter()
        return command(robot_id, v, w)

    world.command = timed_command
    server.open()
    stop = threading.Event()
    thread = threading.Thread(target=server.run, args=(stop,), daemon=True)
    thread.start()
    node = Node(settings, fleet, "robot", "b1")
    registration = RobotRegistration(robot="b1", radius_m=0.25, max_v=0.5, max_w=1.5)
    native = ZenohWorldPlatform(node, registration, 10.0)
    ros = Ros2Platform(node, registration, 10.0, Ros2Settings.parse("/b1", 0, [], False, False), lambda: None)
    try:
        deadline = time.monotonic() + 10
        while not any(isinstance(a, RegistrationReply) and a.accepted
                      for a in node.query(keys.REGISTER, keys.WORLD_ID, registration, timeout=1.0)):  # fmt: skip
            if time.monotonic() > deadline:
                raise SystemExit("error: the world did not register the bench robot within 10 s")
        time.sleep(0.5)  # the world's cmd_vel subscription reaches the router
        sent: dict[str, dict[float, float]] = {"native": {}, "ros2": {}}
        cost: dict[str, list[float]] = {"native": [], "ros2": []}
        for i in range(commands):
            path = "native" if i % 2 == 0 else "ros2"
            v = round(0.1 + i * 1e-4, 6)
            platform = native if path == "native" else ros
            t0 = time.perf_counter()
            platform.send_velocity(v, 0.0)
            cost[path].append(time.perf_counter() - t0)
            sent[path][v] = t0
            time.sleep(gap_s)
        time.sleep(0.3)
    finally:
        stop.set()
        thread.join(5)
        server.close()
        node.close()
        router.close()
    out: dict = {"commands": commands, "gap_ms": gap_s * 1e3}
    for path, times in sent.items():
        lat = [(applied[v] - t0) * 1e3 for v, t0 in times.items() if v in applied]
        out[path] = {
            "received": len(lat), "sent": len(times),
            "p50_ms": round(percentile(lat, 0.5), 3), "p99_ms": round(percentile(lat, 0.99), 3),
            "send_us": round(statistics.median(cost[path]) * 1e6, 1),
        }  # fmt: skip
    out["added_p50_ms"] = round(out["ros2"]["p50_ms"] - out["native"]["p50_ms"], 3)
    out["added_p99_ms"] = round(out["ros2"]["p99_ms"] - out["native"]["p99_ms"], 3)
    out["ratio_p50"] = round(out["ros2"]["p50_ms"] / out["native"]["p50_ms"], 2)
    out["goal_met"] = out["added_p50_ms"] <= GOAL_P50_MS
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commands", type=int, default=2000)
    ap.add_argument("--gap-ms", type=float, default=5.0)
    ap.add_argument("--smoke", action="store_true", help="200 commands: a check that it runs")
    args = ap.parse_args()
    res = run(200 if args.smoke else args.commands, args.gap_ms / 1e3)
    for path in ("native", "ros2"):
        r = res[path]
        print(f"{path:7s} cmd_vel -> world: p50 {r['p50_ms']:.3f} ms, p99 {r['p99_ms']:.3f} ms "
              f"({r['received']}/{r['sent']} applied; send_velocity {r['send_us']:.0f} us)")  # fmt: skip
    print(f"ROS 2 adds {res['added_p50_ms']:+.3f} ms at p50 ({res['ratio_p50']:.2f}x native), "
          f"{res['added_p99_ms']:+.3f} ms at p99; goal <= {GOAL_P50_MS:g} ms at p50: "
          f"{'met' if res['goal_met'] else 'MISSED'}")  # fmt: skip
    print(json.dumps(res))
    if res["native"]["received"] < res["native"]["sent"] or res["ros2"]["received"] < res["ros2"]["sent"]:
        raise SystemExit("error: some commands never reached the world")


if __name__ == "__main__":
    main()
