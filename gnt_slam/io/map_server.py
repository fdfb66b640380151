"""ROS map_server occupancy maps: a PGM image plus a YAML description.

Cells are int8 in {-1 (unknown), 0 (free), 100 (occupied)}; row 0 of the grid is the lowest y
(the map frame), while PGM row 0 is the top of the image, so rows are flipped on write. Pixel
values follow map_server's trinary convention with ``negate: 0``: free 254, occupied 0,
unknown 205 (occupied_thresh 0.65, free_thresh 0.196).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from PIL import Image

from gnt_slam.errors import FileFormatError

_FREE_PIXEL, _OCCUPIED_PIXEL, _UNKNOWN_PIXEL = 254, 0, 205


def write_map_server(path_stem: str | Path, grid: np.ndarray, resolution_m: float,
                     origin_xy: np.ndarray | tuple[float, float]) -> tuple[Path, Path]:
    """Write ``<stem>.pgm`` and ``<stem>.yaml``; returns both paths."""
    stem = Path(path_stem)
    grid = np.asarray(grid)
    if grid.ndim != 2:
        raise FileFormatError(f"occupancy grid must be 2-D, got shape {grid.shape}", stem)
    bad = ~np.isin(grid, (-1, 0, 100))
    if bad.any():
        raise FileFormatError(f"occupancy grid values must be -1, 0 or 100 ({bad.sum()} are not)",
                           stem)
    pixels = np.full(grid.shape, _UNKNOWN_PIXEL, dtype=np.uint8)
    pixels[grid == 0] = _FREE_PIXEL
    pixels[grid == 100] = _OCCUPIED_PIXEL
    pgm_path, yaml_path = stem.with_suffix(".pgm"), stem.with_suffix(".yaml")
    Image.fromarray(pixels[::-1]).save(pgm_path)  # image row 0 = top = highest y
    meta = {
        "image": pgm_path.name,
        "mode": "trinary",
        "resolution": float(resolution_m),
        "origin": [float(origin_xy[0]), float(origin_xy[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return pgm_path, yaml_path


def read_map_server(yaml_path: str | Path) -> tuple[np.ndarray, float, np.ndarray]:
    """Read back a trinary map written by :func:`write_map_server` (grid, resolution, origin)."""
    yaml_path = Path(yaml_path)
    try:
        meta = yaml.safe_load(yaml_path.read_text())
        pixels = np.asarray(Image.open(yaml_path.parent / meta["image"]))[::-1]
        occupied, free = float(meta["occupied_thresh"]), float(meta["free_thresh"])
        resolution_m = float(meta["resolution"])
        origin_xy = np.asarray(meta["origin"][:2], dtype=float)
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as err:
        raise FileFormatError(f"cannot read map_server map ({err!r})", yaml_path) from None
    occ = 1.0 - pixels.astype(float) / 255.0  # negate: 0
    grid = np.full(pixels.shape, -1, dtype=np.int8)
    grid[occ > occupied] = 100
    grid[occ < free] = 0
    return grid, resolution_m, origin_xy
