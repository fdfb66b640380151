"""The in-memory laser log every reader produces (CARMEN ``.clf``, ROS bags): scans, each with
the odometry pose of the robot at the scan's stamp. The log SLAM (gnt_slam/eval/log_slam.py)
reads only this, so every log format shares one pipeline."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gnt_slam.scan import LaserScan


@dataclass(frozen=True)
class LogScan:
    """One laser reading: the scan (stamped with its log time) and the odometry pose of the
    robot at that time; ``line`` is its line in a text log, or its message index in a bag."""

    scan: LaserScan
    T_odom_robot: np.ndarray
    line: int


@dataclass
class LaserLog:
    """Scans in log order, the log's own odometry records and the message kinds skipped."""

    path: Path
    scans: list[LogScan] = field(default_factory=list)
    odometry: list[tuple[float, np.ndarray]] = field(default_factory=list)  # (t [s], pose)
    skipped: dict[str, int] = field(default_factory=dict)  # other message kinds, counted

    @property
    def stamps_s(self) -> np.ndarray:
        return np.array([s.scan.stamp_s for s in self.scans])

    @property
    def odometry_poses(self) -> np.ndarray:
        return np.array([s.T_odom_robot for s in self.scans]).reshape(-1, 3)
