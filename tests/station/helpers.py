"""Test-side pieces for station tests: a clock publisher standing in for the world, stations, queries."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.messages import Clock, Point, Pose, TaskList, TaskQuery, TaskRecord, TaskSubmission
from protocol.transport import Node, TransportSettings
from station.intake import Bounds
from station.rounds import AuctionConfig
from station.server import StationConfig, StationServer
from tests.conftest import btfleet_cmd
from tests.station.peers.bidder import Bidder

BOUNDS = Bounds(-20, -20, 20, 20)
#: Quick auctions for tests, in simulated seconds (the test clock runs 5x real time).
FAST = AuctionConfig(bid_window_s=1.0, announce_retry_s=0.25, award_retry_s=0.25, award_attempts=8, backoff_base_s=0.5)


class ClockPublisher:
    """Publishes ``Clock`` on the world's key, as the world would: ``dt`` simulated seconds per ``period``."""

    def __init__(self, endpoint: str, fleet: str, dt: float = 0.05, period: float = 0.01) -> None:
        self.node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "world", WORLD_ID)
        self.dt, self.period = dt, period
        self.t, self.step = 0.0, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="test-clock")

    def start(self) -> ClockPublisher:
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.step += 1
            self.t = round(self.step * self.dt, 6)
            self.node.publish(keys.CLOCK, Clock(t=self.t, step=self.step, dt=self.dt))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.node.close()


class InProcessStation:
    """The real StationServer on its own thread (the main loop is the same as in the process)."""

    def __init__(self, endpoint: str, fleet: str, db: Path, id_: str = "s1", **overrides) -> None:
        cfg = StationConfig(fleet=fleet, id=id_, pose=Pose(x=0, y=0), db=db, bounds=BOUNDS, auction=FAST)
        for name, value in overrides.items():
            setattr(cfg, name, value)
        self.server = StationServer(cfg, TransportSettings(mode="client", connect=[endpoint]))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.server.run, args=(self._stop,), daemon=True, name=f"st-{id_}")
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)


def submission(start=(0, 0), goal=(5, 5), **kw) -> TaskSubmission:
    return TaskSubmission(start=Point(x=start[0], y=start[1]), goal=Point(x=goal[0], y=goal[1]), **kw)


def submit(node: Node, station: str, sub: TaskSubmission, timeout: float = 3.0):
    (reply,) = node.query(keys.SUBMIT, station, sub, timeout=timeout)
    return reply


def records(node: Node, station: str = "*", timeout: float = 2.0) -> dict[str, TaskRecord]:
    out = {}
    for answer in node.query(keys.TASKS, station, TaskQuery(), timeout=timeout):
        if isinstance(answer, TaskList):
            out.update({r.task.header.id: r for r in answer.tasks})
    return out


def wait_until(predicate, timeout: float, what: str, explain=None):
    """Poll ``predicate``; on time-out fail naming ``what`` and, if given, what ``explain()`` says."""
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}" + (f"\n{explain()}" if explain else ""))


def story(db: Path, task_ids=None) -> str:
    """A station database's audit trail, one line per event, for failure messages."""
    from station.store import read_events

    return "\n".join(
        f"{e.t} {e.task_id} {e.state} {e.robot} r{e.round} {e.reason}"
        for e in read_events(db)
        if task_ids is None or e.task_id in task_ids
    )


class ProcessRig:
    """For tests of station processes: a test clock, a client node, in-process bidders and the ``btfleet``
    command line, all on this test's router; ``close`` stops the bidders and the clock. A test's fixture adds
    how it starts its stations (a subclass with a ``station`` method)."""

    def __init__(self, endpoint: str, fleet: str, make_node, db: Path) -> None:
        self.endpoint, self.fleet, self.db = endpoint, fleet, db
        self.publisher = ClockPublisher(endpoint, fleet).start()
        self.client = make_node("client", "tester")
        self._make_node = make_node
        self._bidders: list[Bidder] = []

    def bidder(self, robot: str, value: float, **kw) -> Bidder:
        b = Bidder(self._make_node("robot", robot), value=value, **kw).start()
        self._bidders.append(b)
        return b

    def cli(self, *args: str, timeout: float = 30) -> subprocess.CompletedProcess:
        """``btfleet GROUP COMMAND ...`` (the first two words of ``args``) on this fleet and router."""
        cmd = btfleet_cmd(*args[:2], "--fleet", self.fleet, "--connect", self.endpoint, *args[2:])
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)

    def close(self) -> None:
        for b in self._bidders:
            b.stop()
        self.publisher.close()
