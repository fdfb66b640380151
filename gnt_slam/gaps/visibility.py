"""Map-based gap sensor: the visibility function rho(theta) and its discontinuities (paper IV-A).

rho(theta) is the minimum range of the map points in each angular bin of width theta_d over
[0, 2*pi), bearings measured anticlockwise from the robot's heading, or r_max where no point
falls. Its cyclic finite difference d rho[i] = rho[i+1] - rho[i] is thresholded at T; each
crossing is a gap whose *tangent point* is the map point that gave the near side's minimum.

Sides, in words. The near surface casts a shadow away from the robot, and the shadow lies
on the near surface's side of the tangent ray (the rays on the far side pass the tangent point
and see far). Stand on the robot and sweep the bearing anticlockwise (a left turn)::

    near-to-far (rho jumps up):   near surface clockwise of the tangent ray, far space
                                  anticlockwise; the occluded region lies to the RIGHT -> R.
    far-to-near (rho jumps down): far space clockwise, near surface anticlockwise of the
                                  tangent ray; the occluded region lies to the LEFT -> L.

E.g. driving up a corridor towards a corner where it turns left: the inner corner is ahead on
the left; rays just right of it see through into the side corridor (far), rays just left of it
hit the near wall. Anticlockwise that is far-to-near, a gap with side L, and the unseen side
corridor does lie to the left of the corner.

Three practical refinements (the first two in the config): short runs of empty bins between
hits (holes in a sparse map, not unseen space) are filled with the larger neighbouring range,
so a hole never creates a pair of gaps; and a jump whose chord between the near and far points
is bridged by map points (a wall seen at a grazing angle, where consecutive bins legitimately
differ by more than T) is no discontinuity of the surface and so no gap; and a run of
same-direction jumps in adjacent bins (that wall sampled sparsely) counts once, at its far end.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from gnt_slam.config import GapConfig
from gnt_slam.gaps.types import GapDetection, Side
from gnt_slam.slam.point_map import PointMap

log = logging.getLogger(__name__)

_BRIDGE_FRACTIONS = np.array([0.2, 0.35, 0.5, 0.65, 0.8])  # chord samples of the continuity test


@dataclass(frozen=True)
class Visibility:
    """rho(theta) of one pose: bins anticlockwise from the robot heading."""

    rho_m: np.ndarray  # (n_bins,) minimum range per bin, r_max where empty (holes filled)
    point_index: np.ndarray  # (n_bins,) index of the map point giving the minimum, -1 if none
    bin_width_rad: float
    r_max_m: float

    @property
    def bin_centres_rad(self) -> np.ndarray:
        """Robot-frame bearing of each bin centre."""
        return (np.arange(len(self.rho_m)) + 0.5) * self.bin_width_rad


def visibility(
    T_map_robot: np.ndarray,
    points_map_xy: np.ndarray,
    theta_d_rad: float,
    r_max_m: float,
    min_range_m: float,
    hole_fill_bins: int = 0,
    hole_max_chord_m: float = 0.0,
    point_radius_m: float = 0.0,
) -> Visibility:
    """rho(theta) from the map points (vectorised: one pass of np.minimum.at over the points).

    Each point stands for a small surface patch, a disc of ``point_radius_m``: it blocks every
    bin its disc subtends, +-atan(radius / range). Near the robot the bins are narrower than the
    map's point spacing, and without this the bins between the points of a near wall would see
    through it to points mapped behind it from elsewhere.
    """
    n_bins = max(int(round(2.0 * np.pi / theta_d_rad)), 3)
    width_rad = 2.0 * np.pi / n_bins
    rel_xy = points_map_xy - T_map_robot[:2]
    range_m = np.hypot(rel_xy[:, 0], rel_xy[:, 1])
    idx = np.flatnonzero((range_m > min_range_m) & (range_m < r_max_m))
    phi_rad = (np.arctan2(rel_xy[idx, 1], rel_xy[idx, 0]) - T_map_robot[2]) % (2.0 * np.pi)
    half_rad = np.arctan2(point_radius_m, range_m[idx])
    lo = np.floor((phi_rad - half_rad) / width_rad).astype(np.int64)
    span = np.clip(np.floor((phi_rad + half_rad) / width_rad).astype(np.int64) - lo + 1, 1,
                   n_bins // 2)
    owner = np.repeat(np.arange(len(idx)), span)  # one entry per (point, covered bin)
    offset = np.arange(len(owner)) - np.repeat(np.cumsum(span) - span, span)
    bins = (lo[owner] + offset) % n_bins
    r_entry = range_m[idx][owner]
    rho_m = np.full(n_bins, float(r_max_m))
    np.minimum.at(rho_m, bins, r_entry)  # rho(theta) = min range in the bin
    is_min = r_entry == rho_m[bins]
    point_index = np.full(n_bins, -1, dtype=np.int64)
    point_index[bins[is_min]] = idx[owner[is_min]]
    if hole_fill_bins > 0 or hole_max_chord_m > 0.0:
        rho_m = _fill_holes(rho_m, point_index, points_map_xy, hole_fill_bins, hole_max_chord_m)
    return Visibility(rho_m, point_index, width_rad, float(r_max_m))


def _fill_holes(rho_m, point_index, points_xy, max_len: int, max_chord_m: float) -> np.ndarray:
    """Fill cyclic runs of empty bins bounded by hits on both sides, when the run is at most
    ``max_len`` bins or the two bounding points are closer than ``max_chord_m`` (one surface
    sampled more coarsely than the bins near the robot), with the larger bounding range (so the
    near side of any remaining jump is always a real point)."""
    n = len(rho_m)
    hit = point_index >= 0
    hit_pos = np.flatnonzero(hit)
    if len(hit_pos) == 0 or len(hit_pos) == n:
        return rho_m
    pos = np.arange(n)
    prev = hit_pos[np.searchsorted(hit_pos, pos, side="right") - 1]  # index -1 wraps cyclically
    nxt = hit_pos[np.searchsorted(hit_pos, pos, side="left") % len(hit_pos)]
    run_len = (nxt - prev - 1) % n
    chord_m = np.linalg.norm(points_xy[point_index[prev]] - points_xy[point_index[nxt]], axis=1)
    fill = ~hit & (prev != nxt) & ((run_len <= max_len) | (chord_m < max_chord_m))
    out = rho_m.copy()
    out[fill] = np.maximum(rho_m[prev[fill]], rho_m[nxt[fill]])
    return out


def _collapse_slopes(cand: np.ndarray, d_rho: np.ndarray, n: int) -> np.ndarray:
    """A run of crossings in adjacent bins jumping the same way is one sloping surface (a wall
    sampled sparsely at a grazing angle), not a staircase of occluders: keep one crossing per
    run, the one whose near side is farthest (the surface's visible end). Rising runs keep
    their last crossing, falling runs their first."""
    if len(cand) == 0:
        return cand
    up = d_rho[cand] > 0.0
    continues = ((np.roll(cand, 1) + 1) % n == cand) & (np.roll(up, 1) == up)  # from previous
    ends = ~np.roll(continues, -1)
    return cand[np.where(up, ends, ~continues)]


class GapDetector:
    """``GapDetector(config.gaps, robot_radius_m).detect(T_map_robot, point_map)``."""

    def __init__(self, config: GapConfig, robot_radius_m: float):
        self.config = config
        self.min_range_m = float(robot_radius_m)  # map points inside the robot body are ignored
        self.clearance_m = max(config.min_clearance_m, 2.0 * robot_radius_m)
        self.last_visibility: Visibility | None = None

    def detect(self, T_map_robot: np.ndarray, point_map: PointMap) -> list[GapDetection]:
        """Gaps of rho(theta) at this pose, in anticlockwise bearing order from the heading."""
        cfg = self.config
        T_map_robot = np.asarray(T_map_robot, dtype=float)
        # only the map within the sensor's reach (a point's disc may reach into range)
        points_xy = point_map.near(T_map_robot[:2], cfg.r_max_m + cfg.point_radius_m)
        vis = visibility(
            T_map_robot, points_xy, cfg.theta_d_rad, cfg.r_max_m, self.min_range_m,
            cfg.hole_fill_bins, cfg.hole_max_chord_m, cfg.point_radius_m,
        )
        self.last_visibility = vis
        n = len(vis.rho_m)
        d_rho = np.roll(vis.rho_m, -1) - vis.rho_m  # d rho[i] = rho[i+1] - rho[i], cyclic
        cand = _collapse_slopes(np.flatnonzero(np.abs(d_rho) > cfg.threshold_T_m), d_rho, n)
        up = d_rho[cand] > 0.0  # near-to-far anticlockwise -> R, far-to-near -> L
        near_bin = np.where(up, cand, (cand + 1) % n)
        far_bin = np.where(up, (cand + 1) % n, cand)
        ok = vis.point_index[near_bin] >= 0
        up, near_bin, far_bin = up[ok], near_bin[ok], far_bin[ok]
        if len(near_bin) == 0:
            return []
        tangent_xy = points_xy[vis.point_index[near_bin]]
        far_xy = self._far_points(T_map_robot, points_xy, vis, far_bin)
        keep = ~self._bridged(point_map, tangent_xy, far_xy)
        up, near_bin, tangent_xy, far_xy = up[keep], near_bin[keep], tangent_xy[keep], far_xy[keep]
        if len(near_bin) == 0:
            return []
        width_m = self._opening_width(points_xy, vis, near_bin, np.where(up, 1, -1), tangent_xy)
        return self._detections(T_map_robot, up, tangent_xy, far_xy, width_m, vis, near_bin)

    @staticmethod
    def _far_points(T_map_robot, points_xy, vis: Visibility, far_bin) -> np.ndarray:
        """The far side: the bin's nearest map point, else rho along the bin centre (unseen)."""
        bearing_rad = T_map_robot[2] + vis.bin_centres_rad[far_bin]
        virtual_xy = T_map_robot[:2] + vis.rho_m[far_bin, None] * np.column_stack(
            [np.cos(bearing_rad), np.sin(bearing_rad)]
        )
        pidx = vis.point_index[far_bin]
        return np.where((pidx >= 0)[:, None], points_xy[np.maximum(pidx, 0)], virtual_xy)

    def _bridged(self, point_map: PointMap, tangent_xy, far_xy) -> np.ndarray:
        """True where every sample of the chord near-far has a map point within the continuity
        radius: the surface continues (grazing wall), so the jump is not an occlusion."""
        samples_xy = tangent_xy[:, None, :] + _BRIDGE_FRACTIONS[None, :, None] * (
            far_xy - tangent_xy
        )[:, None, :]
        flat = samples_xy.reshape(-1, 2)
        r = self.config.continuity_radius_m
        tree = point_map.kdtree
        found = np.array(
            [tree.search_hybrid_vector_3d([x, y, 0.0], r, 1)[0] > 0 for x, y in flat], dtype=bool
        )
        return found.reshape(samples_xy.shape[:2]).all(axis=1)

    def _opening_width(self, points_xy, vis: Visibility, near_bin, step, tangent_xy) -> np.ndarray:
        """Free width of each opening: the distance from the tangent point to the nearest
        per-bin map point on the occluded side, over the bins a clearance circle around the
        tangent point can subtend (inf when that side is unseen)."""
        n = len(vis.rho_m)
        rho_near = vis.rho_m[near_bin]
        half_angle = np.arcsin(np.clip(self.clearance_m / rho_near.min(), 0.0, 1.0))
        n_sector = min(int(np.ceil(half_angle / vis.bin_width_rad)) + 1, n // 2)
        offsets = np.arange(1, n_sector + 1)
        bins = (near_bin[:, None] + step[:, None] * offsets[None, :]) % n
        pidx = vis.point_index[bins]
        dist = np.linalg.norm(points_xy[np.maximum(pidx, 0)] - tangent_xy[:, None, :], axis=2)
        return np.where(pidx >= 0, dist, np.inf).min(axis=1)

    def _detections(self, T_map_robot, up, tangent_xy, far_xy, width_m, vis, near_bin):
        rel_xy = tangent_xy - T_map_robot[:2]
        bearing_rad = np.arctan2(rel_xy[:, 1], rel_xy[:, 0])
        order = np.argsort((bearing_rad - T_map_robot[2]) % (2.0 * np.pi), kind="stable")
        depth_m = np.linalg.norm(far_xy - T_map_robot[:2], axis=1) - vis.rho_m[near_bin]
        return [
            GapDetection(
                tangent_xy=tangent_xy[i].copy(),
                bearing_rad=float(bearing_rad[i]),
                side=Side.R if up[i] else Side.L,
                depth_m=float(depth_m[i]),
                far_xy=far_xy[i].copy(),
                passable=bool(width_m[i] > self.clearance_m),
            )
            for i in order
        ]
