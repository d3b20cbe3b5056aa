"""The docks' approach kept clear: a robot plans around the docks of every station its drive does not end at.

Stations hand a queued robot the docks' approach with its waiting spot (``DockReservation.approach``); a
robot that is not queued (on its way to a task, passing a station, going to a dock it was granted) keeps
out of it too, from the map's station sites (``StationSite.docks``, the docks a station uses when the map
defines them): a disc of ``DOCK_APPROACH_M`` round each dock, for every station but the ones that have a
dock within reach of the drive's goal (its own dock, a task point next to a dock: the drive must go in
there). The discs go to the planner as keep-out (``Driver.go``), which drops them when no path is found
with them (a start inside one).
"""

from __future__ import annotations

import math

from protocol.messages import StationSite
from protocol.messages.station import DOCK_APPROACH_M

Point = tuple[float, float]
Discs = tuple[tuple[float, float, float], ...]

#: A goal this much beyond a dock's approach still counts as at that station (its docks are not kept out of).
SLACK_M = 0.3


def approaches(sites: list[StationSite], goal: Point | None = None) -> Discs:
    """The approach discs (x, y, radius) of every station's docks, but those of a station whose docks the
    drive to ``goal`` ends at (``None``: every station's)."""
    out = []
    for site in sorted(sites, key=lambda s: s.id):
        docks = [(d.x, d.y) for d in site.docks]
        if goal is not None and any(math.dist(goal, d) < DOCK_APPROACH_M + SLACK_M for d in docks):
            continue
        out += [(x, y, DOCK_APPROACH_M) for x, y in docks]
    return tuple(out)
