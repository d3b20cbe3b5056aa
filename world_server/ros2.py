"""The world as ROS 2 robots over rmw_zenoh (``btfleet world --ros2``): no bridge process, the world's own session.

Every registered robot is a ROS 2 robot under ``/<robot id>/``: the node ``/<id>/btfleet_world`` publishes
``odom`` (nav_msgs/Odometry, frame ``odom`` to ``base_link``), ``scan`` (sensor_msgs/LaserScan in
``base_link``), ``battery_state`` (sensor_msgs/BatteryState, ``percentage`` 0..1, CHARGING while docked)
and ``tf`` (odom to base_link), each time the world publishes its ``RobotState``, and subscribes to
``cmd_vel`` (geometry_msgs/Twist, TwistStamped taken too). The node ``/btfleet_world`` publishes the map
once on ``/map``, latched (transient local), and the simulated time on ``/clock``. The world's odom frame
is the map frame (a simulation has no drift), so ``map`` to ``odom`` is the identity.

ROS time is ``epoch_ns`` (the wall clock when the world started) plus the simulated time: free-running at
speed 1 it is the wall clock. Received commands go into the world's inbox (``Inbox.put``), in arrival
order with the btfleet ones, and are read on the main loop (``command``).
"""

from __future__ import annotations

import logging

import zenoh

from protocol.messages import OccupancyGrid, RobotState
from protocol.ros2 import messages as m
from protocol.ros2 import names
from protocol.ros2.graph import RosGraph, RosPublisher, read
from protocol.ros2.names import RosSample

log = logging.getLogger("btfleet.world.ros2")
NODE = "btfleet_world"
COMMAND_TYPES = (m.TWIST, m.TWIST_STAMPED)


class WorldRos2:
    """The ROS 2 side of one world process."""

    def __init__(self, session: zenoh.Session, domain: int, put, grid: OccupancyGrid, epoch_ns: int,
                 period_s: float) -> None:  # fmt: skip
        self.graph = RosGraph(session, domain)
        self.put, self.epoch_ns, self.period_s = put, epoch_ns, period_s
        root = self.graph.node("/", NODE)
        self._map = root.publisher("/map", m.OCCUPANCY_GRID, names.QOS_MAP)
        self._clock = root.publisher("/clock", m.CLOCK, names.QOS_CLOCK)
        info = grid.info
        origin = (info.origin.x, info.origin.y, info.origin.theta)
        self._map.put(m.occupancy_grid(epoch_ns, "map", info.resolution, info.width, info.height, origin, grid.data))
        self.robots: dict[str, dict[str, RosPublisher]] = {}

    def add_robot(self, robot: str) -> None:
        """The topics of a newly registered robot (a robot id that is no ROS 2 name gets none)."""
        if robot in self.robots:
            return
        try:
            node = self.graph.node(f"/{robot}", NODE)
        except names.RosNameError:
            log.warning("robot %s gets no ROS 2 topics: its id is not a ROS 2 name", robot)
            return
        self.robots[robot] = {
            "odom": node.publisher("odom", m.ODOMETRY),
            "scan": node.publisher("scan", m.LASER_SCAN, names.QOS_SENSOR),
            "battery_state": node.publisher("battery_state", m.BATTERY_STATE),
            "tf": node.publisher("tf", m.TF_MESSAGE, names.QOS_TF),
        }
        node.subscription("cmd_vel", m.TWIST, self.put, tag=robot)
        log.info("robot %s on ROS 2 under /%s (domain %d)", robot, robot, self.graph.domain)

    def ros_time_ns(self, t: float) -> int:
        return self.epoch_ns + round(t * 1e9)

    def publish_state(self, state: RobotState) -> None:
        """One robot's odom, scan, battery_state and tf at the state's time."""
        pubs = self.robots.get(state.robot)
        if pubs is None:
            return
        ns = self.ros_time_ns(state.stamp)
        p, vel, scan = state.pose, state.velocity, state.scan
        pubs["odom"].put(m.odometry(ns, "odom", "base_link", p.x, p.y, p.theta, vel.v, vel.w))
        pubs["tf"].put(m.tf_message([m.transform(ns, "odom", "base_link", p.x, p.y, p.theta)]))
        pubs["scan"].put(m.laser_scan(ns, "base_link", scan.angle_min, scan.angle_increment, scan.range_max,
                                      scan.ranges, self.period_s))  # fmt: skip
        status = m.CHARGING if state.docked else m.DISCHARGING
        pubs["battery_state"].put(m.battery_state(ns, "base_link", state.battery_pct / 100.0, status))

    def publish_clock(self, t: float) -> None:
        self._clock.put(m.clock(self.ros_time_ns(t)))

    @staticmethod
    def command(sample: RosSample) -> tuple[str, float, float]:
        """(robot, v, w) of a received cmd_vel; ``RosInputError`` for the wrong type, hash or malformed CDR
        (a non-finite or too fast velocity is for the world's own checks)."""
        v, w = m.velocity_of(read(sample, COMMAND_TYPES))
        return sample.tag, v, w

    def close(self) -> None:
        self.graph.close()
