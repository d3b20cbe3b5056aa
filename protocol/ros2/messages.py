"""The ROS 2 messages btfleet speaks: real definitions, CDR and RIHS01 type hashes from ``rosbags`` (Jazzy store).

Only the ROS 2 side of btfleet imports this module (``rosbags`` adds about 0.3 s and 9 MB to a process),
so a robot without ``--platform ros2`` never loads it. Builders take plain numbers in SI units (REP 103:
metres, radians, counter-clockwise yaw) and return rosbags message objects; ``encode`` and ``decode``
turn them into CDR bytes and back. ``decode`` raises ``RosDecodeError`` on anything malformed.
"""

from __future__ import annotations

import math

import numpy as np
from rosbags.typesys import Stores, get_typestore

STORE = get_typestore(Stores.ROS2_JAZZY)
_T = STORE.types

TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
BATTERY_STATE = "sensor_msgs/msg/BatteryState"
POSE_COV_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
CLOCK = "rosgraph_msgs/msg/Clock"
TYPES = (TWIST, TWIST_STAMPED, ODOMETRY, OCCUPANCY_GRID, LASER_SCAN, BATTERY_STATE, POSE_COV_STAMPED, TF_MESSAGE,
         CLOCK)  # fmt: skip
#: RIHS01 hash of every type, as rosbags computes it from the type's definition.
TYPE_HASH = {name: STORE.hash_rihs01(name) for name in TYPES}

#: sensor_msgs/BatteryState.power_supply_status values.
CHARGING, DISCHARGING, NOT_CHARGING, FULL = 1, 2, 3, 4
_COV = np.zeros(36, dtype=np.float64)
_NO_FLOATS = np.zeros(0, dtype=np.float32)


class RosDecodeError(ValueError):
    """A payload that is not a CDR message of the expected type."""


def encode(msg) -> bytes:
    return bytes(STORE.serialize_cdr(msg, msg.__msgtype__))


def decode(payload: bytes, typename: str):
    try:
        return STORE.deserialize_cdr(payload, typename)
    except Exception as exc:  # rosbags raises SerdeError, struct, index and unicode errors alike
        raise RosDecodeError(f"malformed CDR for {typename}: {exc}") from None


# Builders --------------------------------------------------------------------------------------------------------
def stamp(ns: int):
    return _T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(t) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def header(ns: int, frame: str):
    return _T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame)


def _quaternion(yaw: float):
    return _T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def yaw_of(q) -> float:
    """The heading of a quaternion about +z (REP 103), roll and pitch ignored."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _pose(x: float, y: float, yaw: float):
    return _T["geometry_msgs/msg/Pose"](position=_T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                        orientation=_quaternion(yaw))  # fmt: skip


def _vector(x: float = 0.0, y: float = 0.0, z: float = 0.0):
    return _T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def twist(v: float, w: float):
    return _T[TWIST](linear=_vector(v), angular=_vector(z=w))


def twist_stamped(ns: int, frame: str, v: float, w: float):
    return _T[TWIST_STAMPED](header=header(ns, frame), twist=twist(v, w))


def odometry(ns: int, frame: str, child: str, x: float, y: float, yaw: float, v: float, w: float):
    T = _T
    return T[ODOMETRY](
        header=header(ns, frame),
        child_frame_id=child,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, yaw), covariance=_COV),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist(v, w), covariance=_COV),
    )


def pose_with_covariance_stamped(ns: int, frame: str, x: float, y: float, yaw: float):
    T = _T
    pose = T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, yaw), covariance=_COV)
    return T[POSE_COV_STAMPED](header=header(ns, frame), pose=pose)


def laser_scan(ns: int, frame: str, angle_min: float, increment: float, range_max: float, ranges, period: float):
    r = np.asarray(ranges, dtype=np.float32)
    return _T[LASER_SCAN](
        header=header(ns, frame), angle_min=angle_min, angle_max=angle_min + increment * max(len(r) - 1, 0),
        angle_increment=increment, time_increment=0.0, scan_time=period, range_min=0.0, range_max=range_max,
        ranges=r, intensities=_NO_FLOATS,
    )  # fmt: skip


def battery_state(ns: int, frame: str, fraction: float, status: int, capacity_ah: float = math.nan):
    """``fraction`` is BatteryState.percentage, 0..1 (btfleet's percent / 100)."""
    nan = math.nan
    return _T[BATTERY_STATE](
        header=header(ns, frame), voltage=nan, temperature=nan, current=nan, charge=nan, capacity=capacity_ah,
        design_capacity=nan, percentage=fraction, power_supply_status=status, power_supply_health=0,
        power_supply_technology=0, present=True, cell_voltage=_NO_FLOATS, cell_temperature=_NO_FLOATS,
        location="", serial_number="",
    )  # fmt: skip


def transform(ns: int, parent: str, child: str, x: float, y: float, yaw: float):
    T = _T
    tr = T["geometry_msgs/msg/Transform"](translation=_vector(x, y), rotation=_quaternion(yaw))
    return T["geometry_msgs/msg/TransformStamped"](header=header(ns, parent), child_frame_id=child, transform=tr)


def tf_message(transforms: list):
    return _T[TF_MESSAGE](transforms=transforms)


def occupancy_grid(ns: int, frame: str, resolution: float, width: int, height: int, origin: tuple, data: bytes):
    """Row-major cells from the bottom row (cell (0, 0) at ``origin`` = (x, y, yaw)): 0..100, -1 unknown."""
    T = _T
    info = T["nav_msgs/msg/MapMetaData"](map_load_time=stamp(ns), resolution=resolution, width=width, height=height,
                                         origin=_pose(*origin))  # fmt: skip
    return T[OCCUPANCY_GRID](header=header(ns, frame), info=info, data=np.frombuffer(data, dtype=np.int8))


def clock(ns: int):
    return _T[CLOCK](clock=stamp(ns))


# Readers ---------------------------------------------------------------------------------------------------------
def velocity_of(msg) -> tuple[float, float]:
    """(v, w) of a Twist or TwistStamped: linear x (m/s) and angular z (rad/s)."""
    tw = msg.twist if msg.__msgtype__ == TWIST_STAMPED else msg
    return float(tw.linear.x), float(tw.angular.z)


def pose_of(pose) -> tuple[float, float, float]:
    """(x, y, yaw) of a geometry_msgs/Pose."""
    return float(pose.position.x), float(pose.position.y), yaw_of(pose.orientation)
