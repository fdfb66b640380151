"""Loop closure: candidate search around the current estimate, then strict ICP verification.

Candidates are keyframes older than the recent ones whose estimated position passes a 2-dof
chi-square gate around the current one, with covariance = the current pose's marginal position
covariance (rotated into the map frame) + ``loop_search_radius_m``^2 I: the search radius acts as
a standard deviation, so at p = 0.999 an isotropic gate reaches sqrt(13.8) = 3.7 radii when the
pose is certain. Each candidate is verified by ICP of the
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
from gnt_slam.geometry import between, rotation, wrap_angle
from gnt_slam.slam.icp import IcpResult, overlap_fraction, register_planar

log = logging.getLogger(__name__)


class LoopVerdict(StrEnum):
    ACCEPTED = "accepted"
    LOW_FITNESS = "low_fitness"
    HIGH_RMSE = "high_rmse"
    LOW_OVERLAP = "low_overlap"
    DEGENERATE = "degenerate"  # a direction unobservable (symmetric corridor): never trusted
    INCONSISTENT = "inconsistent"  # correction outside the chi-square gate
    ROTATION = "rotation"  # rotation correction inconsistent with the relative estimate


@dataclass
class LoopCheck:
    """Outcome of verifying one candidate i (old) for keyframe j (current)."""

    i: int
    j: int
    verdict: LoopVerdict
    result: IcpResult
    overlap: float
    mahalanobis2: float


def adjoint(T_a_b: np.ndarray) -> np.ndarray:
    """SE(2) adjoint in GTSAM's Pose2 tangent order (x, y, theta): Exp(Ad_T xi) = T Exp(xi) T^-1."""
    c, s = np.cos(T_a_b[2]), np.sin(T_a_b[2])
    return np.array([[c, -s, T_a_b[1]], [s, c, -T_a_b[0]], [0.0, 0.0, 1.0]])


def relative_covariance(T_map_i: np.ndarray, T_map_j: np.ndarray, cov_i: np.ndarray,
                        cov_j: np.ndarray) -> np.ndarray:
    """Covariance of T_i_j = T_i^-1 T_j in the body frame of j from the body-frame marginals of
    i and j, ignoring their correlation (conservative along a chain): with right perturbations a,
    b, T_i_j' = T_i_j Exp(b - Ad(T_j_i) a), so Sigma = Sigma_j + Ad Sigma_i Ad^T."""
    A = adjoint(between(T_map_j, T_map_i))
    S = cov_j + A @ cov_i @ A.T
    return 0.5 * (S + S.T)


def candidate_indices(
    poses_map: np.ndarray, j: int, cov_j: np.ndarray, config: SlamConfig
) -> np.ndarray:
    """Older keyframes (excluding the ``loop_exclude_recent`` latest) whose position may be
    within ``loop_search_radius_m`` of keyframe j given j's uncertainty: the 2-dof chi-square gate
    d^T (R Sigma_j,xy R^T + r^2 I)^-1 d <= chi2.ppf(p, 2) on the map-frame position difference d
    (Sigma_j: body-frame marginal of j). Most likely first, at most ``loop_max_candidates``."""
    n_old = j - config.loop_exclude_recent
    if n_old <= 0:
        return np.zeros(0, dtype=int)
    R = rotation(poses_map[j, 2])
    r2 = config.loop_search_radius_m**2
    S = R @ cov_j[:2, :2] @ R.T + r2 * np.eye(2)
    d = poses_map[:n_old, :2] - poses_map[j, :2]
    m2 = np.einsum("ni,ij,nj->n", d, np.linalg.inv(S), d)
    near = np.flatnonzero(m2 <= chi2.ppf(config.loop_gate_probability, df=2))
    return near[np.argsort(m2[near])][: config.loop_max_candidates]


class LoopVerifier:
    """ICP verification of a loop candidate with strict thresholds and a consistency gate."""

    def __init__(self, config: SlamConfig):
        self.config = config
        # 3-dof chi-square gate on the ICP correction of the relative estimate
        self.gate = float(chi2.ppf(config.loop_gate_probability, df=3))
        # 1-dof gate on the rotation correction alone (|d_theta| / sigma_theta)
        self.rotation_gate = float(np.sqrt(chi2.ppf(config.loop_gate_probability, df=1)))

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
            degeneracy_eigenvalue=cfg.icp_degeneracy_eigenvalue,
            degenerate_sigma_m=cfg.icp_degenerate_sigma_m,
        )
        overlap = overlap_fraction(
            source_robot_xy, target_i_xy, result.T_target_source, cfg.loop_overlap_radius_m
        )
        d = between(T_i_j_guess, result.T_target_source)  # correction, body frame of j
        d[2] = wrap_angle(d[2])
        S = cov_relative + result.covariance
        m2 = float(d @ np.linalg.solve(S, d))  # d^T S^-1 d ~ chi2(3)
        z_theta = abs(float(d[2])) / float(np.sqrt(S[2, 2]))
        verdict = self._verdict(result, overlap, m2, z_theta)
        log.debug("loop %d-%d: %s fit=%.2f rmse=%.3f ov=%.2f m2=%.1f", i, j, verdict,
                  result.fitness, result.rmse_m, overlap, m2)
        return LoopCheck(i, j, verdict, result, overlap, m2)

    def _verdict(self, result: IcpResult, overlap: float, m2: float,
                 z_theta: float) -> LoopVerdict:
        cfg = self.config
        if result.fitness < cfg.loop_min_fitness:
            return LoopVerdict.LOW_FITNESS
        if result.rmse_m > cfg.loop_max_rmse_m:
            return LoopVerdict.HIGH_RMSE
        if overlap < cfg.loop_min_overlap:
            return LoopVerdict.LOW_OVERLAP
        if result.degenerate:
            return LoopVerdict.DEGENERATE
        if z_theta > self.rotation_gate:
            return LoopVerdict.ROTATION
        if m2 > self.gate:
            return LoopVerdict.INCONSISTENT
        return LoopVerdict.ACCEPTED
