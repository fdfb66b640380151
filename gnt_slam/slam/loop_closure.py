"""Loop closure: candidate search around the current estimate, then strict ICP verification.

Candidates are keyframes older than the recent ones whose estimated position lies within
``loop_search_radius_m`` grown by ``loop_candidate_sigmas`` standard deviations of the current
pose's marginal position uncertainty (largest eigenvalue). Each candidate is verified by ICP of the
current keyframe onto a small submap around the candidate, seeded with the relative estimate; it
is accepted only if fitness, RMSE and the symmetric overlap pass their strict thresholds and the
correction is consistent with the pose uncertainty (chi-square gate, 3 dof). Accepted closures
enter the graph with a robust kernel (pose_graph.robust_kernel), so a false one that slips through
(a symmetric corridor) is down-weighted rather than trusted.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy.stats import chi2

from gnt_slam.config import SlamConfig
from gnt_slam.geometry import between, wrap_angle
from gnt_slam.slam.icp import IcpResult, overlap_fraction, register_planar

log = logging.getLogger(__name__)


class LoopVerdict(StrEnum):
    ACCEPTED = "accepted"
    LOW_FITNESS = "low_fitness"
    HIGH_RMSE = "high_rmse"
    LOW_OVERLAP = "low_overlap"
    INCONSISTENT = "inconsistent"  # correction outside the chi-square gate


@dataclass
class LoopCheck:
    """Outcome of verifying one candidate i (old) for keyframe j (current)."""

    i: int
    j: int
    verdict: LoopVerdict
    result: IcpResult
    overlap: float
    mahalanobis2: float


def candidate_indices(
    positions_map_xy: np.ndarray, j: int, cov_j: np.ndarray, config: SlamConfig
) -> np.ndarray:
    """Older keyframes near keyframe j, nearest first, at most ``loop_max_candidates``."""
    n_old = j - config.loop_exclude_recent
    if n_old <= 0:
        return np.zeros(0, dtype=int)
    sigma_xy_m = float(np.sqrt(max(np.linalg.eigvalsh(cov_j[:2, :2]).max(), 0.0)))
    radius_m = config.loop_search_radius_m + config.loop_candidate_sigmas * sigma_xy_m
    d_m = np.linalg.norm(positions_map_xy[:n_old] - positions_map_xy[j], axis=1)
    near = np.flatnonzero(d_m <= radius_m)
    return near[np.argsort(d_m[near])][: config.loop_max_candidates]


class LoopVerifier:
    """ICP verification of a loop candidate with strict thresholds and a consistency gate."""

    def __init__(self, config: SlamConfig):
        self.config = config
        # 3-dof chi-square gate on the ICP correction of the relative estimate
        self.gate = float(chi2.ppf(config.loop_gate_probability, df=3))

    def verify(
        self,
        i: int,
        j: int,
        source_robot_xy: np.ndarray,
        target_i_xy: np.ndarray,
        T_i_j_guess: np.ndarray,
        cov_relative: np.ndarray,
    ) -> LoopCheck:
        """``target_i_xy``: submap around keyframe i in the frame of i; ``cov_relative``: the
        uncertainty of ``T_i_j_guess`` (body frame of j)."""
        cfg = self.config
        result = register_planar(
            source_robot_xy,
            target_i_xy,
            T_i_j_guess,
            cfg.loop_correspondence_m * 0.5 ** np.arange(cfg.loop_icp_stages),
            cfg.icp_max_iterations,
            normal_neighbours=cfg.icp_normal_neighbours,
            sigma_floor_m=cfg.icp_sigma_floor_m,
            covariance_inflation=cfg.icp_covariance_inflation,
        )
        overlap = overlap_fraction(
            source_robot_xy, target_i_xy, result.T_target_source, cfg.loop_overlap_radius_m
        )
        d = between(T_i_j_guess, result.T_target_source)  # correction, body frame of j
        d[2] = wrap_angle(d[2])
        S = cov_relative + result.covariance
        m2 = float(d @ np.linalg.solve(S, d))  # d^T S^-1 d ~ chi2(3)
        verdict = self._verdict(result, overlap, m2)
        log.debug("loop %d-%d: %s fit=%.2f rmse=%.3f ov=%.2f m2=%.1f", i, j, verdict,
                  result.fitness, result.rmse_m, overlap, m2)
        return LoopCheck(i, j, verdict, result, overlap, m2)

    def _verdict(self, result: IcpResult, overlap: float, m2: float) -> LoopVerdict:
        cfg = self.config
        if result.fitness < cfg.loop_min_fitness:
            return LoopVerdict.LOW_FITNESS
        if result.rmse_m > cfg.loop_max_rmse_m:
            return LoopVerdict.HIGH_RMSE
        if overlap < cfg.loop_min_overlap:
            return LoopVerdict.LOW_OVERLAP
        if m2 > self.gate:
            return LoopVerdict.INCONSISTENT
        return LoopVerdict.ACCEPTED
