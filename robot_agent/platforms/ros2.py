"""A ROS 2 robot over rmw_zenoh as the robot's platform (``btfleet robot --platform ros2``), with no bridge.

The five platform features (seed 3.2) map to the robot's ROS 2 topics, names relative to
``--ros-namespace`` unless absolute (``--ros-topic FEATURE=NAME`` renames one):

- velocity control: published on ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with
  ``--ros-twist-stamped`` as Nav2 on Jazzy expects);
- pose: from ``odom`` (nav_msgs/Odometry), or in the map frame from ``amcl_pose``
  (geometry_msgs/PoseWithCovarianceStamped) when that topic is given: the latest AMCL pose fixes
  map -> odom, and odometry moves the robot between two AMCL updates (REP 105);
- velocity: the twist of ``odom`` (linear x, angular z);
- battery: ``battery_state`` (sensor_msgs/BatteryState): ``percentage`` is 0..1 in ROS and % in btfleet;
  CHARGING means docked. ``--ros-topic battery_state=`` (empty) runs without one, at 100 %;
- map: the latched nav_msgs/OccupancyGrid on ``/map``, the same layout as btfleet's grid.
The range scan comes from ``scan`` (sensor_msgs/LaserScan; inf and NaN read as ``range_max``).

Samples are only queued on Zenoh's thread; ``state`` reads them on the main loop and builds the same
``RobotState`` the world platform gives, stamped with the world's clock less the sample's age. A sample
of another type or type hash, malformed CDR, or a non-finite pose, twist or battery is counted (in the
inbox's refusals, so RobotInfo shows it), logged once per kind and dropped. Everything else (auctions,
stations, transfer, help, the CID) stays on btfleet's keys. With ``--ros-spawn`` the robot first asks
btfleet's world for a simulated body (``btfleet run --platform ros2``); a real robot never does.
"""

from __future__ import annotations

import collections
import logging
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from protocol.messages import Clock, Collisions, OccupancyGrid, Pose, RangeScan, RobotRegistration, RobotState, Twist
from protocol.messages.world import MapInfo
from protocol.ros2 import messages as m
from protocol.ros2 import names
from protocol.ros2.graph import RosGraph, RosInputError, read
from protocol.ros2.names import RosSample
from protocol.transport import Node
from robot_agent.platforms.base import PlatformError, StatePlatform, check_velocity
from robot_agent.platforms.world import ZenohWorldPlatform

log = logging.getLogger("btfleet.robot.ros2")

FEATURES = ("cmd_vel", "odom", "scan", "battery_state", "map", "amcl_pose")
DEFAULT_TOPICS = {"cmd_vel": "cmd_vel", "odom": "odom", "scan": "scan", "battery_state": "battery_state",
                  "map": "/map", "amcl_pose": ""}  # fmt: skip
#: Features a robot cannot run without (``battery_state`` may be switched off, ``scan`` may stay silent).
_REQUIRED = ("cmd_vel", "odom", "map")
_TYPES = {"odom": (m.ODOMETRY,), "scan": (m.LASER_SCAN,), "battery_state": (m.BATTERY_STATE,),
          "map": (m.OCCUPANCY_GRID,), "amcl_pose": (m.POSE_COV_STAMPED,)}  # fmt: skip
MAX_RAYS = 4096


@dataclass(frozen=True)
class Ros2Settings:
    """``--ros-namespace``, ``--ros-domain``, ``--ros-topic``, ``--ros-twist-stamped`` and ``--ros-spawn``."""

    namespace: str = "/"
    domain: int = 0
    topics: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_TOPICS))
    twist_stamped: bool = False
    spawn: bool = False

    @classmethod
    def parse(cls, namespace: str, domain: int, topics: list[str] | None, twist_stamped: bool, spawn: bool):
        """Checked settings; ``ValueError`` with a one-line message naming the option otherwise."""
        try:
            ns = names.namespace(namespace)
        except names.RosNameError as exc:
            raise ValueError(f"--ros-namespace: {exc}") from None
        if not 0 <= domain <= names.DOMAIN_MAX:
            raise ValueError(f"--ros-domain {domain} is not in 0..{names.DOMAIN_MAX}")
        chosen = dict(DEFAULT_TOPICS)
        for item in topics or []:
            feature, sep, name = item.partition("=")
            if not sep or feature not in FEATURES:
                raise ValueError(f"--ros-topic {item!r}: use FEATURE=NAME, FEATURE one of {', '.join(FEATURES)}")
            if not name and feature in _REQUIRED:
                raise ValueError(f"--ros-topic {item!r}: {feature} cannot be switched off")
            if name:
                try:
                    names.resolve(ns, name)
                except names.RosNameError as exc:
                    raise ValueError(f"--ros-topic {item!r}: {exc}") from None
            chosen[feature] = name
        return cls(ns, domain, chosen, twist_stamped, spawn)


def node_name(robot: str) -> str:
    """The ROS 2 node name of a robot: ``btfleet_<id>``, characters ROS names do not allow as ``_``."""
    return "btfleet_" + re.sub(r"[^A-Za-z0-9_]", "_", robot)


def _compose(a: tuple, b: tuple) -> tuple[float, float, float]:
    """Pose ``b`` (x, y, yaw) given in frame ``a``, in ``a``'s parent frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def _inverse(a: tuple) -> tuple[float, float, float]:
    c, s = math.cos(a[2]), math.sin(a[2])
    return -c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2]


class Ros2Platform(StatePlatform):
    """A ROS 2 robot: ``connect`` waits for its first odometry; ``state`` mirrors the latest topics."""

    def __init__(self, node: Node, registration: RobotRegistration, timeout: float, settings: Ros2Settings,
                 clock: Callable[[], Clock | None]) -> None:  # fmt: skip
        self.node, self.registration, self.settings, self._clock = node, registration, settings, clock
        self._timeout = timeout
        self.spawn: Pose | None = None
        self.epoch = 0
        self._world = ZenohWorldPlatform(node, registration, timeout) if settings.spawn else None
        self.graph = RosGraph(node.session, settings.domain)
        self.ros = self.graph.node(settings.namespace, node_name(registration.robot))
        topics = settings.topics
        ctype = m.TWIST_STAMPED if settings.twist_stamped else m.TWIST
        self._cmd = self.ros.publisher(topics["cmd_vel"], ctype)
        self.topics = {"cmd_vel": names.resolve(settings.namespace, topics["cmd_vel"])}
        self._queue: collections.deque[RosSample] = collections.deque(maxlen=4096)
        for feature, (typename,) in _TYPES.items():
            if topics[feature]:
                qos = {"map": names.QOS_MAP, "scan": names.QOS_SENSOR}.get(feature, names.QOS_DEFAULT)
                self.topics[feature] = self.ros.subscription(topics[feature], typename, self._queue.append,
                                                             tag=feature, qos=qos)  # fmt: skip
        self._map: OccupancyGrid | None = None
        self._odom: tuple[float, float, float] | None = None
        self._odom_at = 0.0
        self._twist = Twist()
        self._map_odom = (0.0, 0.0, 0.0)  # map -> odom: the identity until AMCL says otherwise
        self._battery = None if topics["battery_state"] else (100.0, False)
        self._scan = RangeScan()
        self._odometer = 0.0
        self._state: RobotState | None = None

    # Start-up ----------------------------------------------------------------------------------------------------
    def _wait_for(self, ready: Callable[[], bool], what: str) -> None:
        """Read samples until ``ready`` (wall time bounds only this start-up wait, never a decision)."""
        deadline = time.monotonic() + self._timeout
        while not ready():
            if time.monotonic() > deadline:
                raise PlatformError(f"no {what} within {self._timeout:g} s")
            time.sleep(0.02)
            self._drain()

    def static_map(self) -> OccupancyGrid:
        if self._map is None:
            self._wait_for(lambda: self._map is not None, f"map on {self.topics['map']} (nav_msgs/msg/OccupancyGrid)")
        return self._map

    def connect(self) -> Pose:
        """Ask btfleet's world for the simulated body (``--ros-spawn``), then wait for odometry and battery."""
        if self._world is not None:
            self._world.register()
            self.epoch = self._world.epoch
        self._wait_for(lambda: self._odom is not None, f"odometry on {self.topics['odom']} (nav_msgs/msg/Odometry)")
        if self._battery is None:
            where = self.topics["battery_state"]
            self._wait_for(
                lambda: self._battery is not None, f"battery state on {where} (sensor_msgs/msg/BatteryState)"
            )
        self.spawn = self.pose()
        return self.spawn

    def register_again(self, resume) -> Pose:
        """A restarted btfleet world (only with ``--ros-spawn``): ask it for the body again."""
        if self._world is None:
            return self.spawn
        self.spawn = self._world.register_again(resume)
        self.epoch = self._world.epoch
        return self.spawn

    def on_state(self, state: RobotState) -> None:
        """The world's own RobotState is not used: this robot reads ROS 2 topics."""

    # Reading -----------------------------------------------------------------------------------------------------
    def _refuse(self, feature: str, kind: str, text: str) -> None:
        where = f"ros2 {feature}: {kind}"
        rejected = self.node.inbox.rejected
        rejected[where] += 1
        if rejected[where] == 1:
            log.warning("dropped a %s sample on %s (%s; later ones are counted, not logged): %s", feature,
                        self.topics.get(feature, "?"), kind, text)  # fmt: skip

    def _drain(self) -> bool:
        changed = False
        while self._queue:
            sample = self._queue.popleft()
            try:
                msg = read(sample, _TYPES[sample.tag])
                changed |= getattr(self, f"_on_{sample.tag}")(msg, sample.received)
            except RosInputError as exc:
                self._refuse(sample.tag, exc.kind, str(exc))
            except (ValueError, TypeError, AttributeError, OverflowError) as exc:  # values btfleet cannot use
                self._refuse(sample.tag, "bad value", f"{type(exc).__name__}: {exc}")
        return changed

    def _on_odom(self, msg, received: float) -> bool:
        pose = m.pose_of(msg.pose.pose)
        v, w = m.velocity_of(msg.twist.twist)
        if not all(math.isfinite(x) for x in (*pose, v, w)):
            raise ValueError(f"non-finite pose or twist {pose} {(v, w)}")
        if self._odom is not None:
            self._odometer += math.dist(pose[:2], self._odom[:2])
        self._odom, self._odom_at, self._twist = pose, received, Twist(v=v, w=w)
        return True

    def _on_amcl_pose(self, msg, received: float) -> bool:
        pose = m.pose_of(msg.pose.pose)
        if not all(math.isfinite(x) for x in pose):
            raise ValueError(f"non-finite pose {pose}")
        if self._odom is not None:
            self._map_odom = _compose(pose, _inverse(self._odom))
        return True

    def _on_battery_state(self, msg, received: float) -> bool:
        fraction = float(msg.percentage)
        if not (math.isfinite(fraction) and 0.0 <= fraction <= 1.0):
            raise ValueError(f"percentage {fraction} is not in 0..1")
        self._battery = (100.0 * fraction, int(msg.power_supply_status) == m.CHARGING)
        return True

    def _on_scan(self, msg, received: float) -> bool:
        n = len(msg.ranges)
        rmax = float(msg.range_max)
        if n > MAX_RAYS or not (math.isfinite(rmax) and 0 < rmax <= 1000):
            raise ValueError(f"{n} rays, range_max {rmax} (at most {MAX_RAYS} rays, range_max in (0, 1000])")
        ranges = [min(max(r, 0.0), rmax) if math.isfinite(r) else rmax for r in msg.ranges.tolist()]
        angle_min, inc = float(msg.angle_min), float(msg.angle_increment)
        if not (math.isfinite(angle_min) and math.isfinite(inc)):
            raise ValueError("non-finite scan angles")
        self._scan = RangeScan(angle_min=angle_min, angle_increment=inc, range_max=rmax, ranges=ranges)
        return True

    def _on_map(self, msg, received: float) -> bool:
        i = msg.info
        x, y, yaw = m.pose_of(i.origin)
        res, width, height = float(i.resolution), int(i.width), int(i.height)
        if not (0 < res <= 100 and 1 <= width <= 20000 and 1 <= height <= 20000) or len(msg.data) != width * height:
            raise ValueError(f"map of {width}x{height} cells at {res} m with {len(msg.data)} values")
        info = MapInfo(
            name=self.topics["map"], resolution=res, width=width, height=height, origin=Pose(x=x, y=y, theta=yaw)
        )
        self._map = OccupancyGrid(info=info, data=msg.data.astype("int8").tobytes())
        return False

    @property
    def state(self) -> RobotState | None:
        """The latest topics as a RobotState (None before the first odometry)."""
        if self._drain() or (self._state is None and self._odom is not None):
            self._state = self._build()
        return self._state

    def _build(self) -> RobotState | None:
        if self._odom is None or self._battery is None:
            return None
        clock = self._clock()
        t, step = (clock.t, clock.step) if clock is not None else (0.0, 0)
        speed = clock.speed if clock is not None else 1.0
        stamp = max(0.0, t - (time.monotonic() - self._odom_at) * speed)
        x, y, yaw = _compose(self._map_odom, self._odom)
        pct, charging = self._battery
        return RobotState(robot=self.registration.robot, pose=Pose(x=x, y=y, theta=math.remainder(yaw, math.tau)),
                          velocity=self._twist, battery_pct=pct, docked=charging, odometer_m=self._odometer,
                          collisions=Collisions(), scan=self._scan, immobile=pct <= 0.0 and not charging,
                          stamp=stamp, step=step)  # fmt: skip

    def _no_state(self) -> str:
        return f"no odometry from {self.topics['odom']} yet"

    # Velocity control (the readings are StatePlatform's, off ``state``) --------------------------------------------
    def send_velocity(self, v: float, w: float) -> None:
        check_velocity(v, w)
        if self.settings.twist_stamped:
            self._cmd.put(m.twist_stamped(time.time_ns(), "base_link", v, w))
        else:
            self._cmd.put(m.twist(v, w))

    def odometer_m(self) -> float:
        return self._odometer
