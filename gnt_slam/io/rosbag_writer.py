"""Write laser scans and odometry as a ROS bag (ROS 1 ``.bag``, ROS 2 sqlite3 or mcap) with
``rosbags``: a CARMEN log exported for ROS tools, and the bags the reader's tests read.

Scans become ``sensor_msgs/LaserScan`` (a uniform beam layout: ``angle_increment`` from the
first two beams; "no return", a range at or beyond ``max_range_m``, written as ``+inf``, as
REP 117 says); odometry becomes ``nav_msgs/Odometry`` on ``odom_topic`` or, with ``as_tf``,
``tf2_msgs/TFMessage`` transforms ``odom_frame`` -> ``base_frame`` on ``/tf``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path

import numpy as np

from gnt_slam.scan import LaserScan

LASER_FRAME = "laser"
TF_MESSAGE_MSG = "geometry_msgs/TransformStamped[] transforms"  # tf2_msgs/TFMessage.msg


class BagFormat(StrEnum):
    ROS1 = "ros1"  # a .bag file
    SQLITE3 = "sqlite3"  # a ROS 2 bag folder, .db3 storage
    MCAP = "mcap"  # a ROS 2 bag folder, .mcap storage


class _Messages:
    """Message constructors of one typestore (ROS 1 headers have a ``seq``, ROS 2 do not)."""

    def __init__(self, typestore, ros1: bool):
        self.t, self.ros1 = typestore.types, ros1

    def header(self, stamp_s: float, frame_id: str):
        sec = math.floor(stamp_s)
        nanosec = min(round((stamp_s - sec) * 1e9), 999_999_999)
        stamp = self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
        if self.ros1:
            return self.t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame_id)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def laser_scan(self, scan: LaserScan):
        n = len(scan.angles_rad)
        increment = float(scan.angles_rad[1] - scan.angles_rad[0]) if n > 1 else 0.0
        with np.errstate(invalid="ignore"):
            ranges = np.where(scan.ranges_m >= scan.max_range_m - 1e-6, np.inf, scan.ranges_m)
        return self.t["sensor_msgs/msg/LaserScan"](
            header=self.header(scan.stamp_s, LASER_FRAME),
            angle_min=float(scan.angles_rad[0]), angle_max=float(scan.angles_rad[-1]),
            angle_increment=increment, time_increment=0.0, scan_time=0.0, range_min=0.0,
            range_max=float(scan.max_range_m), ranges=ranges.astype(np.float32),
            intensities=np.zeros(0, dtype=np.float32))

    def _pose(self, T_odom_robot: np.ndarray):
        t = self.t
        half = 0.5 * float(T_odom_robot[2])
        return (t["geometry_msgs/msg/Point"](x=float(T_odom_robot[0]), y=float(T_odom_robot[1]),
                                             z=0.0),
                t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(half),
                                                  w=math.cos(half)))

    def odometry(self, stamp_s: float, T_odom_robot: np.ndarray, odom_frame: str,
                 base_frame: str):
        t = self.t
        position, orientation = self._pose(T_odom_robot)
        zero3 = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        return t["nav_msgs/msg/Odometry"](
            header=self.header(stamp_s, odom_frame), child_frame_id=base_frame,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=t["geometry_msgs/msg/Pose"](position=position, orientation=orientation),
                covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](linear=zero3, angular=zero3),
                covariance=np.zeros(36)))

    def tf(self, stamp_s: float, T_odom_robot: np.ndarray, odom_frame: str, base_frame: str):
        t = self.t
        position, rotation = self._pose(T_odom_robot)
        translation = t["geometry_msgs/msg/Vector3"](x=position.x, y=position.y, z=0.0)
        stamped = t["geometry_msgs/msg/TransformStamped"](
            header=self.header(stamp_s, odom_frame), child_frame_id=base_frame,
            transform=t["geometry_msgs/msg/Transform"](translation=translation,
                                                       rotation=rotation))
        return t["tf2_msgs/msg/TFMessage"](transforms=[stamped])


def _open_writer(path: Path, fmt: BagFormat):
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if fmt is BagFormat.ROS1:
        store = get_typestore(Stores.ROS1_NOETIC)  # has no tf2_msgs: register its one message
        store.register(get_types_from_msg(TF_MESSAGE_MSG, "tf2_msgs/msg/TFMessage"))
        return Writer1(path), store, store.serialize_ros1, True
    plugin = StoragePlugin.MCAP if fmt is BagFormat.MCAP else StoragePlugin.SQLITE3
    store = get_typestore(Stores.ROS2_HUMBLE)
    return Writer2(path, version=9, storage_plugin=plugin), store, store.serialize_cdr, False


def write_bag(path: str | Path, scans: Sequence[LaserScan],
              odometry: Sequence[tuple[float, np.ndarray]], fmt: BagFormat = BagFormat.SQLITE3,
              scan_topic: str = "/scan", odom_topic: str = "/odom", as_tf: bool = False,
              odom_frame: str = "odom", base_frame: str = "base_link") -> Path:
    """Write ``scans`` and ``odometry`` ((stamp [s], T_odom_robot) records) into a new bag at
    ``path``, every message at its stamp; returns ``path``."""
    path = Path(path)
    writer, store, serialize, ros1 = _open_writer(path, BagFormat(fmt))
    make = _Messages(store, ros1)
    odom_type = "tf2_msgs/msg/TFMessage" if as_tf else "nav_msgs/msg/Odometry"
    odom_msg = make.tf if as_tf else make.odometry
    records = ([(s.stamp_s, 0, s) for s in scans]
               + [(t_s, 1, T) for t_s, T in odometry])
    with writer:
        scan_conn = writer.add_connection(scan_topic, "sensor_msgs/msg/LaserScan",
                                          typestore=store)
        odom_conn = writer.add_connection("/tf" if as_tf else odom_topic, odom_type,
                                          typestore=store)
        for t_s, kind, item in sorted(records, key=lambda r: (r[0], r[1])):
            if kind == 0:
                conn, msg = scan_conn, make.laser_scan(item)
                msgtype = "sensor_msgs/msg/LaserScan"
            else:
                conn, msg = odom_conn, odom_msg(t_s, item, odom_frame, base_frame)
                msgtype = odom_type
            writer.write(conn, round(t_s * 1e9), serialize(msg, msgtype))
    return path
