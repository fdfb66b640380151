"""Vectorised 2D raycasting: every beam against every (nearby) wall segment at once; and the
factory that picks grid marching for raster worlds (:func:`make_raycaster`).

Ray p + t d (|d| = 1, t >= 0) meets segment a + u e (0 <= u <= 1) where
    t = (a - p) x e / (d x e),   u = (a - p) x d / (d x e)       (2D cross product x)
and the range of a beam is the smallest such t, or max range when there is none.

A segment can only meet the beams whose bearings lie in the angle it subtends seen from the
origin, so only those (beam, segment) pairs are evaluated: the bearings are sorted once and
each segment's beams found by binary search (the sweep over angles of visibility algorithms,
e.g. Asano et al., "Visibility of disjoint polygons", Algorithmica 1986). A far wall subtends a
few beams, so the work is nearer the number of beams than beams x segments; the pairs that
are kept get the same arithmetic as before, so the ranges are the same to the bit.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from gnt_slam.sim.grid_raycast import GridRaycaster
from gnt_slam.world.model import World

_CHUNK = 2_000_000  # (beam, segment) pairs evaluated at once
_PARALLEL_EPS = 1e-12
_ANGLE_MARGIN_RAD = 1e-6  # a beam this close to a segment's angle is paired with it
_NEAR_M = 1e-3  # a segment whose line passes this close to the origin meets every beam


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
    origin_xy = np.asarray(origin_xy, dtype=float)
    ranges = np.full(angles_world_rad.shape, float(max_range_m))
    segments = nearby_segments(origin_xy, segments_xy, max_range_m)
    if len(segments) == 0 or angles_world_rad.size == 0:
        return ranges
    a = segments[:, :2] - origin_xy  # (M, 2): a - p
    e = segments[:, 2:] - segments[:, :2]  # (M, 2)
    a_cross_e = a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]  # (M,)
    bearings = angles_world_rad.ravel()
    dx, dy = np.cos(bearings), np.sin(bearings)
    beam, seg = _candidate_pairs(bearings, a, a + e)
    flat = ranges.reshape(-1)
    for k in range(0, len(beam), _CHUNK):
        b, m = beam[k:k + _CHUNK], seg[k:k + _CHUNK]
        cx, cy = dx[b], dy[b]
        denom = cx * e[m, 1] - cy * e[m, 0]  # d x e
        a_cross_d = a[m, 0] * cy - a[m, 1] * cx  # (a - p) x d
        with np.errstate(divide="ignore", invalid="ignore"):
            t = a_cross_e[m] / denom
            u = a_cross_d / denom
        hit = (np.abs(denom) > _PARALLEL_EPS) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        np.minimum.at(flat, b[hit], t[hit])  # ranges start at max range: they stay <= it
    return ranges


def _candidate_pairs(angles_rad: np.ndarray, start_xy: np.ndarray, end_xy: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(beam index, segment index) of every beam whose bearing lies within the angle the
    segment (end points relative to the origin) subtends, widened by ``_ANGLE_MARGIN_RAD``;
    a segment that passes within ``_NEAR_M`` of the origin is paired with every beam."""
    n = len(angles_rad)
    wrapped = np.mod(angles_rad, 2.0 * np.pi)
    order = np.argsort(wrapped, kind="stable")
    sorted_rad = wrapped[order]
    th_a = np.arctan2(start_xy[:, 1], start_xy[:, 0])
    span = np.mod(np.arctan2(end_xy[:, 1], end_xy[:, 0]) - th_a + np.pi, 2.0 * np.pi) - np.pi
    lo = np.mod(th_a + np.minimum(span, 0.0) - _ANGLE_MARGIN_RAD, 2.0 * np.pi)  # [0, 2 pi)
    width = np.abs(span) + 2.0 * _ANGLE_MARGIN_RAD
    e = end_xy - start_xy
    cross = np.abs(start_xy[:, 0] * e[:, 1] - start_xy[:, 1] * e[:, 0])
    near = cross <= _NEAR_M * np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-300)  # line distance
    width[near] = 2.0 * np.pi  # (then every beam: the subtended angle is ill-conditioned)
    hi = lo + width
    # beams in [lo, min(hi, 2 pi)) and, past the wrap, in [0, hi - 2 pi)
    first = np.searchsorted(sorted_rad, lo, side="left")
    last = np.searchsorted(sorted_rad, np.minimum(hi, 2.0 * np.pi), side="right")
    wrap_last = np.where(hi > 2.0 * np.pi,
                         np.searchsorted(sorted_rad, hi - 2.0 * np.pi, side="right"), 0)
    full = width >= 2.0 * np.pi
    first[full], last[full], wrap_last[full] = 0, n, 0
    seg_idx = np.arange(len(lo))
    starts = np.concatenate([first, np.zeros_like(first)])
    counts = np.concatenate([np.maximum(last - first, 0), np.minimum(wrap_last, first)])
    owners = np.concatenate([seg_idx, seg_idx])
    total = int(counts.sum())
    offsets = np.repeat(starts - (np.cumsum(counts) - counts), counts) + np.arange(total)
    return order[offsets], np.repeat(owners, counts)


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
