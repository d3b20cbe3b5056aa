"""What a robot perceives: a planar range scan by pymunk segment queries, and collision bookkeeping.

Ray ``i`` leaves the robot's centre at heading ``theta + angle_min + i * angle_increment`` and reads the
distance to the first shape it meets (walls, other robots, dynamic obstacles), or ``range_max`` if none.
The robot's own shape is skipped because the query filter shares its non-zero group.

A world casts every robot's rays every step, so ``ranges`` calls Chipmunk's first-hit query directly with
one reused result buffer (pymunk's wrapper allocates the buffer and builds a Shape, two Vec2d and a
result per ray: two thirds of the time); the distances are the same.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from protocol.messages import RangeScan

from .params import SensorParams

try:  # pymunk's own cffi binding: the query without the per-ray Python objects
    from pymunk._chipmunk_cffi import ffi as _ffi
    from pymunk._chipmunk_cffi import lib as _lib
except ImportError:  # pragma: no cover - another pymunk layout: the public wrapper
    _ffi = _lib = None


class Scanner:
    """A range sensor with fixed rays; ``scan`` returns one ``RangeScan`` per call."""

    def __init__(self, p: SensorParams) -> None:
        self.p = p
        self.angle_min = -p.fov / 2
        full = p.fov >= 2 * math.pi - 1e-9
        self.angle_increment = p.fov / (p.rays if full else max(p.rays - 1, 1))
        self.angles = self.angle_min + self.angle_increment * np.arange(p.rays)
        self._info = _ffi.new("cpSegmentQueryInfo *") if _ffi is not None else None

    def ranges(self, space: pymunk.Space, x: float, y: float, theta: float, filt: pymunk.ShapeFilter) -> list[float]:
        rmax = self.p.range_max
        dx = np.cos(self.angles + theta) * rmax
        dy = np.sin(self.angles + theta) * rmax
        ends = zip((dx + x).tolist(), (dy + y).tolist(), strict=True)
        start = (x, y)
        if self._info is None:
            query = space.segment_query_first
            return [rmax if (hit := query(start, end, 0.0, filt)) is None else hit.alpha * rmax for end in ends]
        query, info, null, cp_space = _lib.cpSpaceSegmentQueryFirst, self._info, _ffi.NULL, space._space
        return [rmax if query(cp_space, start, end, 0.0, filt, info) == null else info.alpha * rmax for end in ends]

    def scan(self, space: pymunk.Space, x: float, y: float, theta: float, filt: pymunk.ShapeFilter) -> RangeScan:
        return RangeScan(
            angle_min=self.angle_min,
            angle_increment=self.angle_increment,
            range_max=self.p.range_max,
            ranges=self.ranges(space, x, y, theta, filt),
        )


class CollisionLog:
    """Counts collisions by kind: a new contact of a robot with a wall, robot or obstacle it was not touching.

    Contacts are tracked per (robot, other shape) through pymunk's begin/separate callbacks; a robot sliding
    along one wall made of several merged rectangles counts once, because a collision is counted only when
    the robot goes from touching no shape of that kind to touching one.
    """

    def __init__(self) -> None:
        self.touching: dict[tuple[int, str], int] = {}
        #: New collisions since the last ``take``: (robot index, kind, other's name).
        self.new: list[tuple[int, str, str]] = []

    def begin(self, robot: int, kind: str, other: str) -> None:
        key = (robot, kind)
        n = self.touching.get(key, 0)
        if n == 0:
            self.new.append((robot, kind, other))
        self.touching[key] = n + 1

    def separate(self, robot: int, kind: str) -> None:
        key = (robot, kind)
        self.touching[key] = max(self.touching.get(key, 0) - 1, 0)

    def take(self) -> list[tuple[int, str, str]]:
        out, self.new = self.new, []
        return out
