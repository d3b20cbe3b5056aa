"""A scripted station for robot tests: announces tasks, awards them, and records what robots say.

It is a real Zenoh client speaking as ``station/<id>`` (without a liveliness token). With ``pace`` it is a
lockstep participant: it reports ``StepDone`` for every clock step it has seen, so simulated time stands
still while the test is busy deciding (an award comes a step or two after the bids, as from a real
station, not after whatever wall time the test took). It follows the station's message flow: announce ->
bids -> award (carrying the task) re-sent until acknowledged -> progress and completion, which it
confirms with a TaskStatus as a station does.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from protocol import keys
from protocol.keys import WORLD_ID
from protocol.messages import (
    AuctionAnnouncement,
    Award,
    AwardAck,
    Bid,
    Clock,
    GoTo,
    HelpCall,
    MapRequest,
    OccupancyGrid,
    PlannedPath,
    Point,
    RobotInfo,
    StationInfo,
    StationSite,
    StepDone,
    SubTask,
    Task,
    TaskHeader,
    TaskProgress,
    TaskState,
    TaskStatus,
)
from protocol.messages.bt import BtBlackboard, BtStatus  # the tree's monitoring messages
from protocol.transport import Node, TransportSettings
from tests.listen import envelopes, poll_until


@dataclass
class Heard:
    bids: list[Bid] = field(default_factory=list)
    acks: list[AwardAck] = field(default_factory=list)
    progress: list[TaskProgress] = field(default_factory=list)
    statuses: list[tuple[str, TaskStatus]] = field(default_factory=list)
    helps: list[HelpCall] = field(default_factory=list)
    infos: list[RobotInfo] = field(default_factory=list)
    announces: list[tuple[str, AuctionAnnouncement]] = field(default_factory=list)
    bt: list[BtStatus] = field(default_factory=list)
    paths: list[PlannedPath] = field(default_factory=list)
    blackboards: list[BtBlackboard] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._lists = {Bid: self.bids, AwardAck: self.acks, TaskProgress: self.progress, HelpCall: self.helps,
                       RobotInfo: self.infos, BtStatus: self.bt, PlannedPath: self.paths,
                       BtBlackboard: self.blackboards}  # fmt: skip
        #: Kept with the speaker of their key (a station or a robot that runs a transfer round).
        self._with_speaker = {TaskStatus: self.statuses, AuctionAnnouncement: self.announces}

    def add(self, msg, speaker: str) -> None:
        """Keep ``msg`` in its list (with its ``speaker`` where that tells station from robot)."""
        if type(msg) in self._lists:
            self._lists[type(msg)].append(msg)
        elif type(msg) in self._with_speaker:
            self._with_speaker[type(msg)].append((speaker, msg))


class ScriptedStation:
    def __init__(self, endpoint: str, fleet: str, sid: str = "s1", pace: bool = True) -> None:
        self.id = sid
        self.pace = pace
        self.done_step = -1
        self.node = Node(TransportSettings(mode="client", connect=[endpoint]), fleet, "station", sid)
        k = self.node.keys
        self.node.subscribe(
            [
                k.key(keys.CLOCK, WORLD_ID),
                k.any_speaker(keys.BID, subject=sid),
                k.any_speaker(keys.AWARD_ACK, subject=sid),
                k.any_speaker(keys.PROGRESS, subject=sid),
                k.any_speaker(keys.TASK_STATUS, role="robot"),
                k.any_speaker(keys.HELP),
                k.any_speaker(keys.ROBOT_INFO),
                k.any_speaker(keys.ANNOUNCE, role="robot"),
                k.any_speaker(keys.BT_STATUS),
                k.any_speaker(keys.PATH),
                k.any_speaker(keys.BT_BLACKBOARD),
            ]
        )
        self.heard = Heard()
        self.clock: Clock | None = None
        self.counter = 0
        #: Like a station, it says it is there every simulated second (StationInfo): robots hold a task
        #: without a word from its owner for longer than the lease (robot_agent/lease.py).
        self.site = self._site()
        self._info_at = -1e18

    def close(self) -> None:
        self.node.close()

    def _site(self) -> StationSite | None:
        """This station as the world's map has it (a station the map lacks would become a new return target)."""
        for answer in self.node.query(keys.MAP, WORLD_ID, MapRequest(), timeout=5.0, role="world"):
            if isinstance(answer, OccupancyGrid):
                return next((site for site in answer.stations if site.id == self.id), None)
        return None

    def _info(self, t: float) -> None:
        if self.site is not None and t - self._info_at >= 1.0:
            self._info_at = t
            n = len(self.site.docks)
            info = StationInfo(station=self.id, pose=self.site.pose, docks_total=n, docks_free=n, t=t)
            self.node.publish(keys.STATION_INFO, info)

    @property
    def now(self) -> float:
        return self.clock.t if self.clock else 0.0

    def poll(self, timeout: float = 0.0) -> None:
        for item in envelopes(self.node, timeout):
            m = item.msg
            if isinstance(m, Clock):
                if self.clock is None or m.step > self.clock.step:
                    self.clock = m
                    self._info(m.t)
                continue
            self.heard.add(m, item.parts.speaker)
            if isinstance(m, TaskProgress) and m.state == TaskState.COMPLETED:  # confirm, as the owner station does
                self._status(m.task_id, TaskState.COMPLETED, m.robot, m.round)
        if self.pace and self.clock is not None and self.clock.step > self.done_step:
            self.done_step = self.clock.step
            self.node.publish(keys.STEP_DONE, StepDone(participant=self.id, role="station", step=self.done_step))

    def wait(self, predicate, timeout: float = 30.0, what: str = "condition"):
        return poll_until(self.poll, predicate, timeout, what, 0.02)

    # Tasks --------------------------------------------------------------------------------------------
    def task(
        self, start: tuple[float, float], goal: tuple[float, float], body: list[SubTask] | None = None, **header
    ) -> Task:
        self.counter += 1
        h = TaskHeader(
            id=f"{self.id}-{self.counter:04d}",
            auctioneer=self.id,
            reply_key=self.node.keys.any_speaker(keys.BID, subject=self.id),
            owner_station=self.id,
            start=Point(x=start[0], y=start[1]),
            goal=Point(x=goal[0], y=goal[1]),
            created=self.now,
            **header,
        )
        return Task(header=h, body=body or [GoTo(x=start[0], y=start[1]), GoTo(x=goal[0], y=goal[1])])

    def announce(self, task: Task, round_: int = 1, window_s: float = 1000.0) -> str:
        auction_id = f"{task.header.id}/r{round_}"
        ann = AuctionAnnouncement(
            auction_id=auction_id, round=round_, auctioneer=self.id, task=task.header, deadline=self.now + window_s,
            t=self.now,
        )  # fmt: skip
        self.node.publish(keys.ANNOUNCE, ann)
        return auction_id

    def bid_of(self, auction_id: str, robot: str) -> Bid | None:
        self.poll()
        return next((b for b in self.heard.bids if b.auction_id == auction_id and b.robot == robot), None)

    def wait_bid(self, auction_id: str, robot: str, timeout: float = 20.0) -> Bid:
        return self.wait(lambda: self.bid_of(auction_id, robot), timeout, f"{robot}'s bid for {auction_id}")

    def award(self, task: Task, robot: str, round_: int = 1, timeout: float = 20.0) -> AwardAck:
        """Award until the robot answers (re-sent every 0.2 s wall, as a lossy link would need)."""
        auction_id = f"{task.header.id}/r{round_}"
        extra = {"task": task} if "task" in Award.__struct_fields__ else {}
        deadline = time.monotonic() + timeout
        attempt = 0
        while time.monotonic() < deadline:
            attempt += 1
            award = Award(auction_id=auction_id, round=round_, task_id=task.header.id, robot=robot, auctioneer=self.id,
                          attempt=attempt, t=self.now, **extra)  # fmt: skip
            self.node.publish(keys.AWARD, award, subject=robot)
            end = time.monotonic() + 0.2
            while time.monotonic() < end:
                self.poll(0.02)
                ack = next((a for a in self.heard.acks if a.auction_id == auction_id and a.robot == robot), None)
                if ack is not None:
                    return ack
        raise AssertionError(f"{robot} never acknowledged {auction_id}")

    def assign(self, task: Task, robot: str, timeout: float = 20.0) -> Bid:
        """Announce ``task``, wait for ``robot``'s bid and award it the task, which it must accept; its bid."""
        bid = self.wait_bid(self.announce(task), robot, timeout)
        ack = self.award(task, robot)
        assert ack.accept, ack
        return bid

    def completed(self, task_id: str) -> TaskProgress | None:
        return next((p for p in self.heard.progress if p.task_id == task_id and p.state == TaskState.COMPLETED), None)

    def wait_completed(self, task_id: str, timeout: float = 60.0) -> TaskProgress:
        return self.wait(lambda: self.completed(task_id), timeout, f"completion of {task_id}")

    def _status(self, task_id: str, state: TaskState, robot: str, round_: int) -> None:
        self.node.publish(
            keys.TASK_STATUS,
            TaskStatus(
                task_id=task_id, state=state, station=self.id, robot=robot, round=round_, progress=1.0, t=self.now
            ),
        )


def closest_obstacle_gap(s: ScriptedStation, observer, task_id: str, robot: str = "r1", limit_s: float = 200.0):
    """Poll until ``task_id`` completes or ``limit_s`` simulated seconds pass: (the closest surface gap between
    ``robot`` (radius 0.25 m) and a dynamic obstacle in the world's snapshots, whether the task completed).

    ``observer`` is a world listener (``tests.world_server.client.WorldClient``)."""
    closest = math.inf
    while s.completed(task_id) is None:
        s.poll(0.02)
        observer.poll()
        me = observer.others.get(robot)
        for snap in observer.snapshots[-1:]:
            for ob in snap.obstacles:
                if me is not None:
                    closest = min(closest, math.dist((me.pose.x, me.pose.y), (ob.x, ob.y)) - ob.radius - 0.25)
        if s.now >= limit_s:
            return closest, False
    return closest, True
