"""Loop closure that does not trust the drifted estimate: find, verify, agree.

For keyframe j (every ``search_every`` keyframes):
  1. describe: a Scan Context of the local map of the last keyframes (slam/scan_context.py);
  2. candidates: the keyframes older than ``exclude_recent`` that are nearest in ring key
     anywhere in the map or lie near the estimate, ranked by descriptor distance, at most
     ``max_candidates``, kept only if a correction within the drift window could bring them
     together: the window radius r_ij = window_base_m + g D_ij grows with D_ij,
     the length of the shortest chain of the graph between i and j (along the trajectory, or
     along it to an accepted closure, across, and along again), because the relative error of
     two poses grows with the odometry/ICP chain that links them, not with their index gap;
     the rate g = window_growth * s * alpha3 follows the odometry's own translational noise per
     metre, with the noise scale s estimated from the data (odometry_noise.py), so a robot with
     good odometry searches a small window and a log with poor odometry a wide one;
  3. verify: the correlative scan matcher (slam/correlative.py) over +-csm_window_xy_m and
     +-csm_window_theta_rad on the likelihood grid of the candidate's submap (keyframes
     i-w .. i+w), then point-to-plane ICP from that pose for the final estimate and its
     covariance from the data (slam/icp.py); accept on score, fitness, RMSE, overlap and a
     non-degenerate, unambiguous match (the second-best correlative peak farther than the
     ICP basin, ``correspondence_m``, must be worse than the best by the likelihood of at least
     ``csm_min_evidence_points`` query points, N (s1 - s2) >= n_min: in a symmetric corridor two
     places score alike and nothing tells them apart) whose correction of the estimate lies
     inside the drift window;
  4. agree: a verified closure is only handed to the graph when it is pairwise consistent with
     another verified closure (slam/consistency.py).
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from gnt_slam.config import IcpConfig, LoopClosureConfig
from gnt_slam.geometry import between, wrap_angle
from gnt_slam.slam.consistency import Closure, ConsistencyFilter
from gnt_slam.slam.correlative import LikelihoodGrid, match
from gnt_slam.slam.icp import IcpResult, overlap_fraction, planar_normals, register_planar
from gnt_slam.slam.point_map import voxel_downsample
from gnt_slam.slam.scan_context import PlaceIndex, PlaceMatch

log = logging.getLogger(__name__)

_GRID_CACHE_SIZE = 48  # likelihood grids of candidate submaps kept (a few MB each)


def csm_query_points(points_xy: np.ndarray, cfg: LoopClosureConfig) -> np.ndarray:
    """The points a correlative search scores: voxelised to ``csm_query_voxel_m``, then thinned
    by an even stride to at most ``csm_max_points``."""
    query_xy = voxel_downsample(points_xy, cfg.csm_query_voxel_m)
    return query_xy[::max(1, int(np.ceil(len(query_xy) / cfg.csm_max_points)))]


class LoopVerdict(StrEnum):
    VERIFIED = "verified"  # passed every check; waits for a consistent partner
    LOW_SCORE = "low_score"  # correlative score too low: not the same place
    LOW_FITNESS = "low_fitness"
    HIGH_RMSE = "high_rmse"
    LOW_OVERLAP = "low_overlap"
    DEGENERATE = "degenerate"  # a direction unobservable (symmetric corridor): never trusted
    AMBIGUOUS = "ambiguous"  # a second, distinct correlative peak nearly as good
    OUTSIDE_WINDOW = "outside_window"  # the correction is larger than the drift could be


@dataclass
class _TargetSubmap:
    """A candidate keyframe's submap (its frame): the correlative grid, the points, and their
    in-plane normals, computed only for candidates that reach ICP."""

    grid: LikelihoodGrid
    points_xy: np.ndarray
    normal_neighbours: int

    @cached_property
    def normals_xy(self) -> np.ndarray:
        return planar_normals(self.points_xy, self.normal_neighbours)

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.points_xy)


@dataclass
class LoopCheck:
    """Outcome of verifying candidate i (old) for keyframe j (current)."""

    i: int
    j: int
    verdict: LoopVerdict
    score: float
    result: IcpResult | None = None
    overlap: float = 0.0
    ambiguity: float = 0.0
    correction: np.ndarray | None = None  # T_i_j(estimate)^-1 T_i_j(match), (x, y, theta)
    radius_m: float = np.inf  # the drift window it was judged in


# submap(indices, frame) -> points of those keyframes in the frame of keyframe ``frame``
SubmapFn = Callable[[range, int], np.ndarray]


class LoopCloser:
    """Place index, candidate search, verification and the consistency filter."""

    def __init__(self, config: LoopClosureConfig, icp: IcpConfig):
        self.config, self.icp = config, icp
        self.places = PlaceIndex(config.descriptor_rings, config.descriptor_sectors,
                                 config.descriptor_radius_m)
        self.consistency = ConsistencyFilter(config)
        self.checks: list[LoopCheck] = []
        self._grids: OrderedDict[int, _TargetSubmap] = OrderedDict()

    # --- 1. describe ---------------------------------------------------------------------
    def describe(self, j: int, submap: SubmapFn) -> np.ndarray:
        """Descriptor of keyframe j from its local map (the last keyframes), stored in the
        index; called for every keyframe."""
        n = self.config.descriptor_keyframes
        desc = self.places.describe(submap(range(j - n + 1, j + 1), j))
        self.places.add(j, desc)
        return desc

    # --- 2. candidates -------------------------------------------------------------------
    def drift_radius_m(self, j: int, old: np.ndarray, travel_m: np.ndarray,
                       drift_rate: float) -> np.ndarray:
        """r_ij = window_base_m + drift_rate * D_ij for the old keyframes ``old`` (module
        docstring, step 2); D_ij is the chain length along the trajectory or via one accepted
        closure, whichever is shorter (vectorised over ``old`` and the closures)."""
        cfg = self.config
        t_i, t_j = travel_m[old], travel_m[j]
        chain_m = t_j - t_i
        acc = self.consistency.accepted
        if acc:
            ci = travel_m[np.array([c.i for c in acc])]
            cj = travel_m[np.array([c.j for c in acc])]
            via = np.minimum(np.abs(t_i[:, None] - ci) + np.abs(t_j - cj),
                             np.abs(t_i[:, None] - cj) + np.abs(t_j - ci))
            chain_m = np.minimum(chain_m, via.min(axis=1))
        return cfg.window_base_m + drift_rate * chain_m

    def candidates(self, j: int, desc: np.ndarray, poses_map: np.ndarray,
                   travel_m: np.ndarray, drift_rate: float) -> list[tuple[PlaceMatch, float]]:
        """(place match, drift radius r_ij) of the candidates worth verifying."""
        cfg = self.config
        n_old = j - cfg.exclude_recent
        if n_old <= 0:
            return []
        d_m = np.hypot(*(poses_map[:n_old, :2] - poses_map[j, :2]).T)
        radius_m = self.drift_radius_m(j, np.arange(n_old), travel_m, drift_rate)
        # the correlative window centres on the estimate or on keyframe i, so a correction
        # of at most r_ij is reachable only if d_ij - window <= r_ij
        reachable = d_m - cfg.csm_window_xy_m <= radius_m
        found = [m for m in self.places.query(desc, cfg.descriptor_neighbours, max_key=n_old - 1)
                 if reachable[m.key]]
        near = np.flatnonzero(reachable & (d_m <= radius_m))
        if len(near):  # the best few by descriptor among those near the estimate
            found += self.places.distance_to(desc, near, cfg.descriptor_neighbours)
        good = [m for m in found if m.distance <= cfg.max_descriptor_distance]
        # keyframes the estimate puts within window_base_m need no descriptor: being there is
        # the evidence (Cartographer's and Karto's search by distance), and from another
        # viewpoint clutter changes the descriptor of the same room; verification decides
        close = np.flatnonzero(reachable & (d_m <= cfg.window_base_m))
        if len(close):
            good += self.places.distance_to(desc, close, cfg.descriptor_neighbours)
        good.sort(key=lambda m: m.distance)
        picked: list[PlaceMatch] = []
        for m in good:  # one candidate per stretch of trajectory
            if all(abs(m.key - p.key) > cfg.submap_half_width for p in picked):
                picked.append(m)
            if len(picked) == cfg.max_candidates:
                break
        return [(m, float(radius_m[m.key])) for m in picked]

    # --- 3. verify -----------------------------------------------------------------------
    def verify(self, i: int, j: int, points_j_xy: np.ndarray, T_i_j_estimate: np.ndarray,
               place_yaw_rad: float, submap: SubmapFn, radius_m: float = np.inf) -> LoopCheck:
        """Correlative search then ICP of keyframe j's points on the submap of i; the
        correction of the estimate must stay within ``radius_m`` (the drift window)."""
        cfg = self.config
        target = self._grid(i, submap)
        grid, target_xy = target.grid, target.points_xy
        query_xy = csm_query_points(points_j_xy, cfg)
        # centre: the estimate if it is inside the window, else "at keyframe i"; yaw from the
        # estimate and, when it disagrees by more than the window, also from the descriptor
        xy = T_i_j_estimate[:2] if np.hypot(*T_i_j_estimate[:2]) <= cfg.csm_window_xy_m \
            else np.zeros(2)
        yaws = [float(T_i_j_estimate[2])]
        if abs(wrap_angle(place_yaw_rad - yaws[0])) > cfg.csm_window_theta_rad:
            yaws.append(place_yaw_rad)
        best = max((match(grid, query_xy, np.array([xy[0], xy[1], yaw]), cfg.csm_window_xy_m,
                          cfg.csm_window_theta_rad, cfg.csm_theta_step_rad, cfg.csm_min_score,
                          cfg.csm_max_blocks, exclusion_m=cfg.correspondence_m,
                          second_margin=cfg.csm_min_evidence_points / len(query_xy))
                    for yaw in yaws),
                   key=lambda m: m.score)
        if best.score < cfg.csm_min_score:
            return self._record(LoopCheck(i, j, LoopVerdict.LOW_SCORE, best.score))
        if (best.score - best.second_score) * len(query_xy) < cfg.csm_min_evidence_points:
            return self._record(LoopCheck(i, j, LoopVerdict.AMBIGUOUS, best.score,
                                          ambiguity=best.ambiguity))
        ic = self.icp
        result = register_planar(
            points_j_xy, target_xy, best.T_target_source,
            cfg.correspondence_m * 0.5 ** np.arange(cfg.icp_stages), ic.max_iterations,
            target_normals_xy=target.normals_xy, sigma_floor_m=ic.sigma_floor_m,
            covariance_inflation=ic.covariance_inflation,
            degeneracy_eigenvalue=ic.degeneracy_eigenvalue,
            degenerate_sigma_m=ic.degenerate_sigma_m)  # least squares: seeded by the correlative
        # search, and the fitness / RMSE gate below judges every pair
        overlap = overlap_fraction(points_j_xy, target_xy, result.T_target_source,
                                   cfg.overlap_radius_m, target.tree)
        verdict = self._verdict(result, overlap)
        correction_m = float(np.hypot(*(result.T_target_source[:2] - T_i_j_estimate[:2])))
        correction = between(T_i_j_estimate, result.T_target_source)
        correction[2] = wrap_angle(correction[2])
        if verdict is LoopVerdict.VERIFIED and correction_m > radius_m:
            verdict = LoopVerdict.OUTSIDE_WINDOW
        log.debug("loop %d-%d: %s score=%.2f amb=%.2f fit=%.2f rmse=%.3f ov=%.2f corr=%.2f/%.2f",
                  i, j, verdict, best.score, best.ambiguity, result.fitness, result.rmse_m,
                  overlap, correction_m, radius_m)
        return self._record(LoopCheck(i, j, verdict, best.score, result, overlap,
                                      best.ambiguity, correction, radius_m))

    def _verdict(self, result: IcpResult, overlap: float) -> LoopVerdict:
        cfg = self.config
        if result.fitness < cfg.min_fitness:
            return LoopVerdict.LOW_FITNESS
        if result.rmse_m > cfg.max_rmse_m:
            return LoopVerdict.HIGH_RMSE
        if overlap < cfg.min_overlap:
            return LoopVerdict.LOW_OVERLAP
        if result.degenerate:
            return LoopVerdict.DEGENERATE
        return LoopVerdict.VERIFIED

    def _record(self, check: LoopCheck) -> LoopCheck:
        self.checks.append(check)
        return check

    def _grid(self, i: int, submap: SubmapFn) -> _TargetSubmap:
        if i in self._grids:
            self._grids.move_to_end(i)
            return self._grids[i]
        cfg = self.config
        w = cfg.submap_half_width
        pts = submap(range(i - w, i + w + 1), i)
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= cfg.submap_radius_m]
        if len(pts) == 0:
            pts = np.zeros((1, 2))
        grid = LikelihoodGrid.from_points(pts, cfg.csm_resolution_m, cfg.csm_sigma_m,
                                          cfg.csm_coarse_cells, cfg.csm_window_xy_m)
        self._grids[i] = _TargetSubmap(grid, pts, self.icp.normal_neighbours)
        if len(self._grids) > _GRID_CACHE_SIZE:
            self._grids.popitem(last=False)
        return self._grids[i]

    # --- the whole step ------------------------------------------------------------------
    def search(self, j: int, points_j_xy: np.ndarray, poses_map: np.ndarray,
               travel_m: np.ndarray, submap: SubmapFn, drift_rate: float) -> list[Closure]:
        """Steps 1-4 for keyframe j; returns the closures accepted now. ``drift_rate``: the
        window's growth per metre of chain [m/m] (module docstring, step 2)."""
        desc = self.describe(j, submap)
        if j % self.config.search_every:
            return []
        accepted: list[Closure] = []
        cands = self.candidates(j, desc, poses_map, travel_m, drift_rate)
        if cands and self.config.query_keyframes > 1:  # the query: a local map of the last
            n = self.config.query_keyframes  # keyframes in j's frame (a short, accurate chain)
            points_j_xy = voxel_downsample(submap(range(j - n + 1, j + 1), j),
                                           self.config.query_voxel_m)
        for cand, radius_m in cands:
            i = cand.key
            check = self.verify(i, j, points_j_xy, between(poses_map[i], poses_map[j]),
                                cand.yaw_rad, submap, radius_m)
            if check.verdict is not LoopVerdict.VERIFIED:
                continue
            closure = Closure(i, j, check.result.T_target_source, check.result.covariance,
                              check.score, query_xy=points_j_xy,
                              correction_m=float(np.hypot(*check.correction[:2])),
                              explained_m=radius_m - self.config.window_base_m)
            accepted += self.consistency.offer(closure, poses_map, travel_m)
        return accepted
