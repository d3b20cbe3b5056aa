"""ReturnAndRecharge: reserve a dock at the nearest station with one free, drive there, dock and charge.

The leaf never blocks: it returns SUCCESS while the robot is on its way or charging, so the tree goes on
to negotiate (seed 3.2.1: a robot returning or docked still takes part in auctions). It returns FAILURE
only when no dock can be reached (then CallHelp says why). When the tree stops ticking it (the robot won
a task) ``cancel`` gives the dock back.

Stations answer ``DockRequest`` with ``DockReservation`` (granted with the dock's position, queued with a
waiting spot and a place in line, or denied); the request is re-sent until an answer comes, and every new
reservation (``rseq``) is acknowledged at once (the station re-sends it until then). Queued, the robot
drives to its waiting spot around the docks' approach and stands there until it is granted a dock. With
no station process heard (``StationInfo``), or none answering, the robot drives to a dock of the map's
nearest station site without a reservation: the k-th dock for the k-th robot in id order, so robots
without a station do not all head for one dock.

On docking the return leg becomes a CID row and the CID's recharge check runs (retraining on the worker
thread when more than 20 % of its rows are new); the retrained network is swapped in on undocking,
waiting for the thread in lockstep runs so the swap happens at the same step every time. Docking
(``Recharged``: the tasks given up may be bid for again) and no reachable dock (``NeedHelp``) are decisions
returned for the agent to apply.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

from protocol import keys
from protocol.messages import DockAction, DockGrant, DockRequest, DockReservation, HelpReason

from .bt import FAILURE, SUCCESS
from .context import Outbox, RobotContext
from .decisions import NeedHelp, Outcome, Recharged
from .driver import Steering
from .robot_cid import Leg, RobotCID

log = logging.getLogger("btfleet.robot.recharge")

Point = tuple[float, float]


class Recharger:
    """The ReturnAndRecharge leaf's state; ``keep_alive`` is the lockstep Keep-alive while a retraining
    is waited for."""

    def __init__(self, ctx: RobotContext, cid: RobotCID, steering: Steering, out: Outbox, *,
                 keep_alive: Callable[[], object], resend_s: float = 1.0, answer_timeout_s: float = 5.0,
                 dock_tolerance_m: float = 0.12) -> None:  # fmt: skip
        self.ctx = ctx
        self.cid = cid
        self.steering = steering
        self.out = out
        self.keep_alive = keep_alive
        self.resend_s = resend_s
        self.answer_timeout_s = answer_timeout_s
        self.dock_tolerance_m = dock_tolerance_m
        self.phase = "idle"  # idle, reserving, queued, driving, docked
        self.station: str | None = None
        self.dock: Point | None = None
        #: Queued: the waiting spot the station gave, and the docks' approach discs kept out of until granted.
        self.wait_at: Point | None = None
        self.keep_out: tuple[tuple[float, float, float], ...] = ()
        #: The station's last reservation number heard (acknowledged with every request).
        self.rseq = 0
        self.reserved = False
        self.seq = 0
        self.asked_at = -math.inf
        self.first_asked = 0.0
        self.refused: set[str] = set()
        self.leg: Leg | None = None
        self.last_tick = -1
        self.dockings = 0

    @property
    def active(self) -> bool:
        return self.phase != "idle"

    # The leaf ------------------------------------------------------------------------------------------
    def tick(self) -> Outcome:
        ag = self.ctx
        self.last_tick = ag.tick_no
        if ag.body.docked():
            if self.phase != "docked":
                self._docked()
                return Outcome(SUCCESS, (Recharged(),))
            return Outcome(SUCCESS)
        if self.phase == "docked":  # pushed off the dock: find one again
            self.phase = "idle"
        if self.phase == "idle" and not self._choose():
            return Outcome(FAILURE, (NeedHelp(HelpReason.CANNOT_RETURN, "no station with a reachable dock"),))
        if self.phase in ("reserving", "queued"):
            if ag.now - self.asked_at >= self.resend_s * (3 if self.phase == "queued" else 1):
                self._request(DockAction.RESERVE)
            if self.phase == "queued" and self.wait_at is not None:
                self.steering.toward(self.wait_at, 0.25, self.keep_out)  # then stands there (arrived)
            if self.phase == "reserving" and ag.now - self.first_asked > self.answer_timeout_s:
                log.warning("station %s does not answer dock requests; trying another", self.station)
                self.refused.add(self.station)
                self.phase = "idle"
            return Outcome(SUCCESS)
        if self.phase == "driving":
            step = self.steering.toward(self.dock, self.dock_tolerance_m)
            if step.failed:
                why = NeedHelp(HelpReason.CANNOT_RETURN, f"cannot reach the dock of {self.station}: {step.reason}")
                self.cancel()
                return Outcome(FAILURE, (why,))
        return Outcome(SUCCESS)

    def cancel(self) -> None:
        """The robot leaves for a task (or help): give the dock back; swap in a retrained CID on undocking."""
        ag = self.ctx
        was_docked = self.phase == "docked"
        if self.reserved and self.station is not None:
            self._request(DockAction.RELEASE)
        self.phase, self.reserved, self.dock, self.station, self.leg = "idle", False, None, None, None
        self.wait_at, self.keep_out, self.rseq = None, (), 0
        self.refused.clear()
        self.steering.stop()
        if was_docked:
            self.cid.swap(ag.now, wait=ag.lockstep, keep_alive=self.keep_alive)

    # Choosing a dock -----------------------------------------------------------------------------------
    def _choose(self) -> bool:
        ag = self.ctx
        here = ag.position()
        infos = {s: i for s, i in ag.stations.items() if s not in self.refused}
        if infos:
            free = {s: i for s, i in infos.items() if i.docks_free > 0} or infos
            sid = self._nearest(here, {s: (i.pose.x, i.pose.y) for s, i in free.items()})
            if sid is None:
                return False
            self.station, self.phase, self.first_asked, self.rseq = sid, "reserving", ag.now, 0
            self._request(DockAction.RESERVE)
            self._start_leg(here, (free[sid].pose.x, free[sid].pose.y))
            return True
        # No station answers, so nobody reserves: robots spread over a site's docks by rank rather than
        # all heading for the same one; a site whose station refused or went quiet only as a last resort.
        sites = {s.id: s for s in ag.map_stations if s.docks}
        sites = {s: site for s, site in sites.items() if s not in self.refused} or sites
        sid = self._nearest(here, {s: (site.docks[0].x, site.docks[0].y) for s, site in sites.items()})
        if sid is None:
            return False
        docks = sites[sid].docks
        k = sorted(ag.alive_robots | {ag.id}).index(ag.id) % len(docks)
        self.station, self.dock, self.phase = sid, (docks[k].x, docks[k].y), "driving"
        log.info("no station heard: heading for dock %d of %s at (%.2f, %.2f) unreserved", k, sid, *self.dock)
        self._start_leg(here, self.dock)
        return True

    def _nearest(self, here: Point, targets: dict[str, Point]) -> str | None:
        best = None
        for sid, point in sorted(targets.items()):
            route = self.cid.route([here, point])
            if route is not None and (best is None or route[0] < best[0]):
                best = (route[0], sid)
        return best[1] if best else None

    def _start_leg(self, here: Point, target: Point) -> None:
        ag = self.ctx
        self.leg = self.cid.begin("virtual", here, target, ag.now, ag.battery(), ag.odometer())

    def _request(self, action: DockAction) -> None:
        ag = self.ctx
        self.seq += 1
        self.asked_at = ag.now
        req = DockRequest(robot=ag.id, station=self.station, action=action, seq=self.seq, t=ag.now, acked=self.rseq)
        self.out.publish(keys.DOCK_REQUEST, req, subject=self.station)

    def _docked(self) -> None:
        """Docked: the return leg becomes a CID row and the recharge check runs (the caller decides
        ``Recharged``: the tasks given up may be tried again)."""
        ag = self.ctx
        self.phase = "docked"
        self.dockings += 1
        self.steering.stop()
        if self.leg is not None and ag.now > self.leg.t0:
            self.cid.store_row(self.leg.row(ag.now, ag.battery(), ag.odometer(), "finished", ag.position()))
        self.leg = None
        log.info("docked at %s (battery %.1f %%)", ag.body.state.dock_station or self.station, ag.battery())
        self.cid.on_recharge()

    # Inbox ---------------------------------------------------------------------------------------------
    def on_reservation(self, msg: DockReservation) -> None:
        if msg.station != self.station or self.phase not in ("reserving", "queued", "driving"):
            return
        if msg.rseq:
            if msg.rseq <= self.rseq:
                return  # a re-send of what it knows
            self.rseq = msg.rseq
            self._request(DockAction.RESERVE)  # the acknowledgement (stations re-send until they hear it)
        if msg.status == DockGrant.GRANTED and msg.position is not None:
            self.reserved, self.dock, self.wait_at = True, (msg.position.x, msg.position.y), None
            if self.phase != "driving":
                log.info("dock %s of %s granted at (%.2f, %.2f)", msg.dock, msg.station, *self.dock)
            self.phase = "driving"
        elif msg.status == DockGrant.QUEUED:
            self.reserved, self.phase = True, "queued"
            spot = (msg.wait_at.x, msg.wait_at.y) if msg.wait_at is not None else None
            moved, self.wait_at = spot != self.wait_at, spot
            self.keep_out = tuple((p.x, p.y, msg.approach_m) for p in msg.approach)
            if moved and spot is not None:
                log.info("queued at %s, place %d: waiting at (%.2f, %.2f)", msg.station, msg.queue_position,
                         *self.wait_at)  # fmt: skip
        elif msg.status == DockGrant.DENIED:
            log.info("station %s denied a dock: %s", msg.station, msg.reason)
            self.refused.add(msg.station)
            self.phase, self.reserved, self.rseq = "idle", False, 0
