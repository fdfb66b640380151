"""PointMap: the map point cloud (z = 0) with an open3d kd-tree for neighbourhood queries."""

from __future__ import annotations

import numpy as np
import open3d as o3d


def to_o3d(points_xy: np.ndarray) -> o3d.geometry.PointCloud:
    """(N, 2) planar points to an open3d cloud with z = 0."""
    xyz = np.zeros((len(points_xy), 3))
    xyz[:, :2] = points_xy
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))


def voxel_downsample(points_xy: np.ndarray, voxel_size_m: float) -> np.ndarray:
    if len(points_xy) == 0:
        return np.zeros((0, 2))
    down = to_o3d(points_xy).voxel_down_sample(voxel_size_m)
    return np.asarray(down.points)[:, :2].copy()


class PointMap:
    """Immutable view of the map points in the map frame, with a lazily built kd-tree."""

    def __init__(self, points_map_xy: np.ndarray):
        self.points_xy = np.asarray(points_map_xy, dtype=float).reshape(-1, 2)
        self._kdtree: o3d.geometry.KDTreeFlann | None = None

    def __len__(self) -> int:
        return len(self.points_xy)

    @property
    def kdtree(self) -> o3d.geometry.KDTreeFlann:
        if self._kdtree is None:
            self._kdtree = o3d.geometry.KDTreeFlann(to_o3d(self.points_xy))
        return self._kdtree

    def neighbours(self, point_xy: np.ndarray, n: int, radius_m: float) -> np.ndarray:
        """Up to n map points nearest ``point_xy`` within ``radius_m`` (open3d hybrid search)."""
        if len(self.points_xy) == 0:
            return np.zeros((0, 2))
        query = np.array([point_xy[0], point_xy[1], 0.0])
        k, idx, _ = self.kdtree.search_hybrid_vector_3d(query, radius_m, n)
        return self.points_xy[np.asarray(idx[:k], dtype=int)]

    def near(self, center_xy: np.ndarray, radius_m: float) -> np.ndarray:
        """Map points within ``radius_m`` of ``center_xy`` by a kd-tree radius search: the cost
        follows the points near the robot, not the size of the building's map."""
        if len(self.points_xy) == 0:
            return np.zeros((0, 2))
        query = np.array([center_xy[0], center_xy[1], 0.0])
        k, idx, _ = self.kdtree.search_radius_vector_3d(query, radius_m)
        return self.points_xy[np.sort(np.asarray(idx[:k], dtype=int))]

    def within(self, center_xy: np.ndarray, radius_m: float) -> np.ndarray:
        """Map points within ``radius_m`` of ``center_xy`` (vectorised, no kd-tree needed)."""
        d2 = np.sum((self.points_xy - center_xy[:2]) ** 2, axis=1)
        return self.points_xy[d2 <= radius_m**2]
