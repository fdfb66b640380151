"""ROS bags (ROS 1 ``.bag``; ROS 2 folders or ``.db3`` / ``.mcap`` files) to the shared laser
log (gnt_slam/io/laser_log.py), read with ``rosbags`` (pure Python, no ROS install).

- Scans: ``sensor_msgs/LaserScan`` on ``scan_topic``; beam i points at ``angle_min + i *
  angle_increment`` in the laser frame (a negative increment, a laser mounted upside down, is
  kept as it is), stamped with the message's ``header.stamp``. Ranges follow REP 117: ``+inf``
  and readings beyond ``range_max`` are "no return" (set to ``range_max``: free space, no map
  point); NaN, ``-inf`` and readings below ``range_min`` are dropped beams (NaN: neither).
- Odometry: ``nav_msgs/Odometry`` (``pose.pose``, ``header.stamp``) or ``tf2_msgs/TFMessage``
  transforms ``odom_frame`` -> ``base_frame``, on ``odom_topic`` (default ``/odom`` when the
  bag has it, else ``/tf``). Each scan gets the odometry pose SE(2)-interpolated at its stamp
  (gnt_slam/geometry.py ``interpolate_poses``); scans outside the odometry's time span are
  skipped and counted (``skipped["scan outside odometry"]``).
- The laser is taken to sit at the robot origin: a static ``base_link`` -> laser transform is
  not applied.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gnt_slam.errors import BagError, BagTopicError
from gnt_slam.geometry import interpolate_poses
from gnt_slam.io.laser_log import LaserLog, LogScan
from gnt_slam.scan import LaserScan

log = logging.getLogger(__name__)

SCAN_TYPE = "sensor_msgs/msg/LaserScan"
ODOMETRY_TYPE = "nav_msgs/msg/Odometry"
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")  # ROS 2 / noetic, older ROS 1
STAMP_TOLERANCE_S = 1e-6  # a scan this close outside the odometry span is still interpolated


@dataclass(frozen=True)
class BagTopics:
    """Where the scans and the odometry are in a bag."""

    scan_topic: str = "/scan"
    odom_topic: str | None = None  # None: "/odom" if the bag has it, else "/tf"
    odom_frame: str = "odom"  # tf only: the parent frame of the odometry transform
    base_frame: str = "base_link"  # tf only: its child frame


def stamp_s(header) -> float:
    """A ROS header's stamp in seconds (``sec`` + ``nanosec`` 1e-9)."""
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def yaw_of_quaternion(q) -> float:
    """Heading [rad] of a quaternion (x, y, z, w) about z (planar robots)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def laser_scan_from_message(msg) -> LaserScan:
    """A ``sensor_msgs/LaserScan`` as a LaserScan, ranges cleaned as REP 117 says (module doc)."""
    ranges_m = np.asarray(msg.ranges, dtype=float)
    angles_rad = msg.angle_min + np.arange(len(ranges_m)) * msg.angle_increment
    max_range_m = float(msg.range_max)
    with np.errstate(invalid="ignore"):
        no_return = np.isposinf(ranges_m) | (ranges_m > max_range_m)
        dropped = np.isnan(ranges_m) | np.isneginf(ranges_m) | (ranges_m < msg.range_min)
    ranges_m = np.where(no_return, max_range_m, np.where(dropped, np.nan, ranges_m))
    return LaserScan(ranges_m, angles_rad, max_range_m, stamp_s(msg.header))


def odometry_from_message(msg) -> tuple[float, np.ndarray]:
    """(stamp [s], T_odom_robot) of a ``nav_msgs/Odometry``."""
    p = msg.pose.pose
    return stamp_s(msg.header), np.array([p.position.x, p.position.y,
                                          yaw_of_quaternion(p.orientation)])


def odometry_from_tf(msg, odom_frame: str, base_frame: str) -> list[tuple[float, np.ndarray]]:
    """(stamp [s], T_odom_robot) of every ``odom_frame`` -> ``base_frame`` transform of a
    ``tf2_msgs/TFMessage`` (frame names compared without a leading ``/``, as tf1 wrote them)."""
    out = []
    for tf in msg.transforms:
        if (tf.header.frame_id.lstrip("/") == odom_frame
                and tf.child_frame_id.lstrip("/") == base_frame):
            t, q = tf.transform.translation, tf.transform.rotation
            out.append((stamp_s(tf.header), np.array([t.x, t.y, yaw_of_quaternion(q)])))
    return out


def _topic_list(topics: dict) -> str:
    return ", ".join(f"{name} ({info.msgtype})" for name, info in sorted(topics.items())) or "none"


def _check_topic(path: Path, topics: dict, name: str, types: tuple[str, ...]) -> None:
    if name not in topics:
        raise BagTopicError(f"no topic {name!r}; topics in the bag: {_topic_list(topics)}", path)
    if topics[name].msgtype not in types:
        raise BagTopicError(f"topic {name!r} is {topics[name].msgtype}, expected "
                            f"{' or '.join(types)}", path)


def _odom_topic(topics: dict, requested: str | None) -> str:
    if requested is not None:
        return requested
    return "/odom" if "/odom" in topics or "/tf" not in topics else "/tf"


def _read_messages(path: Path, bag_topics: BagTopics):
    """(scans, odometry records) of the bag, each in bag order."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    scans, odometry = [], []
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            topics = reader.topics
            odom_topic = _odom_topic(topics, bag_topics.odom_topic)
            _check_topic(path, topics, bag_topics.scan_topic, (SCAN_TYPE,))
            _check_topic(path, topics, odom_topic, (ODOMETRY_TYPE, *TF_TYPES))
            wanted = {bag_topics.scan_topic, odom_topic}
            connections = [c for c in reader.connections if c.topic in wanted]
            for index, (conn, _t_ns, raw) in enumerate(reader.messages(connections=connections)):
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == bag_topics.scan_topic:
                    scans.append((index, laser_scan_from_message(msg)))
                elif conn.msgtype == ODOMETRY_TYPE:
                    odometry.append(odometry_from_message(msg))
                else:
                    odometry += odometry_from_tf(msg, bag_topics.odom_frame,
                                                 bag_topics.base_frame)
    except FileNotFoundError:
        raise BagError("no such bag", path) from None
    except (AnyReaderError, OSError, ValueError, KeyError, AssertionError) as err:
        raise BagError(f"cannot read bag ({type(err).__name__}: {err})", path) from None
    return scans, odometry, odom_topic


def read_bag(path: str | Path, bag_topics: BagTopics | None = None,
             max_scans: int | None = None) -> LaserLog:
    """Read a ROS 1 or ROS 2 bag into a LaserLog: every scan with the odometry pose at its
    stamp (module doc); a missing topic raises BagTopicError listing the bag's topics."""
    path = Path(path)
    bag_topics = bag_topics or BagTopics()
    scans, odometry, odom_topic = _read_messages(path, bag_topics)
    if not scans:
        raise BagError(f"no LaserScan messages on {bag_topics.scan_topic!r}", path)
    if not odometry:
        where = (f"{bag_topics.odom_frame} -> {bag_topics.base_frame} transforms on"
                 if odom_topic == "/tf" else "odometry on")
        raise BagError(f"no {where} {odom_topic!r}", path)
    odometry.sort(key=lambda rec: rec[0])
    t_odom_s = np.array([t for t, _ in odometry])
    keep = np.concatenate([[True], np.diff(t_odom_s) > 0.0])  # one pose per stamp
    t_odom_s, T_odom = t_odom_s[keep], np.array([T for _, T in odometry])[keep]
    out = LaserLog(path, odometry=list(zip(t_odom_s.tolist(), T_odom, strict=True)))
    inside = [(i, s) for i, s in scans
              if t_odom_s[0] - STAMP_TOLERANCE_S <= s.stamp_s <= t_odom_s[-1] + STAMP_TOLERANCE_S]
    if len(inside) < len(scans):
        out.skipped["scan outside odometry"] = len(scans) - len(inside)
    inside = inside[:max_scans] if max_scans is not None else inside
    if not inside:
        raise BagError(f"no scan on {bag_topics.scan_topic!r} falls inside the odometry's "
                       f"time span on {odom_topic!r}", path)
    T_at_scans = interpolate_poses(np.array([s.stamp_s for _, s in inside]), t_odom_s, T_odom)
    out.scans = [LogScan(s, T, i) for (i, s), T in zip(inside, T_at_scans, strict=True)]
    log.info("%s: %d scans, %d odometry poses, skipped %s", path.name, len(out.scans),
             len(t_odom_s), out.skipped)
    return out
