"""A restarted world: a higher ``Clock.epoch``, robots registered again where they were, time resumed."""

from __future__ import annotations

import math

import pytest

from protocol.messages import Collisions, Pose, RobotResume
from world_server.clock import FreeClock
from world_server.maps import load_map
from world_server.world import World

pytestmark = pytest.mark.e2e


def test_a_restarted_world_respawns_a_resumed_robot_and_takes_over_the_fleets_time(start_world, robots):
    # expect 2: the second robot never comes back, and the resumed world must not wait for it.
    first = start_world("--expect", "2")
    r1 = robots("r1")
    reply = r1.register(spawn=Pose(x=2.0, y=2.0, theta=0.0))
    assert reply.accepted and reply.epoch > 0
    r2 = robots("r2")  # it leaves when it closes (its token goes), after the quorum counted it
    assert r2.register(spawn=Pose(x=4.0, y=2.0, theta=0.0)).accepted
    r2.close()
    for _ in range(5):
        r1.step(0.3)
    last = r1.await_step()
    assert r1.clock.epoch == reply.epoch
    first.kill()
    first.wait(10)

    start_world("--expect", "2")
    r1.wait(lambda: r1.clock.epoch > reply.epoch, 20, "a clock with a higher epoch")
    resume = RobotResume(epoch=reply.epoch, step=last.step, t=last.stamp, pose=last.pose, battery_pct=42.0,
                         odometer_m=3.5, collisions=Collisions(wall=2))  # fmt: skip
    again = r1.register(spawn=Pose(x=2.0, y=2.0, theta=0.0), resume=resume)
    assert again.accepted and again.epoch > reply.epoch
    assert math.dist((again.spawn.x, again.spawn.y), (last.pose.x, last.pose.y)) < 1e-6
    state = r1.await_step()
    assert state.step == last.step + 1 and r1.clock.step == last.step + 1
    assert state.stamp == pytest.approx(r1.clock.dt * (last.step + 1))
    assert state.battery_pct == pytest.approx(42.0, abs=0.01)
    assert state.odometer_m == pytest.approx(3.5) and state.collisions.wall == 2
    r1.finish_step()
    after = r1.step(0.3)  # the clock goes on without r2, which never registered again
    assert after.step == last.step + 2


def test_a_robot_that_had_no_state_yet_still_hands_over_the_time(start_world, robots):
    # killed right after its registration: it knows the clock but never got a state, and is still at its spawn
    start_world(lockstep=False)
    r1 = robots("r1")
    resume = RobotResume(epoch=1, step=400, t=80.0)
    reply = r1.register(spawn=Pose(x=2.0, y=2.0, theta=0.5), initial_battery_pct=70.0, resume=resume)
    assert reply.accepted and (reply.spawn.x, reply.spawn.y) == (2.0, 2.0)
    state = r1.wait(lambda: r1.latest, 10, "a state")
    assert state.step > 400 and state.battery_pct == pytest.approx(70.0, abs=0.1)


def test_a_world_that_simulates_fresh_robots_ignores_a_resumed_time(start_world, robots):
    start_world()
    r1 = robots("r1")
    assert r1.register(spawn=Pose(x=2.0, y=2.0, theta=0.0)).accepted
    r1.step(None)
    r2 = robots("r2")
    resume = RobotResume(epoch=1, step=5000, t=1000.0, pose=Pose(x=4.0, y=2.0, theta=0.0), battery_pct=50.0)
    assert r2.register(resume=resume).accepted
    # r2 takes part from its registration, at step 0 or 1 depending on when r1's StepDone got in: it steps
    # first, so the world never waits on a silent robot (which it would evict only after 10 s).
    assert r2.step(None).step < 10  # the world keeps its own time
    assert r1.step(None).step < 10


def test_a_resumed_body_moves_off_what_it_would_overlap():
    world = World(load_map("paper"), seed=1)
    x, y = world.free_near((20.0, 25.0, 0.0), 0.25)[:2]
    world.add_robot(_spec("a"), (x, y, 0.0))
    nearby = world.free_near((x, y, 1.0), 0.25)
    assert nearby is not None and nearby[2] == 1.0
    assert 0.5 <= math.dist(nearby[:2], (x, y)) <= 1.0 + 1e-9
    assert world.free_near((-50.0, -50.0, 0.0), 0.25) is None


def test_free_clock_rebase_makes_the_jumped_step_due_now():
    clock = FreeClock(dt=0.1, speed=1.0, now=0.0)
    assert clock.wait(1000, 1.0) > 50  # without the rebase a jump to step 1000 would wait 99 s
    clock.rebase(1000, 1.0)
    assert clock.wait(1000, 1.0) == 0.0 and clock.wait(1001, 1.0) == pytest.approx(0.1)


def _spec(robot_id: str):
    from world_server.bodies import RobotSpec

    return RobotSpec(robot_id, 0.25, 20.0, 0.5, 1.5, 0.5)


def test_a_restarted_world_starts_its_obstacles_at_their_seeded_places_clear_of_resumed_robots():
    """What a restart does not restore, on purpose (docs/reliability.md, "World restart"): the dynamic
    obstacles start again where the seed puts them, not where the last snapshot showed them. The world keeps
    no state on disk, a snapshot has their positions but not their goals, pauses or RNG, and the robots see
    obstacles only through their scans; a resumed robot is placed clear of the new crowd."""
    before = World(load_map("paper"), seed=5, obstacles=6)
    seeded = before.obstacle_xy.copy()
    for _ in range(300):  # 15 s (dt 0.05): the crowd wanders off
        before.step()
    moved = before.obstacle_xy.copy()
    assert max(math.dist(a, b) for a, b in zip(seeded, moved, strict=True)) > 2.0

    again = World(load_map("paper"), seed=5, obstacles=6)  # the restarted world: same command line
    assert again.obstacle_xy.tolist() == seeded.tolist(), "seeded places, not the last snapshot's"
    # a robot that stood where an obstacle now starts is respawned clear of it
    ox, oy = (float(v) for v in seeded[0])
    x, y, _ = again.free_near((ox, oy, 0.0), 0.25)
    radius = float(again.crowd.radius[0])
    assert math.dist((x, y), (ox, oy)) >= 0.25 + radius
    again.add_robot(_spec("r1"), (x, y, 0.0))
    again.step()
