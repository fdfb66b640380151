"""The keyframe point map: keyframe scans in their current pose estimates, voxel-downsampled.

Between loop closures the map grows incrementally (the new keyframe's points are appended and the
whole cloud is re-voxelised every few keyframes); after a loop closure it is rebuilt from the
corrected poses in one vectorised transform of all keyframe points. The rebuild and the
re-voxelisation are lazy: they run when the map is next read, so a log with a hundred closures
and no reader in between (offline SLAM) pays for one of each, and an explorer, which reads the
map every step, for each as before.
"""

from __future__ import annotations

import logging

import numpy as np

from gnt_slam.geometry import transform_points
from gnt_slam.slam.point_map import PointMap, voxel_downsample

log = logging.getLogger(__name__)


def transform_many(poses_map_robot: np.ndarray, points_robot_xy: np.ndarray,
                   owner: np.ndarray) -> np.ndarray:
    """Points of many keyframes to the map frame at once: p_map = R(theta_k) p + t_k with k the
    owning keyframe of each point (vectorised over all points)."""
    T = poses_map_robot[owner]
    c, s = np.cos(T[:, 2]), np.sin(T[:, 2])
    x, y = points_robot_xy[:, 0], points_robot_xy[:, 1]
    return np.column_stack([c * x - s * y + T[:, 0], s * x + c * y + T[:, 1]])


class KeyframeMap:
    """Incrementally maintained PointMap over keyframe scans (robot-frame points kept per
    keyframe, so a rebuild after optimisation only re-projects them)."""

    def __init__(self, voxel_size_m: float, revoxelise_every: int = 10):
        self.voxel_size_m = voxel_size_m
        self.revoxelise_every = revoxelise_every
        self._points_robot: list[np.ndarray] = []
        self._map_chunks: list[np.ndarray] = []  # map-frame points not yet merged
        self._merged = np.zeros((0, 2))
        self._point_map = PointMap(np.zeros((0, 2)))
        self._pending_poses: np.ndarray | None = None  # poses of a rebuild not yet done
        self._merge_due = False  # a re-voxelisation is due at the next read
        self._dirty = False
        self.version = 0
        self.rebuilds = 0

    def add(self, T_map_robot: np.ndarray, points_robot_xy: np.ndarray) -> None:
        """Append one keyframe's robot-frame points (already voxelised by the caller)."""
        pts = np.asarray(points_robot_xy, float).reshape(-1, 2)
        self._points_robot.append(pts)
        if self._pending_poses is not None:  # the rebuild will place it with the others
            self._pending_poses = np.vstack([self._pending_poses, T_map_robot])
        else:
            self._map_chunks.append(transform_points(T_map_robot, pts))
            # re-voxelised when next read, so a map nobody reads costs nothing
            self._merge_due |= len(self._points_robot) % self.revoxelise_every == 0
        self._dirty = True
        self.version += 1

    def rebuild(self, poses_map_robot: np.ndarray) -> None:
        """Rebuild from corrected poses (n_keyframes, 3), e.g. after a loop closure, when the
        map is next read."""
        self._pending_poses = np.asarray(poses_map_robot, float).reshape(-1, 3).copy()
        self._dirty = True
        self.version += 1
        self.rebuilds += 1

    def _rebuild_now(self) -> None:
        poses_map_robot, self._pending_poses = self._pending_poses, None
        if len(self._points_robot) == 0:
            return
        counts = np.array([len(p) for p in self._points_robot])
        owner = np.repeat(np.arange(len(counts)), counts)
        pts = np.concatenate(self._points_robot)
        self._merged = voxel_downsample(transform_many(poses_map_robot, pts, owner),
                                        self.voxel_size_m)
        self._map_chunks = []
        self._merge_due = False

    def _merge(self) -> None:
        self._merge_due = False
        if not self._map_chunks:
            return
        self._merged = voxel_downsample(np.concatenate([self._merged, *self._map_chunks]),
                                        self.voxel_size_m)
        self._map_chunks = []

    @property
    def point_map(self) -> PointMap:
        if self._pending_poses is not None:
            self._rebuild_now()
        if self._merge_due:
            self._merge()
        if self._dirty:
            pts = np.concatenate([self._merged, *self._map_chunks]) if self._map_chunks \
                else self._merged
            self._point_map = PointMap(pts)
            self._dirty = False
        return self._point_map

