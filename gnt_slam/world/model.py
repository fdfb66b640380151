"""The ground-truth world: free space as a shapely geometry, walls as segments for raycasting.

Polygon and raster (map_server) worlds share this one type, so the same raycaster, collision
check and coverage raster serve both. Only sim/ and eval/ (and the mission wiring) may use it.

Raster convention of :meth:`World.occupancy_raster`: ``occupied[i, j]`` is the cell whose
centre is ``origin_xy + ((j + 0.5) * res, (i + 0.5) * res)``: row index grows with y.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import shapely
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from gnt_slam.geometry import sample_segments

log = logging.getLogger(__name__)

_DIST_CHUNK = 1_000_000  # max points x segments evaluated at once


@dataclass(frozen=True)
class NativeRaster:
    """The occupancy grid a map_server world was loaded from (unknown cells count as walls)."""

    occupied: np.ndarray  # bool (H, W), row 0 at origin y (already flipped from image rows)
    origin_xy: np.ndarray  # lower-left corner of cell (0, 0), metres
    resolution_m: float


class RasterWalls:
    """Exact wall clearance of a raster world: the nearest wall-cell box among the wall cells
    that border free space (a kd-tree of their centres; the nearest box is among the nearest
    few centres)."""

    K_NEAREST = 8

    def __init__(self, raster: NativeRaster):
        self.raster = raster
        occ = raster.occupied
        border = occ & ndimage.binary_dilation(~occ, structure=np.ones((3, 3), bool))
        rows, cols = np.nonzero(border)
        res = raster.resolution_m
        self.centres_xy = raster.origin_xy + (np.column_stack([cols, rows]) + 0.5) * res
        self.tree = cKDTree(self.centres_xy) if len(self.centres_xy) else None

    def in_free_cell(self, points_xy: np.ndarray) -> np.ndarray:
        r = self.raster
        ij = np.floor((points_xy - r.origin_xy) / r.resolution_m).astype(np.int64)
        H, W = r.occupied.shape
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < W) & (ij[:, 1] >= 0) & (ij[:, 1] < H)
        free = np.zeros(len(points_xy), dtype=bool)
        free[ok] = ~r.occupied[ij[ok, 1], ij[ok, 0]]
        return free

    def clearance(self, points_xy: np.ndarray) -> np.ndarray:
        points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        if self.tree is None:
            return np.full(len(points_xy), np.inf)
        k = min(self.K_NEAREST, len(self.centres_xy))
        _, idx = self.tree.query(points_xy, k=k)
        idx = idx.reshape(len(points_xy), k)
        # distance from a point to an axis-aligned box of half-width res / 2
        half = 0.5 * self.raster.resolution_m
        off = np.maximum(np.abs(points_xy[:, None, :] - self.centres_xy[idx]) - half, 0.0)
        return np.hypot(off[..., 0], off[..., 1]).min(axis=1)


def rings_to_segments(geometry: BaseGeometry) -> np.ndarray:
    """(M, 4) segments [x0, y0, x1, y1] of every ring of a (multi)polygon, collinear runs merged."""
    geometry = shapely.simplify(geometry, 0.0, preserve_topology=True)
    polygons = shapely.get_parts(geometry)
    rings = [shapely.get_exterior_ring(p) for p in polygons]
    for p in polygons:
        n_holes = shapely.get_num_interior_rings(p)
        rings.extend(shapely.get_interior_ring(p, k) for k in range(n_holes))
    parts = []
    for ring in rings:
        xy = shapely.get_coordinates(ring)
        if len(xy) >= 2:
            parts.append(np.hstack([xy[:-1], xy[1:]]))
    if not parts:
        return np.zeros((0, 4))
    segments = np.vstack(parts)
    length = np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
    return segments[length > 0.0]


def point_segment_distance(points_xy: np.ndarray, segments_xy: np.ndarray) -> np.ndarray:
    """(N,) distance of each point to the nearest segment (vectorised, chunked over points)."""
    points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if len(segments_xy) == 0:
        return np.full(len(points_xy), np.inf)
    a, e = segments_xy[:, :2], segments_xy[:, 2:] - segments_xy[:, :2]
    e_sq = np.maximum(np.einsum("ij,ij->i", e, e), 1e-300)
    out = np.empty(len(points_xy))
    step = max(1, _DIST_CHUNK // len(segments_xy))
    for k in range(0, len(points_xy), step):
        p = points_xy[k : k + step, None, :] - a[None]  # (n, M, 2)
        # closest point a + u e with u = clamp(<p, e> / |e|^2, 0, 1)
        u = np.clip(np.einsum("nmj,mj->nm", p, e) / e_sq, 0.0, 1.0)
        diff = p - u[..., None] * e[None]
        out[k : k + step] = np.sqrt(np.einsum("nmj,nmj->nm", diff, diff).min(axis=1))
    return out


def rasterise_segments(segments_xy, origin_xy, resolution_m, shape) -> np.ndarray:
    """Bool (H, W): cells any segment passes through (sampled at a quarter cell, vectorised)."""
    mask = np.zeros(shape, dtype=bool)
    if len(segments_xy) == 0:
        return mask
    pts = sample_segments(segments_xy[:, :2], segments_xy[:, 2:], 0.25 * resolution_m)
    ij = np.floor((pts - origin_xy) / resolution_m).astype(int)
    ok = (ij[:, 0] >= 0) & (ij[:, 0] < shape[1]) & (ij[:, 1] >= 0) & (ij[:, 1] < shape[0])
    mask[ij[ok, 1], ij[ok, 0]] = True
    return mask


class World:
    """Ground truth: free space, wall segments, a free start pose."""

    def __init__(
        self,
        name: str,
        free_region: BaseGeometry,
        start: np.ndarray,
        description: str = "",
        path: Path | None = None,
        raster: NativeRaster | None = None,
    ):
        self.name = name
        self.description = description
        self.path = Path(path) if path is not None else None
        self.free_region = free_region
        shapely.prepare(self.free_region)
        self.start = np.asarray(start, dtype=float).copy()
        self.raster = raster
        self.segments_xy = rings_to_segments(free_region)
        xmin, ymin, xmax, ymax = shapely.bounds(free_region)
        self.bounds = (float(xmin), float(ymin), float(xmax), float(ymax))
        self._raster_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def __repr__(self) -> str:
        return f"World({self.name!r}, {len(self.segments_xy)} segments, bounds={self.bounds})"

    @property
    def size_m(self) -> tuple[float, float]:
        return self.bounds[2] - self.bounds[0], self.bounds[3] - self.bounds[1]

    def clearance(self, points_xy: np.ndarray) -> np.ndarray:
        """(N,) distance to the nearest wall."""
        if self.raster is not None:
            return self._raster_walls.clearance(points_xy)
        return point_segment_distance(points_xy, self.segments_xy)

    @cached_property
    def _raster_walls(self) -> RasterWalls:
        return RasterWalls(self.raster)

    def is_free(self, points_xy: np.ndarray, clearance_m: float = 0.0) -> np.ndarray:
        """(N,) bool: inside free space and at least clearance_m from every wall."""
        points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        if self.raster is not None:
            inside = self._raster_walls.in_free_cell(points_xy)
        else:
            inside = shapely.contains_xy(self.free_region, points_xy[:, 0], points_xy[:, 1])
        if clearance_m > 0.0 and inside.any():
            inside[inside] = self.clearance(points_xy[inside]) >= clearance_m
        return inside

    def occupancy_raster(self, resolution_m: float) -> tuple[np.ndarray, np.ndarray]:
        """(occupied bool (H, W), origin_xy). A cell is a wall if any part of a wall is in it."""
        key = float(resolution_m)
        if key not in self._raster_cache:
            if self.raster is not None:
                self._raster_cache[key] = _resample_any(self.raster, key)
            else:
                self._raster_cache[key] = self._rasterise_polygons(key)
        occupied, origin = self._raster_cache[key]
        return occupied.copy(), origin.copy()

    def _rasterise_polygons(self, res: float) -> tuple[np.ndarray, np.ndarray]:
        xmin, ymin, xmax, ymax = self.bounds
        origin = np.array([np.floor(xmin / res) - 1, np.floor(ymin / res) - 1]) * res
        W = int(np.ceil((xmax - origin[0]) / res)) + 1
        H = int(np.ceil((ymax - origin[1]) / res)) + 1
        xs = origin[0] + (np.arange(W) + 0.5) * res
        ys = origin[1] + (np.arange(H) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        free = shapely.contains_xy(self.free_region, gx.ravel(), gy.ravel()).reshape(H, W)
        walls = rasterise_segments(self.segments_xy, origin, res, (H, W))
        return ~free | walls, origin


def _resample_any(raster: NativeRaster, res: float) -> tuple[np.ndarray, np.ndarray]:
    """Resample a native grid: coarser cells are walls if ANY source cell is (DESIGN.md)."""
    src = raster.occupied
    if np.isclose(res, raster.resolution_m):
        return src.copy(), raster.origin_xy.copy()
    H_src, W_src = src.shape
    width_m, height_m = W_src * raster.resolution_m, H_src * raster.resolution_m
    W, H = int(np.ceil(width_m / res - 1e-9)), int(np.ceil(height_m / res - 1e-9))
    if res > raster.resolution_m:
        ii, jj = np.nonzero(src)
        ti = np.minimum(((ii + 0.5) * raster.resolution_m / res).astype(int), H - 1)
        tj = np.minimum(((jj + 0.5) * raster.resolution_m / res).astype(int), W - 1)
        out = np.zeros((H, W), dtype=bool)
        out[ti, tj] = True  # any occupied source pixel marks its target cell
        # a source pixel straddling a target border marks both neighbours
        lo_i = np.floor(ii * raster.resolution_m / res + 1e-9).astype(int)
        lo_j = np.floor(jj * raster.resolution_m / res + 1e-9).astype(int)
        out[np.clip(lo_i, 0, H - 1), np.clip(lo_j, 0, W - 1)] = True
        hi_i = np.ceil((ii + 1) * raster.resolution_m / res - 1e-9).astype(int) - 1
        hi_j = np.ceil((jj + 1) * raster.resolution_m / res - 1e-9).astype(int) - 1
        out[np.clip(hi_i, 0, H - 1), np.clip(hi_j, 0, W - 1)] = True
    else:
        # finer: each target cell takes the source pixel containing its centre
        si = np.minimum(((np.arange(H) + 0.5) * res / raster.resolution_m).astype(int), H_src - 1)
        sj = np.minimum(((np.arange(W) + 0.5) * res / raster.resolution_m).astype(int), W_src - 1)
        out = src[np.ix_(si, sj)]
    # partial target cells past the image edge lie outside the map: walls
    if H * res > height_m + 1e-9:
        out[-1, :] = True
    if W * res > width_m + 1e-9:
        out[:, -1] = True
    return out, raster.origin_xy.copy()
