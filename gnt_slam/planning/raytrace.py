"""Vectorised ray tracing of keyframe scans into hit / pass counts on a fixed cell lattice."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gnt_slam.geometry import polar_to_xy, sample_segments, transform_points
from gnt_slam.slam.base import Keyframe

if TYPE_CHECKING:
    from gnt_slam.config import PlanningConfig

_KEYFRAMES_PER_BATCH = 24  # bounds the memory of the sample arrays (~181 beams x 160 samples)


def keyframe_bounds(keyframes: Sequence[Keyframe], max_range_m: float) -> tuple[np.ndarray, ...]:
    """Map-frame box [lo_xy, hi_xy] covering every keyframe's beams and points (plus a cell)."""
    if not keyframes:
        return np.array([-max_range_m, -max_range_m]), np.array([max_range_m, max_range_m])
    origins, dirs, lengths = _beam_geometry(keyframes, max_range_m, 0.0)
    ends = [origins + dirs * lengths[:, None], np.array([kf.T_map_robot[:2] for kf in keyframes])]
    ends += [transform_points(kf.T_map_robot, kf.points_robot_xy) for kf in keyframes]
    xy = np.concatenate(ends)
    return xy.min(axis=0) - 0.5, xy.max(axis=0) + 0.5


def lattice_extent(
    lo_xy: np.ndarray, hi_xy: np.ndarray, resolution_m: float, chunk_cells: int
) -> tuple[np.ndarray, tuple[int, int]]:
    """Origin and (H, W) of the smallest chunk-aligned grid holding [lo, hi]; chunks sit on a
    global lattice so grids of different extents align exactly."""
    chunk_m = chunk_cells * resolution_m
    lo_chunk = np.floor(np.asarray(lo_xy) / chunk_m)
    hi_chunk = np.ceil(np.asarray(hi_xy) / chunk_m)
    n_cols, n_rows = ((hi_chunk - lo_chunk) * chunk_cells).astype(int)
    return lo_chunk * chunk_m, (int(n_rows), int(n_cols))


def _beam_geometry(keyframes: Sequence[Keyframe], max_range_m: float, resolution_m: float):
    """Per beam: map-frame origin, unit direction and free length [m] (hits stop one cell
    short of the return so the wall cell is not cleared by its own beam)."""
    origins, dirs, lengths = [], [], []
    for kf in keyframes:
        if kf.scan is not None:
            ranges_m = np.asarray(kf.scan.ranges_m, dtype=float)
            angles_rad = np.asarray(kf.scan.angles_rad, dtype=float) + kf.T_map_robot[2]
            no_return = np.isfinite(ranges_m) & (ranges_m >= kf.scan.max_range_m - 1e-6)
            no_return |= np.isposinf(ranges_m)
            hit = np.isfinite(ranges_m) & (ranges_m > 0.0) & ~no_return
            length_m = np.where(no_return, max_range_m,
                                np.minimum(ranges_m, max_range_m) - resolution_m)
            keep = hit | no_return  # NaN (dropped) beams clear nothing
        else:  # no raw scan kept: trace towards the points only
            rel = np.asarray(kf.points_robot_xy, dtype=float).reshape(-1, 2)
            angles_rad = np.arctan2(rel[:, 1], rel[:, 0]) + kf.T_map_robot[2]
            length_m = np.minimum(np.hypot(rel[:, 0], rel[:, 1]), max_range_m) - resolution_m
            keep = np.ones(len(rel), dtype=bool)
        keep &= length_m > 0.0
        n = int(keep.sum())
        origins.append(np.broadcast_to(kf.T_map_robot[:2], (n, 2)))
        dirs.append(np.column_stack([np.cos(angles_rad[keep]), np.sin(angles_rad[keep])]))
        lengths.append(length_m[keep])
    if not origins:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
    return np.concatenate(origins), np.concatenate(dirs), np.concatenate(lengths)


def _flat_cells(points_xy: np.ndarray, origin_xy: np.ndarray, resolution_m: float,
                shape: tuple[int, int]) -> np.ndarray:
    """Flat cell indices of the in-bounds points."""
    col_row = np.floor((points_xy - origin_xy) / resolution_m).astype(np.int64)
    h, w = shape
    inside = (col_row[:, 0] >= 0) & (col_row[:, 0] < w) & (col_row[:, 1] >= 0) & (
        col_row[:, 1] < h
    )
    return col_row[inside, 1] * w + col_row[inside, 0]


def _sampled_cells(origins_xy, dirs_xy, lengths_m, step_m, origin_xy, resolution_m, shape):
    """Flat indices of the cells under samples every step_m along every beam (float32 in cell
    units: this is the hot loop of the grid)."""
    n_samples = np.floor(lengths_m / step_m).astype(np.int64) + 1
    first = np.repeat(np.cumsum(n_samples) - n_samples, n_samples)
    t_cells = ((np.arange(first.size) - first) * (step_m / resolution_m)).astype(np.float32)
    h, w = shape
    cells = []
    for axis, limit in ((0, w), (1, h)):
        start = ((origins_xy[:, axis] - origin_xy[axis]) / resolution_m).astype(np.float32)
        c = np.repeat(start, n_samples) + t_cells * np.repeat(
            dirs_xy[:, axis].astype(np.float32), n_samples)
        cells.append(np.clip(c, 0, limit - 1).astype(np.int32))  # extent covers every beam
    return cells[1].astype(np.int64) * w + cells[0]


@dataclass(frozen=True)
class SurfaceJoin:
    """When two consecutive returns of a scan lie on one surface: the adaptive breakpoint
    detector of Borges & Aldon ("Line extraction in 2D range images for mobile robotics",
    J. Intell. Robot. Syst. 40(3), 2004) puts them at most
    ``D_max = r_prev sin(dphi) / sin(lambda - dphi) + 3 sigma_r`` apart, the distance between
    them on a wall seen at the worst incidence ``lambda`` plus the range noise; and the pairs
    before and after are on it too, in the same direction within the noise
    (:func:`surface_samples_xy`)."""

    max_incidence_rad: float  # lambda: a wall seen more grazing than this may break
    range_sigma_m: float  # sigma_r, the laser's range noise std


def surface_join(planning_config: PlanningConfig, range_sigma_m: float) -> SurfaceJoin | None:
    """The planning configuration's join (None: off), with the laser's range noise."""
    lam_deg = planning_config.surface_max_incidence_deg
    return SurfaceJoin(math.radians(lam_deg), range_sigma_m) if lam_deg > 0.0 else None


def surface_samples_xy(kf: Keyframe, max_range_m: float, join: SurfaceJoin,
                       spacing_m: float) -> np.ndarray:
    """(M, 2) map-frame samples of the wall between consecutive returns of the keyframe's raw
    scan that :class:`SurfaceJoin` puts on one surface. A wall seen at a grazing angle is
    sampled a metre apart at 8 m; without the wall between its returns the grid has holes in
    it that no beam looked through, and the unknown behind the wall joins the space in front
    of it -- a frontier along the wall, and a gain counting the building's never-observable
    outside (issue 12: g4s_y2 seed 2). A beam that saw through an opening breaks the surface
    (its return lies far behind the wall), and a wall drawn across an opening no beam looked
    through is cleared by the beams that pass it later (the counts: occupied only while hits
    are a share of the observations). Off by default (``planning.surface_max_incidence_deg``;
    README, "A wall between its returns")."""
    scan = kf.scan
    if scan is None or len(scan.ranges_m) < 2:
        return np.zeros((0, 2))
    ranges_m = np.asarray(scan.ranges_m, dtype=float)
    angles_rad = np.asarray(scan.angles_rad, dtype=float)
    with np.errstate(invalid="ignore"):
        valid = scan.valid_mask() & (ranges_m <= max_range_m)
    points = polar_to_xy(np.where(valid, ranges_m, 0.0), angles_rad)
    points[:, 0] += scan.laser_offset_x_m
    chord = np.diff(points, axis=0)  # pair k: returns k and k + 1
    apart_m = np.hypot(chord[:, 0], chord[:, 1])
    dphi = np.abs(np.diff(angles_rad))
    lam, sigma_m = join.max_incidence_rad, join.range_sigma_m
    with np.errstate(divide="ignore", invalid="ignore"):
        d_max = ranges_m[:-1] * np.sin(dphi) / np.sin(lam - dphi) + 3.0 * sigma_m
        on_one = valid[:-1] & valid[1:] & (dphi < lam) & (apart_m <= d_max)
        # ... and the pair runs on in the direction of its neighbours: across a depth step
        # (a notch's near edge in front of its back wall) the chord turns, on a wall it does
        # not, within the direction noise of two chords, atan(3 sqrt(2) sigma / length)
        slack = np.arctan(3.0 * math.sqrt(2.0) * sigma_m / np.maximum(apart_m, 1e-9))
    turn = np.abs(np.arctan2(chord[:-1, 0] * chord[1:, 1] - chord[:-1, 1] * chord[1:, 0],
                             (chord[:-1] * chord[1:]).sum(axis=1)))
    straight = turn <= slack[:-1] + slack[1:]  # pairs k and k + 1 run on
    k = np.arange(1, len(chord) - 1)
    join_k = (on_one[k] & on_one[k - 1] & on_one[k + 1] & straight[k - 1] & straight[k]
              & (apart_m[k] > spacing_m))
    i = k[join_k]
    if not len(i):
        return np.zeros((0, 2))
    samples = sample_segments(points[i], points[i + 1], spacing_m)
    return transform_points(kf.T_map_robot, samples)


def accumulate_counts(
    hits: np.ndarray,
    passes: np.ndarray,
    origin_xy: np.ndarray,
    resolution_m: float,
    keyframes: Sequence[Keyframe],
    max_range_m: float,
    ray_step_cells: float,
    sign: int = 1,
    join: SurfaceJoin | None = None,
) -> None:
    """Add (sign 1) or take away (sign -1) the keyframes' beam passes and point hits to or from
    the (caller-owned) count arrays; with ``join`` also a hit in each cell of the wall between
    consecutive returns on one surface (:func:`surface_samples_xy`), once per keyframe."""
    shape = hits.shape
    n_cells = hits.size
    for start in range(0, len(keyframes), _KEYFRAMES_PER_BATCH):
        batch = keyframes[start:start + _KEYFRAMES_PER_BATCH]
        origins, dirs, lengths = _beam_geometry(batch, max_range_m, resolution_m)
        cells = _sampled_cells(origins, dirs, lengths, ray_step_cells * resolution_m,
                               origin_xy, resolution_m, shape)
        passes += sign * np.bincount(cells, minlength=n_cells).reshape(shape).astype(np.int32)
        points = [transform_points(kf.T_map_robot, kf.points_robot_xy) for kf in batch]
        points_xy = np.concatenate(points) if points else np.zeros((0, 2))
        if len(points_xy):
            ranges = np.concatenate([np.hypot(*np.asarray(kf.points_robot_xy).reshape(-1, 2).T)
                                     for kf in batch])
            points_xy = points_xy[ranges <= max_range_m]
        cells = _flat_cells(points_xy, origin_xy, resolution_m, shape)
        hits += sign * np.bincount(cells, minlength=n_cells).reshape(shape).astype(np.int32)
        if join is not None:
            hits += sign * _surface_hits(batch, origin_xy, resolution_m, shape, max_range_m,
                                         join)


def _surface_hits(keyframes: Sequence[Keyframe], origin_xy: np.ndarray, resolution_m: float,
                  shape: tuple[int, int], max_range_m: float, join: SurfaceJoin) -> np.ndarray:
    """int32 (H, W): per cell, the keyframes whose joined surfaces pass through it."""
    n_cells = shape[0] * shape[1]
    keys = [k * n_cells + _flat_cells(surface_samples_xy(kf, max_range_m, join,
                                                         0.5 * resolution_m),
                                      origin_xy, resolution_m, shape)
            for k, kf in enumerate(keyframes)]
    cells = np.unique(np.concatenate(keys)) % n_cells if keys else np.zeros(0, np.int64)
    return np.bincount(cells, minlength=n_cells).reshape(shape).astype(np.int32)


def mark_driven(driven: np.ndarray, origin_xy: np.ndarray, resolution_m: float,
                poses_xy: np.ndarray, max_gap_m: float, breaks: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray] | None:
    """Set in the (caller-owned) bool ``driven`` the cells under the robot's centre along its
    keyframe poses (K, 2), in order: each pose, and the straight step to the next one where
    the two are at most ``max_gap_m`` apart and ``breaks`` (K - 1, optional) is False (between
    keyframes the robot drove about straight; across a longer gap -- dropped scans, a
    relocalisation -- its way is not known). Samples every half cell, so the cells of a step
    are 8-connected. Returns the map-frame box [lo_xy, hi_xy] of what was drawn (None:
    nothing)."""
    poses_xy = np.asarray(poses_xy, dtype=float).reshape(-1, 2)
    if not len(poses_xy):
        return None
    keep = np.hypot(*np.diff(poses_xy, axis=0).T) <= max_gap_m
    if breaks is not None:
        keep &= ~breaks
    along_xy = sample_segments(poses_xy[:-1][keep], poses_xy[1:][keep], 0.5 * resolution_m)
    samples_xy = np.concatenate([poses_xy, along_xy])
    driven.reshape(-1)[_flat_cells(samples_xy, origin_xy, resolution_m, driven.shape)] = True
    return samples_xy.min(axis=0), samples_xy.max(axis=0)
