"""A robot's ``RobotState`` as the world publishes it, built from the world alone (no server, no Zenoh).

The server calls it every step; benchmarks and tests call it on a bare ``World`` to drive a robot without
a process around it.
"""

from __future__ import annotations

import math

from protocol.messages import Collisions, Pose, RobotState, Twist
from world_server.world import World


def columns(world: World) -> tuple[list, ...]:
    """The world's per-robot arrays as Python lists, read once per step for every robot's state."""
    return tuple(a.tolist() for a in (world.pose, world.vel, world.battery.pct, world.docked, world.odometer,
                                      world.immobile))  # fmt: skip


def robot_state(world: World, i: int, cols: tuple[list, ...] | None = None) -> RobotState:
    """Robot ``i``'s state now; ``cols`` (from ``columns``) saves re-reading the arrays for every robot."""
    robot = world.robots[i]
    pose, vel, pct, docked, odometer, immobile = cols or columns(world)
    x, y, th = pose[i]
    v, w = vel[i]
    return RobotState(
        robot=robot.spec.id,
        pose=Pose(x=x, y=y, theta=math.remainder(th, math.tau)),
        velocity=Twist(v=v, w=w),
        battery_pct=pct[i],
        docked=docked[i],
        dock_station=robot.dock[0] if robot.dock else None,
        odometer_m=odometer[i],
        collisions=Collisions(**robot.collisions),
        scan=world.scan(i),
        immobile=immobile[i],
        stamp=world.t,
        step=world.steps,
    )
