"""ROS map_server worlds: YAML (image, resolution, origin, thresholds, negate) + PGM/PNG image.

Standard map_server semantics: a pixel value v in [0, 255] has occupancy probability
``p = (255 - v) / 255`` (``p = v / 255`` when ``negate``); ``p > occupied_thresh`` is occupied,
``p < free_thresh`` is free, anything between is unknown. ``origin`` is the pose of the lower-left
pixel; image row 0 is the top of the map. For the simulator unknown cells and everything outside
the image are walls. Free cells are merged into row runs and unioned into one shapely geometry,
whose boundary gives the wall segments (collinear runs merged), so the polygon raycaster serves
raster worlds unchanged.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from PIL import Image, UnidentifiedImageError
from shapely import affinity

from gnt_slam.errors import WorldError
from gnt_slam.world.loader import (
    COMMON_KEYS,
    MAX_ABS_COORD_M,
    _check_keys,
    _numbers,
    finish_world,
)
from gnt_slam.world.model import NativeRaster, World

RASTER_KEYS = COMMON_KEYS | {
    "image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate", "mode",
}
MODES = ("trinary", "scale", "raw")
MAX_PIXELS = 25_000_000
MIN_RESOLUTION_M = 1e-4  # a cell under 0.1 mm is a typo, and its geometry underflows


def raster_world_from_dict(data: dict, path: Path | None, name: str | None) -> World:
    """Validate a map_server document and build its World."""
    _check_keys(data, RASTER_KEYS, path)
    for key in ("resolution", "origin"):
        if key not in data:
            raise WorldError(f"map_server world is missing '{key}'", path)
    resolution_m = _positive(data["resolution"], "resolution", path)
    origin = _numbers(data["origin"], 3, "origin", path)
    occupied_thresh = _probability(data.get("occupied_thresh", 0.65), "occupied_thresh", path)
    free_thresh = _probability(data.get("free_thresh", 0.196), "free_thresh", path)
    if free_thresh >= occupied_thresh:
        raise WorldError("free_thresh must be below occupied_thresh", path)
    negate = data.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise WorldError(f"negate must be 0 or 1, got {negate!r:.40}", path)
    if data.get("mode", "trinary") not in MODES:
        raise WorldError(f"mode must be one of {MODES}", path)
    values = _read_image(data["image"], path)
    _check_extent(values.shape, resolution_m, origin, path)
    p_occ = values / 255.0 if negate else (255.0 - values) / 255.0
    free_img = p_occ < free_thresh  # occupied (p > occupied_thresh) and unknown are walls
    free_up = np.flipud(free_img)  # row 0 at the origin (bottom of the image)
    if not free_up.any():
        raise WorldError("the image has no free cell", path)
    free = free_cells_geometry(free_up, origin[:2], resolution_m)
    raster = NativeRaster(~free_up, origin[:2].copy(), resolution_m)
    if abs(origin[2]) > 1e-12:  # rotated map: rotate free space about the origin
        free = affinity.rotate(free, origin[2], origin=(origin[0], origin[1]), use_radians=True)
        raster = None  # coverage then rasterises the rotated polygons
    return finish_world(data, free, path, name, raster=raster)


def free_cells_geometry(free_up: np.ndarray, origin_xy: np.ndarray, res: float):
    """Union of free cells (row runs -> boxes), exact on the cell edges."""
    H, W = free_up.shape
    padded = np.zeros((H, W + 2), dtype=np.int8)
    padded[:, 1:-1] = free_up
    d = np.diff(padded, axis=1)
    rows_s, starts = np.nonzero(d == 1)
    rows_e, ends = np.nonzero(d == -1)  # row-major order pairs runs start/end row by row
    assert np.array_equal(rows_s, rows_e)
    x0 = origin_xy[0] + starts * res
    x1 = origin_xy[0] + ends * res
    y0 = origin_xy[1] + rows_s * res
    y1 = origin_xy[1] + (rows_s + 1) * res  # same float as the next row's y0: exact union
    boxes = shapely.box(x0, y0, x1, y1)
    return shapely.union_all(boxes)


def _read_image(value: Any, path: Path | None) -> np.ndarray:
    if not isinstance(value, str) or not value:
        raise WorldError("'image' must be a file name", path)
    base = path.parent if path is not None else Path.cwd()
    image_path = (base / value).resolve()
    if not image_path.is_file():
        raise WorldError(f"image file {value!r} not found (looked at {image_path})", path)
    try:
        with Image.open(image_path) as img:
            if img.width * img.height > MAX_PIXELS:
                raise WorldError(f"image {value!r} is too large", path)
            return np.asarray(img.convert("L"), dtype=float)
    except (UnidentifiedImageError, Image.DecompressionBombError, OSError, ValueError) as err:
        raise WorldError(f"cannot read image {value!r} ({err.__class__.__name__})", path) from None


def _check_extent(shape: tuple[int, ...], resolution_m: float, origin: np.ndarray,
                  path: Path | None) -> None:
    """The map must lie within MAX_ABS_COORD_M of the origin, in cells of a sane size: a huge
    resolution overflows the geometry of the free cells (found by fuzzing)."""
    if resolution_m < MIN_RESOLUTION_M:
        raise WorldError(f"resolution {resolution_m:g} m is below {MIN_RESOLUTION_M:g} m", path)
    span_m = max(shape[:2]) * resolution_m + float(np.max(np.abs(origin[:2])))
    if span_m > MAX_ABS_COORD_M:
        raise WorldError(f"the map spans {span_m:.3g} m from (0, 0) ({shape[1]} x {shape[0]} "
                         f"pixels of {resolution_m:g} m), beyond {MAX_ABS_COORD_M:g} m", path)


def _positive(value: Any, field: str, path: Path | None) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0.0:
        raise WorldError(f"{field} must be a positive number, got {value!r:.40}", path)
    return float(value)


def _probability(value: Any, field: str, path: Path | None) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not 0.0 <= value <= 1.0:
        raise WorldError(f"{field} must be a number in [0, 1], got {value!r:.40}", path)
    return float(value)
