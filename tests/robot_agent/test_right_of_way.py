"""Right of way at a doorway, and neighbours' intents, with the real pymunk world and the real ``Driver``.

Two robots meet head-on in a 1.2 m doorway of a wall (one robot fits through at a time). Each has its own
``Driver`` (planner on the world's map, tracker, sampler) and hears the other's ``RobotIntent`` two steps
after it was sent, as lockstep delivers it. With intents, the robot without the right of way (r2: same
priority, higher id) waits beside the doorway while r1 goes through, then goes itself: both arrive and they
never touch. Without intents the same two robots are still at the doorway, or have touched, when r1 would
long have been through.
"""

from __future__ import annotations

import math

from protocol.messages import RobotIntent
from robot_agent.driver import Driver
from robot_agent.motion import MotionLimits
from robot_agent.neighbours import IntentSender, Neighbours, ahead_of, id_rank
from robot_agent.planning import Planner
from tests.robot_agent.doorway import Outbox, doorway_map
from world_server import states
from world_server.bodies import RobotSpec
from world_server.grid import to_occupancy_grid
from world_server.maps import load_map
from world_server.world import World

DOORWAY = doorway_map("doorway")


def _drive(tmp_path, with_intents: bool, steps: int = 1400):
    path = tmp_path / "doorway.toml"
    path.write_text(DOORWAY)
    wmap = load_map(path)
    world = World(wmap, seed=1)
    goals = {"r1": (10.0, 3.0), "r2": (2.0, 3.0)}
    world.add_robot(RobotSpec("r1"), pose=(2.0, 3.0, 0.0))
    world.add_robot(RobotSpec("r2"), pose=(10.0, 3.0, math.pi))
    grid = to_occupancy_grid(wmap)
    robots = {}
    for i, rid in enumerate(("r1", "r2")):
        planner = Planner.from_occupancy_grid(grid, robot_radius=0.25, margin=0.2)
        driver = Driver(planner, MotionLimits())
        table, out = Neighbours(rid), Outbox()
        if with_intents:
            driver.crowd = lambda pose, t, table=table, me=rid: [
                (n, n.outranks(me, 0)) for n in table.near(pose.x, pose.y, t)
            ]
        robots[rid] = (i, driver, table, out, IntentSender(out, rid, 0.25))
    arrived: dict[str, float] = {}
    gave_way = {"r1": 0, "r2": 0}
    inflight: list[tuple[int, RobotIntent]] = []
    for k in range(steps):
        for _, msg in [m for m in inflight if m[0] <= k]:
            for _i, _d, table, _o, _s in robots.values():
                table.on_intent(msg)
        inflight = [m for m in inflight if m[0] > k]
        for rid, (i, driver, _, out, sender) in robots.items():
            st = states.robot_state(world, i)
            if rid in arrived:
                world.command(rid, 0.0, 0.0)
                continue
            driver.go(goals[rid])
            step = driver.step(st.pose, (st.velocity.v, st.velocity.w), st.scan, world.t, world.dt)
            if step.arrived:
                arrived[rid] = world.t
            if driver.follower is not None and driver.follower.giving_way:
                gave_way[rid] += 1
            world.command(rid, step.v, step.w)
            sender.send(world.t, st.pose, step.v, step.w, driver.waypoints, 0, driver.giving_way)
            inflight += [(k + 2, m) for m in out.sent]
            out.sent.clear()
        world.step()
        if len(arrived) == 2:
            break
    hits = sum(world.by_id[r].collisions["robot"] for r in ("r1", "r2"))
    return arrived, gave_way, hits, world.t


def test_the_robot_without_right_of_way_waits_and_both_get_through(tmp_path):
    arrived, gave_way, hits, _ = _drive(tmp_path, with_intents=True)
    assert set(arrived) == {"r1", "r2"}, f"only {sorted(arrived)} arrived"
    assert hits == 0
    assert gave_way["r2"] > 0 and gave_way["r1"] == 0, gave_way
    assert arrived["r1"] < arrived["r2"], "r1 (the lower id) goes through first"


def test_without_intents_the_doorway_is_not_shared_as_well(tmp_path):
    with_arrived, _, _, with_t = _drive(tmp_path, with_intents=True)
    arrived, _, hits, t = _drive(tmp_path, with_intents=False, steps=int(with_t / 0.05) + 1)
    assert len(arrived) < 2 or hits > 0, (arrived, hits, t, with_arrived)


def test_intent_path_ahead_and_id_order():
    from protocol.messages import Pose

    ahead = ahead_of(Pose(x=0.5, y=0.1, theta=0.0), [(0.0, 0.0), (2.0, 0.0), (2.0, 5.0)], 3.0)
    assert ahead[0] == (2.0, 0.0) and math.isclose(ahead[-1][1], 1.5) and ahead[-1][0] == 2.0
    assert id_rank("r2") < id_rank("r10") < id_rank("r11")


def test_the_shield_stops_the_robot_short_of_what_lies_ahead():
    import numpy as np

    from protocol.messages import Pose
    from robot_agent import crowd
    from robot_agent.neighbours import Neighbour

    wall = np.asarray([[0.6, y] for y in np.linspace(-0.5, 0.5, 11)])
    none = np.zeros((0, 5))
    v, _ = crowd.shield((0.5, 0.0), 0.5, wall, none, [], 0.25, 0.5, 0.3)
    assert v == 0.0, "0.35 m from the wall at 0.5 m/s: only stopping now keeps it off"
    v, w = crowd.shield((0.5, 0.2), 0.1, wall - [0.05, 0.0], none, [], 0.25, 0.5, 0.3)
    assert 0.0 < v < 0.5 and w == 0.2, "0.3 m ahead at 0.1 m/s: slower, still turning as asked"
    assert crowd.shield((0.5, 0.2), 0.1, wall * 4, none, [], 0.25, 0.5, 0.3) == (0.5, 0.2), "far: not cut"
    v, _ = crowd.shield((-0.3, 0.0), 0.0, wall, none, [], 0.25, 0.5, 0.3)
    assert v == -0.3, "reversing away from it is not cut"
    # A neighbour 0.85 m ahead driving at the robot: its own braking distance is taken off the free distance.
    n = Neighbour("r2", 0.0, 0.85, 0.0, math.pi, 0.5, 0.0, 0.25, [], 0, False)
    known, mine = crowd.known_movers(Pose(x=0.0, y=0.0, theta=0.0), 0.0, np.asarray([[0.6, 0.0], [3.0, 3.0]]),
                                     [(n, True)], 0.25)  # fmt: skip
    assert mine.tolist() == [True, False], "the hit on its outline is the neighbour, not a wall"
    head_on, _ = crowd.shield((0.5, 0.0), 0.3, np.zeros((0, 2)), none, known, 0.25, 0.5, 0.3)
    standing = Neighbour("r2", 0.0, 0.85, 0.0, math.pi, 0.0, 0.0, 0.25, [], 0, False)
    still, _ = crowd.known_movers(Pose(x=0.0, y=0.0, theta=0.0), 0.0, np.zeros((0, 2)), [(standing, True)], 0.25)
    alone, _ = crowd.shield((0.5, 0.0), 0.3, np.zeros((0, 2)), none, still, 0.25, 0.5, 0.3)
    assert 0.0 <= head_on < alone < 0.5
    # A person walking at the robot from the side, about to reach it: a protective stop.
    person = np.asarray([[0.2, 0.75, 0.0, -0.5, 0.55]])
    v, w = crowd.shield((0.4, 0.5), 0.4, np.zeros((0, 2)), person, [], 0.25, 0.5, 0.3)
    assert (v, w) == (0.0, 0.5)
