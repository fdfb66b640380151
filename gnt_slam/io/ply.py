"""PLY point maps through open3d (points in the map frame, z = 0)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d

from gnt_slam.errors import FileFormatError
from gnt_slam.slam.point_map import to_o3d


def write_ply(path: str | Path, points_map_xy: np.ndarray) -> None:
    path = Path(path)
    if not o3d.io.write_point_cloud(str(path), to_o3d(np.asarray(points_map_xy).reshape(-1, 2))):
        raise FileFormatError("open3d could not write the PLY file", path)


def read_ply(path: str | Path) -> np.ndarray:
    """(N, 2) map points of a PLY file."""
    path = Path(path)
    if not path.exists():
        raise FileFormatError("PLY file not found", path)
    cloud = o3d.io.read_point_cloud(str(path))
    return np.asarray(cloud.points)[:, :2].copy()
