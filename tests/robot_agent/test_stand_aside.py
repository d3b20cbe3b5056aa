"""Standing robots give way, and robots keep out of the docks' approach, in the real pymunk world.

A robot standing idle on another's goal steps aside (``StandAside``) once the other's announced way leads
over it, and the other arrives; standing still, it would never have. A robot driving past a station's
dock, not holding it, plans around the dock's approach (``approach.approaches`` as ``Steering`` passes it).
Each robot has its own ``Driver`` on the world's map and hears the other's ``RobotIntent`` two steps after
it was sent, as lockstep delivers it.
"""

from __future__ import annotations

import math

from protocol.messages import RobotIntent
from protocol.messages.station import DOCK_APPROACH_M
from robot_agent.approach import approaches
from robot_agent.driver import Driver
from robot_agent.motion import MotionLimits
from robot_agent.neighbours import IDLE_PRIORITY, IntentSender, Neighbours
from robot_agent.planning import Planner
from robot_agent.yielding import Ground, StandAside
from tests.robot_agent.doorway import Outbox, doorway_map
from world_server import states
from world_server.bodies import RobotSpec
from world_server.grid import to_occupancy_grid
from world_server.maps import load_map
from world_server.world import World

HALL = doorway_map("hall", 'stations = [{ id = "s1", pose = [3.5, 5.6, -1.5708], docks = 1 }]')


def _world(tmp_path):
    path = tmp_path / "hall.toml"
    path.write_text(HALL)
    wmap = load_map(path)
    grid = to_occupancy_grid(wmap)
    return World(wmap, seed=1), grid


def _planner(grid) -> Planner:
    return Planner.from_occupancy_grid(grid, robot_radius=0.25, margin=MotionLimits().plan_margin)


def _stand_aside_run(tmp_path, aside_on: bool, steps: int = 700):
    """r1 drives through the doorway to (8.5, 3.0), where r2 stands idle; r2 steps aside when ``aside_on``."""
    world, grid = _world(tmp_path)
    goal = (8.5, 3.0)
    world.add_robot(RobotSpec("r1"), pose=(2.0, 3.0, 0.0))
    world.add_robot(RobotSpec("r2"), pose=(*goal, math.pi / 2))
    driver = Driver(_planner(grid), MotionLimits())
    tables = {r: Neighbours(r) for r in ("r1", "r2")}
    driver.crowd = lambda pose, t: [(n, n.outranks("r1", 0)) for n in tables["r1"].near(pose.x, pose.y, t)]
    p2 = _planner(grid)
    aside = StandAside(MotionLimits(), Ground(lambda p: p2.is_free(p, dynamic=False),
                                              lambda a, b: p2.path_clear([a, b], dynamic=False)))  # fmt: skip
    outs = {r: Outbox() for r in ("r1", "r2")}
    senders = {r: IntentSender(outs[r], r, 0.25) for r in ("r1", "r2")}
    inflight: list[tuple[int, RobotIntent]] = []
    arrived = None
    for k in range(steps):
        for _, msg in [m for m in inflight if m[0] <= k]:
            for table in tables.values():
                table.on_intent(msg)
        inflight = [m for m in inflight if m[0] > k]
        s1, s2 = states.robot_state(world, 0), states.robot_state(world, 1)
        if arrived is None:
            driver.go(goal)
            step = driver.step(s1.pose, (s1.velocity.v, s1.velocity.w), s1.scan, world.t, world.dt)
            arrived = world.t if step.arrived else None
            cmd1 = (step.v, step.w)
        else:
            cmd1 = (0.0, 0.0)
        world.command("r1", *cmd1)
        senders["r1"].send(world.t, s1.pose, *cmd1, driver.waypoints, 0, driver.giving_way)
        near = [(n, n.outranks("r2", IDLE_PRIORITY)) for n in tables["r2"].near(s2.pose.x, s2.pose.y, world.t)]
        cmd2 = aside.step(world.t, s2.pose, (s2.velocity.v, s2.velocity.w), s2.scan, near, standing=True,
                          busy=False) if aside_on else None  # fmt: skip
        cmd2 = cmd2 or (0.0, 0.0)
        world.command("r2", *cmd2)
        senders["r2"].send(world.t, s2.pose, *cmd2, list, IDLE_PRIORITY, aside.active)
        for out in outs.values():
            inflight += [(k + 2, m) for m in out.sent]
            out.sent.clear()
        world.step()
        if arrived is not None:
            break
    hits = sum(world.by_id[r].collisions["robot"] for r in ("r1", "r2"))
    return arrived, hits, aside.times, world.t


def test_a_robot_standing_on_anothers_goal_steps_aside_and_the_other_arrives(tmp_path):
    arrived, hits, times, t = _stand_aside_run(tmp_path, aside_on=True)
    assert arrived is not None, f"r1 did not arrive in {t:.1f} s"
    assert times >= 1, "r2 never stepped aside"
    assert hits == 0
    # Standing still, r2 keeps r1 off its goal for as long.
    stuck, _, _, _ = _stand_aside_run(tmp_path, aside_on=False, steps=int(arrived / 0.05) + 40)
    assert stuck is None, f"r1 arrived at {stuck} although r2 stood on its goal"


def _pass_the_dock(tmp_path, keep_out_on: bool) -> tuple[float, float | None]:
    """Drive past the station's dock (not held) to a goal beyond it; the closest the robot came to the dock."""
    world, grid = _world(tmp_path)
    dock = (grid.stations[0].docks[0].x, grid.stations[0].docks[0].y)
    start, goal = (dock[0] - 2.0, dock[1]), (dock[0] + 1.9, dock[1] - 1.0)
    assert approaches(grid.stations, dock) == (), "a drive to the dock may go in"
    keep_out = approaches(grid.stations, goal) if keep_out_on else ()
    assert not keep_out_on or keep_out == ((*dock, DOCK_APPROACH_M),)
    world.add_robot(RobotSpec("r1"), pose=(*start, 0.0))
    driver = Driver(_planner(grid), MotionLimits())
    closest, arrived = math.inf, None
    for _ in range(600):
        s = states.robot_state(world, 0)
        closest = min(closest, math.dist((s.pose.x, s.pose.y), dock))
        driver.go(goal, keep_out=keep_out)
        step = driver.step(s.pose, (s.velocity.v, s.velocity.w), s.scan, world.t, world.dt)
        if step.arrived:
            arrived = world.t
            break
        world.command("r1", step.v, step.w)
        world.step()
    return closest, arrived


def test_a_robot_passing_a_dock_it_does_not_hold_keeps_out_of_its_approach(tmp_path):
    closest, arrived = _pass_the_dock(tmp_path, keep_out_on=True)
    assert arrived is not None
    assert closest >= DOCK_APPROACH_M, f"came within {closest:.2f} m of the dock"
    straight, _ = _pass_the_dock(tmp_path, keep_out_on=False)
    assert straight < DOCK_APPROACH_M, f"the way past the dock without keep-out stays {straight:.2f} m off it"
