"""Obstacle contacts are counted apart by whether the robot drove into the obstacle or stood and was walked into.

A real pymunk world (the paper map, one wandering obstacle): the obstacle is put beside the robot and sent
through it, or parked in the robot's way while the robot drives at it.
"""

from __future__ import annotations

import numpy as np

from world_server.bodies import RobotSpec
from world_server.maps import load_map
from world_server.world import World


def _world_with_obstacle_near(offset: tuple[float, float]):
    world = World(load_map("paper"), seed=1, obstacles=1)
    x, y = world.free_near((20.0, 25.0, 0.0), 0.6)[:2]
    world.add_robot(RobotSpec("r1"), (x, y, 0.0))
    body = world.crowd.bodies[0]
    body.position = (x + offset[0], y + offset[1])
    world.crowd.controls[0].position = body.position
    world.obstacle_xy = np.asarray([[x + offset[0], y + offset[1]]])
    return world, (x, y)


def _run(world: World, steps: int, goal: tuple[float, float], cmd: tuple[float, float]) -> list:
    events = []
    for _ in range(steps):
        world.crowd.goal[0] = goal
        world.crowd.pause_left[0] = 0.0
        world.command("r1", *cmd)
        events += world.step()
    return events


def test_an_obstacle_walking_into_a_standing_robot_counts_as_robot_stopped():
    world, (x, y) = _world_with_obstacle_near((1.2, 0.0))
    events = _run(world, 80, (x - 2.0, y), (0.0, 0.0))
    c = world.by_id["r1"].collisions
    assert c["obstacle"] >= 1
    assert c["obstacle_stopped"] == c["obstacle"] and c["obstacle_moving"] == 0
    hits = [e for e in events if e.kind == "collision"]
    assert hits and all(e.detail == "obstacle (robot stopped)" for e in hits)


def test_a_robot_driving_into_a_standing_obstacle_counts_as_robot_moving():
    world, _ = _world_with_obstacle_near((1.2, 0.0))
    obstacle_at = tuple(world.obstacle_xy[0])
    _run(world, 80, obstacle_at, (0.4, 0.0))
    c = world.by_id["r1"].collisions
    assert c["obstacle"] >= 1
    assert c["obstacle_moving"] == c["obstacle"] and c["obstacle_stopped"] == 0
