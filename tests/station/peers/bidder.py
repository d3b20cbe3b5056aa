"""A scripted bidder: a stand-in robot that follows the station's message flow, built on protocol.transport.Node.

It is what a robot must do, minus the robot: answer each announcement with a
BID (or an explicit "cannot" while it holds a task), accept at most one award
and decline the rest, answer a repeated award as before, report progress one
sub-task per ``--step`` simulated seconds, and drop its task when the owner
station's TaskStatus names another robot at its round or later.

In-process: ``Bidder(node, value=3.0).start()``. As a process (for kill -9):
``python -m tests.station.peers.bidder FLEET ENDPOINT ROBOT [--value V] [--step S] [--lease-ms MS]``;
it prints ``bidder R ready``, ``accepted <round id>``, ``done <task> <i>``, ``completed <task>``.
"""

from __future__ import annotations

import argparse
import math
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import msgspec

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.messages import Clock, Pose, RobotInfo, TaskProgress, TaskState, TaskStatus
from protocol.messages.auction import AuctionAnnouncement, Award, AwardAck, Bid, BidKind  # what a bidder speaks
from protocol.transport import Envelope, Node, TransportSettings


@dataclass
class Holding:
    task_id: str
    auction_id: str
    round: int
    station: str
    body: list = field(default_factory=list)
    next_at: float = 0.0


class Bidder:
    """One scripted robot. ``value`` is a number or ``f(announcement) -> BID``; ``math.inf`` means cannot."""

    def __init__(
        self,
        node: Node,
        value: float | Callable[[AuctionAnnouncement], float] = 1.0,
        step_s: float = 0.2,
        silent: bool = False,
        decline: bool = False,
        ack: bool = True,
        bid_t: float | None = None,
        log: Callable[[str], None] | None = None,
        capabilities: list[str] | None = None,
    ) -> None:
        self.node, self.value, self.step_s = node, value, step_s
        #: With capabilities, it says what it can do as robots do (RobotInfo every simulated second) and
        #: answers CANNOT for a task that requires more, with the robot's reason.
        self.capabilities = capabilities
        self._info_at = -math.inf
        self.silent, self.decline, self.ack_awards, self.bid_t = silent, decline, ack, bid_t
        self.log = log or (lambda _line: None)
        self.id = node.id
        self.now = 0.0
        self.holding: Holding | None = None
        self.accepted: list[str] = []
        self.completed: list[str] = []
        self.dropped: list[str] = []
        self.declined: list[str] = []
        self.announcements: list[AuctionAnnouncement] = []
        self.awards: list[Award] = []
        self._answers: dict[str, bool] = {}  # auction id -> what we answered
        #: Final reports the owner has not confirmed yet: re-sent every ``confirm_s`` (the owner may be down).
        self.unconfirmed: dict[str, tuple[str, TaskProgress]] = {}
        self.confirm_s = 1.0
        self._resent_at = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        k = node.keys
        node.subscribe(
            [
                k.key(keys.CLOCK, WORLD_ID),
                k.any_speaker(keys.ANNOUNCE, role="station"),
                k.any_speaker(keys.AWARD, subject=self.id, role="station"),
                k.any_speaker(keys.TASK_STATUS, role="station"),
            ]
        )
        node.declare_alive()

    # Running ------------------------------------------------------------------------------------------
    def start(self) -> Bidder:
        self._thread = threading.Thread(target=self.run, name=f"bidder-{self.id}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)

    def run(self) -> None:
        while not self._stop.is_set():
            self.node.inbox.wait(0.05)
            for item in self.node.inbox.drain():
                if isinstance(item, Envelope):
                    self.handle(item)

    def handle(self, env: Envelope) -> None:
        msg = env.msg
        if isinstance(msg, Clock):
            self.now = msg.t
            self._work()
            if self.capabilities is not None and self.now - self._info_at >= 1.0:
                self._info_at = self.now
                self.node.publish(keys.ROBOT_INFO, RobotInfo(robot=self.id, capabilities=self.capabilities, t=self.now))
        elif isinstance(msg, AuctionAnnouncement):
            self._on_announce(msg)
        elif isinstance(msg, Award):
            self._on_award(msg)
        elif isinstance(msg, TaskStatus):
            self._on_status(msg, env.parts.speaker)

    # The flow -----------------------------------------------------------------------------------------
    def _on_announce(self, ann: AuctionAnnouncement) -> None:
        self.announcements.append(ann)
        if self.silent:
            return
        value = self.value(ann) if callable(self.value) else self.value
        missing = (
            [c for c in ann.task.requirements if c not in self.capabilities] if self.capabilities is not None else []
        )
        cannot = self.holding is not None or not math.isfinite(value) or bool(missing)
        why = f"unmet requirements: {', '.join(missing)}" if missing else ("holding a task" if self.holding else "")
        bid = Bid(
            auction_id=ann.auction_id,
            round=ann.round,
            robot=self.id,
            kind=BidKind.CANNOT if cannot else BidKind.BID,
            value=math.inf if cannot else value,
            pose=Pose(x=0, y=0),
            battery_pct=90,
            reason=why,
            t=self.bid_t if self.bid_t is not None else self.now,
        )
        self.node.publish(keys.BID, bid, subject=ann.auctioneer)

    def _on_award(self, award: Award) -> None:
        self.awards.append(award)
        if not self.ack_awards:
            return
        before = self._answers.get(award.auction_id)
        if before is not None:  # a repeated award gets the same answer
            self._ack(award, before, "repeat")
            return
        if self.decline or (self.holding is not None and self.holding.auction_id != award.auction_id):
            why = "scripted to decline" if self.decline else f"already holding {self.holding.task_id}"
            self._answers[award.auction_id] = False
            self.declined.append(award.auction_id)
            self._ack(award, False, why)
            return
        self._answers[award.auction_id] = True
        body = list(award.task.body) if award.task else []
        self.holding = Holding(award.task_id, award.auction_id, award.round, award.auctioneer, body, self.now)
        self.accepted.append(award.auction_id)
        self._ack(award, True, "")
        self.log(f"accepted {award.auction_id}")

    def _ack(self, award: Award, accept: bool, reason: str) -> None:
        msg = AwardAck(
            auction_id=award.auction_id, round=award.round, robot=self.id, accept=accept, reason=reason, t=self.now
        )
        self.node.publish(keys.AWARD_ACK, msg, subject=award.auctioneer)

    def _on_status(self, status: TaskStatus, speaker: str) -> None:
        final = self.unconfirmed.get(status.task_id)
        if final and speaker == final[0] and status.state == TaskState.COMPLETED:
            del self.unconfirmed[status.task_id]
        h = self.holding
        if h is None or status.task_id != h.task_id or speaker != h.station:
            return
        if status.state == TaskState.TRANSFERRING:  # names the robot handing over, not the taker
            return
        if status.round >= h.round and status.robot != self.id:  # the owner's record names someone else
            self.dropped.append(h.auction_id)
            self.log(f"dropped {h.auction_id}")
            self.holding = None

    def _work(self) -> None:
        """One sub-task done per ``step_s`` simulated seconds; progress after each."""
        if self.unconfirmed and self.now - self._resent_at >= self.confirm_s:
            self._resent_at = self.now
            for station, final in self.unconfirmed.values():
                self.node.publish(keys.PROGRESS, final, subject=station)
        h = self.holding
        if h is None or self.now < h.next_at + self.step_s:
            return
        h.next_at = self.now
        todo = next((i for i, s in enumerate(h.body) if not s.done), None)
        if todo is not None:
            h.body[todo] = msgspec.structs.replace(h.body[todo], done=True)
        n_done = sum(s.done for s in h.body)
        state = TaskState.COMPLETED if n_done == len(h.body) else TaskState.UNDERWAY
        progress = TaskProgress(
            task_id=h.task_id, robot=self.id, round=h.round, state=state, body=list(h.body), t=self.now
        )
        self.node.publish(keys.PROGRESS, progress, subject=h.station)
        self.log(f"done {h.task_id} {n_done}")
        if state == TaskState.COMPLETED:
            status = TaskStatus(
                task_id=h.task_id, state=TaskState.COMPLETED, station=h.station, robot=self.id, round=h.round
            )
            self.node.publish(keys.TASK_STATUS, status)
            self.unconfirmed[h.task_id] = (h.station, progress)
            self.completed.append(h.task_id)
            self.log(f"completed {h.task_id}")
            self.holding = None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("fleet")
    p.add_argument("endpoint")
    p.add_argument("robot")
    p.add_argument("--value", type=float, default=1.0)
    p.add_argument("--step", type=float, default=0.2, help="simulated seconds per sub-task")
    p.add_argument("--lease-ms", type=int, default=None)
    p.add_argument("--swarm", type=int, default=0, help="run N bidders ROBOT01..ROBOTN, BIDs seeded from the id")
    args = p.parse_args()
    settings = TransportSettings(mode="client", connect=[args.endpoint], lease_ms=args.lease_ms)
    if args.swarm:
        swarm(settings, args)
        return
    node = Node(settings, args.fleet, "robot", args.robot)
    bidder = Bidder(node, value=args.value, step_s=args.step, log=lambda line: print(line, flush=True))
    signal.signal(signal.SIGTERM, lambda *_: bidder._stop.set())
    print(f"bidder {args.robot} ready", flush=True)
    try:
        bidder.run()
    finally:
        node.close()


def swarm(settings: TransportSettings, args: argparse.Namespace) -> None:
    """Many bidders in one process, each with its own session, served by one loop (for benchmarks).

    One loop rather than a thread per bidder: Python threads would queue for the GIL, and the spread
    of the bids would measure that instead of the station.
    """
    import random

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    wakeup = threading.Event()
    bidders = []
    for i in range(1, args.swarm + 1):
        robot = f"{args.robot}{i:02d}"
        node = Node(settings, args.fleet, "robot", robot)
        node.inbox._wakeup = wakeup  # every inbox wakes the one loop
        value = round(random.Random(robot).uniform(1, 100), 3)
        bidders.append(Bidder(node, value=value, step_s=args.step))
    print(f"swarm of {len(bidders)} ready", flush=True)
    while not stop.is_set():
        wakeup.wait(0.05)
        wakeup.clear()
        for b in bidders:
            for item in b.node.inbox.drain():
                if isinstance(item, Envelope):
                    b.handle(item)
    for b in bidders:
        b.node.close()


if __name__ == "__main__":
    main()
