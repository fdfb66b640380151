"""PLY point maps through open3d (points in the map frame, z = 0)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d

from gnt_slam.errors import FileFormatError
from gnt_slam.slam.point_map import to_o3d

EMPTY_PLY = (
    "ply\nformat ascii 1.0\ncomment gnt_slam: an empty point map\nelement vertex 0\n"
    "property double x\nproperty double y\nproperty double z\nend_header\n"
)


def write_ply(path: str | Path, points_map_xy: np.ndarray) -> None:
    """The map points as a PLY file; an empty map (a robot that saw no wall within range) is
    a valid PLY of no vertex, which open3d refuses to write."""
    path = Path(path)
    points_map_xy = np.asarray(points_map_xy, dtype=float).reshape(-1, 2)
    if len(points_map_xy) == 0:
        try:
            path.write_text(EMPTY_PLY)
        except OSError as err:
            raise FileFormatError(f"cannot write the PLY file ({err.strerror})", path) from None
        return
    if not o3d.io.write_point_cloud(str(path), to_o3d(points_map_xy)):
        raise FileFormatError("open3d could not write the PLY file", path)


def read_ply(path: str | Path) -> np.ndarray:
    """(N, 2) map points of a PLY file."""
    path = Path(path)
    if not path.exists():
        raise FileFormatError("PLY file not found", path)
    with path.open("rb") as f:
        if b"\nelement vertex 0\n" in f.read(512).split(b"end_header")[0]:
            return np.zeros((0, 2))  # an empty map (open3d refuses to read it)
    cloud = o3d.io.read_point_cloud(str(path))
    return np.asarray(cloud.points)[:, :2].copy()
