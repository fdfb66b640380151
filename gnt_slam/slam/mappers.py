"""Keyframing shared by every mapper, and the two mappers without scan matching.

* :class:`OdometryMapper` -- dead reckoning: the map pose is the odometry pose (map == odom at
  t = 0), with the same keyframing and map building as SLAM.
* :class:`GroundTruthMapper` -- the same code fed with the true pose as its "odometry" by the
  mission (a perfect odometer; for ablations). It never reads the simulator itself.
"""

from __future__ import annotations

import logging
import time
from contextlib import contextmanager

import numpy as np

from gnt_slam.config import SlamConfig
from gnt_slam.geometry import between, compose
from gnt_slam.scan import LaserScan
from gnt_slam.slam.base import EdgeKind, GraphEdge, Keyframe, MapperStats
from gnt_slam.slam.map_builder import KeyframeMap
from gnt_slam.slam.odometry_noise import odometry_covariance
from gnt_slam.slam.point_map import PointMap, voxel_downsample

log = logging.getLogger(__name__)


class KeyframeMapperBase:
    """Keyframe selection, pose prediction from odometry, timing and the keyframe map.

    Subclasses implement ``_estimate_keyframe(scan, points_robot_xy, T_odom_robot)`` which must
    return the map pose of the new keyframe and may add graph edges.
    """

    def __init__(self, config: SlamConfig, max_range_m: float):
        self.config = config
        self.max_range_m = max_range_m
        self.keyframes: list[Keyframe] = []
        self.edges: list[GraphEdge] = []
        self.stats = MapperStats()
        fe = config.front_end
        self._map = KeyframeMap(fe.voxel_size_m, fe.map_revoxelise_every)
        self._T_odom_now: np.ndarray | None = None

    # --- the Mapper protocol ------------------------------------------------------------
    def update(self, scan: LaserScan, T_odom_robot: np.ndarray) -> bool:
        """Predict from odometry; only when travelled distance/rotation since the last keyframe
        exceeds the thresholds does the (expensive) keyframe step run. A lost scan (no
        readings) is skipped: the estimate moves on odometry alone until the next scan."""
        self._T_odom_now = np.asarray(T_odom_robot, dtype=float).copy()
        if not scan.has_readings():
            self.stats.scans_skipped += 1
            return False
        if self.keyframes and not self._is_keyframe_due(self._T_odom_now):
            return False
        points_robot_xy = voxel_downsample(scan.points_robot_xy(),
                                           self.config.front_end.voxel_size_m)
        T_map_robot = self._estimate_keyframe(scan, points_robot_xy, self._T_odom_now)
        kf = Keyframe(len(self.keyframes), float(scan.stamp_s), T_map_robot,
                      self._T_odom_now.copy(), points_robot_xy, scan)
        self.keyframes.append(kf)
        self.stats.keyframes = len(self.keyframes)
        self._after_keyframe(kf)
        with self._timed("map_update"):
            self._update_map(kf)
        return True

    @property
    def T_map_robot(self) -> np.ndarray:
        """Last keyframe estimate composed with the odometry increment since it."""
        if self._T_odom_now is None:
            return np.zeros(3)
        if not self.keyframes:
            return self._T_odom_now.copy()
        last = self.keyframes[-1]
        return compose(last.T_map_robot, between(last.T_odom_robot, self._T_odom_now))

    @property
    def point_map(self) -> PointMap:
        return self._map.point_map

    @property
    def map_version(self) -> int:
        return self._map.version

    # --- shared machinery ---------------------------------------------------------------
    def _is_keyframe_due(self, T_odom_robot: np.ndarray) -> bool:
        d = between(self.keyframes[-1].T_odom_robot, T_odom_robot)
        fe = self.config.front_end
        return bool(np.hypot(d[0], d[1]) >= fe.keyframe_distance_m
                    or abs(d[2]) >= fe.keyframe_rotation_rad)

    def _odometry_increment(self, T_odom_robot: np.ndarray) -> np.ndarray:
        return between(self.keyframes[-1].T_odom_robot, T_odom_robot)

    def _add_edge(self, i: int, j: int, T_i_j: np.ndarray, information: np.ndarray,
                  kind: EdgeKind) -> None:
        self.edges.append(GraphEdge(i, j, np.asarray(T_i_j, float).copy(),
                                    np.asarray(information, float).copy(), kind))

    def _update_map(self, kf: Keyframe) -> None:
        self._map.add(kf.T_map_robot, kf.points_robot_xy)

    def _after_keyframe(self, kf: Keyframe) -> None:
        """Hook run after a keyframe is appended (SLAM: loop closure)."""

    @contextmanager
    def _timed(self, stage: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.stats.timing_ms.setdefault(stage, []).append(
                (time.perf_counter() - t0) * 1e3)

    def _estimate_keyframe(self, scan: LaserScan, points_robot_xy: np.ndarray,
                           T_odom_robot: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class OdometryMapper(KeyframeMapperBase):
    """Dead reckoning: T_map_robot = T_odom_robot (map and odom coincide at t = 0)."""

    def _estimate_keyframe(self, scan: LaserScan, points_robot_xy: np.ndarray,
                           T_odom_robot: np.ndarray) -> np.ndarray:
        if self.keyframes:
            T_i_j = self._odometry_increment(T_odom_robot)
            info = np.linalg.inv(odometry_covariance(T_i_j, self.config.odometry))
            self._add_edge(len(self.keyframes) - 1, len(self.keyframes), T_i_j, info,
                           EdgeKind.ODOMETRY)
        return T_odom_robot.copy()


class GroundTruthMapper(OdometryMapper):
    """Odometry mapper whose odometry is the true pose (the mission feeds it); for ablations."""
