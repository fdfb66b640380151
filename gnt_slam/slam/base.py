"""What every mapper offers the rest of the robot: keyframes, a pose estimate, a point map.

The three mappers (SLAM, odometry-only, ground-truth poses) all satisfy :class:`Mapper`, so the
exploration loop never asks which one it has.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from gnt_slam.scan import LaserScan
from gnt_slam.slam.point_map import PointMap


class EdgeKind(StrEnum):
    ODOMETRY = "odometry"  # odometry constraint (every keyframe pair; alone when ICP fails)
    ICP = "icp"  # scan-matching constraint between consecutive keyframes
    LOOP = "loop"  # verified loop closure (robust noise model)


@dataclass
class Keyframe:
    """A scan kept in the pose graph. ``T_map_robot`` is the current estimate (updated in place
    by the mapper after optimisation)."""

    index: int
    stamp_s: float
    T_map_robot: np.ndarray
    T_odom_robot: np.ndarray
    points_robot_xy: np.ndarray
    scan: LaserScan | None = None


@dataclass
class GraphEdge:
    """One relative-pose factor: ``measurement`` is T_i_j = T_map_i^-1 T_map_j."""

    i: int
    j: int
    measurement: np.ndarray
    information: np.ndarray  # 3x3, order (x, y, theta)
    kind: EdgeKind


@dataclass
class MapperStats:
    keyframes: int = 0
    icp_fallbacks: int = 0  # keyframes whose increment is odometry's alone
    icp_retries: int = 0  # rejected ICP results the correlative retry replaced (slam_mapper)
    loop_closures_accepted: int = 0
    loop_closures_rejected: int = 0
    loop_closures_injected: int = 0  # false closures added by fault injection (not accepted)
    scans_skipped: int = 0  # lost scans (no readings): odometry alone carried the estimate
    map_rebuilds: int = 0
    timing_ms: dict[str, list[float]] = field(default_factory=dict)


class Mapper(Protocol):
    """The robot's only map. Fed with sensor data only: a scan and the odometry pose reading."""

    keyframes: list[Keyframe]
    edges: list[GraphEdge]
    stats: MapperStats

    def update(self, scan: LaserScan, T_odom_robot: np.ndarray) -> bool:
        """Take one scan with the odometry reading at its time; True if a keyframe was added."""
        ...

    @property
    def T_map_robot(self) -> np.ndarray:
        """Current pose estimate (last keyframe estimate composed with odometry since)."""
        ...

    @property
    def point_map(self) -> PointMap:
        """The map point cloud in the map frame (voxel-downsampled, with a kd-tree)."""
        ...

    @property
    def map_version(self) -> int:
        """Incremented whenever the map changes (new keyframe or rebuild after loop closure)."""
        ...
