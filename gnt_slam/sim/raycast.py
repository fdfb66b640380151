"""Vectorised 2D raycasting: every beam against every (nearby) wall segment at once; and the
factory that picks grid marching for raster worlds (:func:`make_raycaster`).

Ray p + t d (|d| = 1, t >= 0) meets segment a + u e (0 <= u <= 1) where
    t = (a - p) x e / (d x e),   u = (a - p) x d / (d x e)       (2D cross product x)
and the range of a beam is the smallest such t, or max range when there is none.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from gnt_slam.sim.grid_raycast import GridRaycaster
from gnt_slam.world.model import World

_CHUNK = 2_000_000  # beams x segments evaluated at once
_PARALLEL_EPS = 1e-12


def nearby_segments(origin_xy: np.ndarray, segments_xy: np.ndarray, radius_m: float) -> np.ndarray:
    """Segments with any point within radius_m of origin (the others cannot be hit)."""
    a, e = segments_xy[:, :2] - origin_xy, segments_xy[:, 2:] - segments_xy[:, :2]
    # closest point of each segment to the origin: a + u e, u = clamp(-<a, e> / |e|^2, 0, 1)
    e_sq = np.maximum(np.einsum("ij,ij->i", e, e), 1e-300)
    u = np.clip(-np.einsum("ij,ij->i", a, e) / e_sq, 0.0, 1.0)
    closest = a + u[:, None] * e
    return segments_xy[np.einsum("ij,ij->i", closest, closest) <= radius_m**2]


def raycast(
    origin_xy: np.ndarray, angles_world_rad: np.ndarray, segments_xy: np.ndarray, max_range_m: float
) -> np.ndarray:
    """(N,) exact noise-free ranges along world-frame bearings, capped at max_range_m."""
    angles_world_rad = np.asarray(angles_world_rad, dtype=float)
    ranges = np.full(angles_world_rad.shape, float(max_range_m))
    segments = nearby_segments(np.asarray(origin_xy, dtype=float), segments_xy, max_range_m)
    if len(segments) == 0:
        return ranges
    a = segments[:, :2] - origin_xy  # (M, 2): a - p
    e = segments[:, 2:] - segments[:, :2]  # (M, 2)
    a_cross_e = a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]  # (M,)
    dx, dy = np.cos(angles_world_rad), np.sin(angles_world_rad)
    step = max(1, _CHUNK // len(segments))
    for k in range(0, len(dx), step):
        cx, cy = dx[k : k + step, None], dy[k : k + step, None]
        denom = cx * e[:, 1] - cy * e[:, 0]  # d x e, (n, M)
        a_cross_d = a[:, 0] * cy - a[:, 1] * cx  # (a - p) x d
        with np.errstate(divide="ignore", invalid="ignore"):
            t = a_cross_e / denom
            u = a_cross_d / denom
        hit = (np.abs(denom) > _PARALLEL_EPS) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        t = np.where(hit, t, np.inf).min(axis=1)
        ranges[k : k + step] = np.minimum(t, max_range_m)
    return ranges


class Raycaster(Protocol):
    def cast(
        self, origin_xy: np.ndarray, angles_world_rad: np.ndarray, max_range_m: float
    ) -> np.ndarray:
        """(N,) exact noise-free ranges [m] along world-frame bearings, capped at max range."""
        ...


class SegmentRaycaster:
    """A polygon world's walls as segments (:func:`raycast`)."""

    def __init__(self, segments_xy: np.ndarray):
        self.segments_xy = segments_xy

    def cast(self, origin_xy, angles_world_rad, max_range_m) -> np.ndarray:
        return raycast(origin_xy, angles_world_rad, self.segments_xy, max_range_m)


def make_raycaster(world: World) -> Raycaster:
    """A raster world marches its own grid (:mod:`gnt_slam.sim.grid_raycast`): the segments of a
    floor-plan bitmap number in the thousands. A polygon world intersects its few segments."""
    if world.raster is not None:
        r = world.raster
        return GridRaycaster(r.occupied, r.origin_xy, r.resolution_m)
    return SegmentRaycaster(world.segments_xy)
