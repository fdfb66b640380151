"""Planar scan matching: open3d point-to-plane ICP reduced to SE(2), with a data-driven covariance.

This is the only module that calls open3d's registration. Points are planar (z = 0); the target's
normals are computed IN THE PLANE from the PCA of each point's k nearest neighbours (open3d's own
normal estimate on a flat cloud returns +-z, which makes point-to-plane meaningless in 2D).

Covariance (Censi, "An accurate closed-form estimate of ICP's covariance", ICRA 2007, the
Hessian term): with point-to-plane residuals r_i = n_i^T (R p_i + t - q_i) and a body-frame
perturbation delta = (dx, dy, dtheta) of the source pose, the Jacobian row is
J_i = [n'_x, n'_y, n'_y p_x - n'_x p_y] with n' = R^T n_i, and
    Sigma = s^2 (J^T J)^-1,   s^2 = sum r_i^2 / (N - 3)
so a featureless corridor (all normals across it) leaves J^T J nearly singular along it and the
covariance large along the corridor. Residuals of neighbouring beams are correlated, so J^T J
over-counts independent evidence; ``covariance_inflation`` (config) accounts for that.

Robust kernel: correspondences within the search distance still include outliers (a point of a
part of the room the target never saw, paired with some other wall's plane), and least squares
lets them pull the estimate: on an in-place spin in a furnished room they bent keyframe
increments by up to 9 degrees even when ICP started at the true pose. Tukey's biweight
rho(r) = c^2/6 (1 - (1 - (r/c)^2)^3) for |r| < c, else c^2/6 (open3d's IRLS ``TukeyLoss``)
gives them zero weight (Babin et al., "Analysis of robust functions for registration
algorithms", ICRA 2019: Tukey and Cauchy the most accurate). The covariance then uses the IRLS
weights w_i = (1 - (r_i/c)^2)^2: Sigma = s^2 (J^T W J)^-1, s^2 = sum w r^2 / (sum w - 3).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from gnt_slam.geometry import between, compose, from_matrix, rotation, to_matrix
from gnt_slam.slam.point_map import to_o3d

log = logging.getLogger(__name__)

_REG = o3d.pipelines.registration
# Tikhonov term added to J^T J before inversion so a fully degenerate direction gives a large,
# finite variance instead of a singular matrix [units of J^T J: 1 and m^2].
_HESSIAN_REGULARISER = 1e-9


@dataclass
class IcpResult:
    """Result of registering a source scan to a target: ``T_target_source`` (x, y, yaw)."""

    T_target_source: np.ndarray
    covariance: np.ndarray  # 3x3, body frame of the source pose, order (x, y, theta)
    fitness: float  # fraction of source points with a correspondence
    rmse_m: float  # RMS point-to-plane residual of the final correspondences
    n_correspondences: int
    degenerate: bool = False  # a translation direction was unobservable (kept from the seed)

    @property
    def information(self) -> np.ndarray:
        return np.linalg.inv(self.covariance)


def planar_normals(points_xy: np.ndarray, k: int = 10) -> np.ndarray:
    """(N, 2) unit normals from the PCA of the k nearest neighbours: open3d's kd-tree
    covariances C, then the normal of the 2x2 block in closed form. The principal axis of
    [[a, b], [b, c]] is at phi = atan2(2 b, a - c) / 2, and the normal is perpendicular to it,
    (-sin phi, cos phi)."""
    points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    n = len(points_xy)
    if n < 3:
        return np.tile([1.0, 0.0], (n, 1))
    cloud = to_o3d(points_xy)
    cloud.estimate_covariances(o3d.geometry.KDTreeSearchParamKNN(min(k, n)))
    C = np.asarray(cloud.covariances)  # (N, 3, 3); the z row and column are 0
    phi = 0.5 * np.arctan2(2.0 * C[:, 0, 1], C[:, 0, 0] - C[:, 1, 1])
    return np.column_stack([-np.sin(phi), np.cos(phi)])


def _cloud_with_normals(points_xy: np.ndarray, normals_xy: np.ndarray) -> o3d.geometry.PointCloud:
    cloud = to_o3d(points_xy)
    normals = np.zeros((len(normals_xy), 3))
    normals[:, :2] = normals_xy
    cloud.normals = o3d.utility.Vector3dVector(normals)
    return cloud


def point_to_plane_covariance(
    source_xy: np.ndarray,
    target_xy: np.ndarray,
    target_normals_xy: np.ndarray,
    T_target_source: np.ndarray,
    pairs: np.ndarray,
    sigma_floor_m: float,
    inflation: float = 1.0,
    tukey_c_m: float = 0.0,
) -> tuple[np.ndarray, float]:
    """Covariance s^2 (J^T W J)^-1 of the final correspondences and their RMS residual [m];
    W = Tukey weights for ``tukey_c_m`` > 0, else the identity."""
    p = source_xy[pairs[:, 0]]
    q = target_xy[pairs[:, 1]]
    n = target_normals_xy[pairs[:, 1]]
    R = rotation(T_target_source[2])
    r = np.sum(n * (p @ R.T + T_target_source[:2] - q), axis=1)  # r_i = n^T (R p + t - q)
    n_body = n @ R  # n' = R^T n, row-wise
    J = np.column_stack(
        [n_body[:, 0], n_body[:, 1], n_body[:, 1] * p[:, 0] - n_body[:, 0] * p[:, 1]]
    )
    w = tukey_weights(r, tukey_c_m)
    dof = max(float(w.sum()) - 3.0, 1.0)
    rmse_m = float(np.sqrt(np.mean(r**2))) if len(r) else np.inf
    s2 = max(float(w @ r**2) / dof, sigma_floor_m**2)  # s^2 = sum w r^2 / (sum w - 3), floored
    H = (J * w[:, None]).T @ J + _HESSIAN_REGULARISER * np.eye(3)
    cov = inflation * s2 * np.linalg.inv(H)
    return 0.5 * (cov + cov.T), rmse_m


def tukey_weights(residuals_m: np.ndarray, c_m: float) -> np.ndarray:
    """IRLS weights of Tukey's biweight, (1 - (r/c)^2)^2 inside |r| < c, 0 outside; all 1 for
    c <= 0 (least squares)."""
    if c_m <= 0.0:
        return np.ones(len(residuals_m))
    u = np.clip(np.abs(residuals_m) / c_m, 0.0, 1.0)
    return (1.0 - u**2) ** 2


def _estimation(tukey_c_m: float):
    if tukey_c_m <= 0.0:
        return _REG.TransformationEstimationPointToPlane()
    return _REG.TransformationEstimationPointToPlane(_REG.TukeyLoss(k=tukey_c_m))


def register_planar(
    source_xy: np.ndarray,
    target_xy: np.ndarray,
    T_init: np.ndarray,
    max_correspondence_m: float | list[float],
    max_iterations: int = 50,
    target_normals_xy: np.ndarray | None = None,
    normal_neighbours: int = 10,
    sigma_floor_m: float = 0.01,
    covariance_inflation: float = 1.0,
    degeneracy_eigenvalue: float = 0.0,
    degenerate_sigma_m: float = 10.0,
    tukey_c_m: float = 0.0,
) -> IcpResult:
    """Point-to-plane ICP of ``source_xy`` (its own frame) onto ``target_xy``, seeded with
    ``T_init`` = T_target_source; returns the planar result and its covariance.
    ``max_correspondence_m`` may be a decreasing list (coarse-to-fine stages).

    Degeneracy (Zhang et al., "On degeneracy of optimization-based state estimation", ICRA
    2016): if the smallest eigenvalue of the translation block of J^T J / N (the mean outer
    product of the body-frame normals) is below ``degeneracy_eigenvalue``, the match cannot see
    that direction v (a featureless corridor) and ICP's motion along v is noise. The estimate then
    keeps the seed's component along v and the covariance gets ``degenerate_sigma_m``^2 v v^T,
    so in the factor graph odometry decides along v and ICP across it.
    ``tukey_c_m`` > 0: Tukey's robust kernel of that width [m] (module docstring)."""
    source_xy = np.asarray(source_xy, dtype=float).reshape(-1, 2)
    target_xy = np.asarray(target_xy, dtype=float).reshape(-1, 2)
    if len(source_xy) < 3 or len(target_xy) < 3:
        return IcpResult(np.asarray(T_init, float).copy(), np.eye(3) * 1e6, 0.0, np.inf, 0)
    if target_normals_xy is None:
        target_normals_xy = planar_normals(target_xy, normal_neighbours)
    source, target = to_o3d(source_xy), _cloud_with_normals(target_xy, target_normals_xy)
    M = _as_4x4(T_init)
    # coarse-to-fine: each stage starts from the previous one; the last distance is the strict one
    for distance_m in np.atleast_1d(max_correspondence_m):
        result = _REG.registration_icp(
            source, target, float(distance_m), M,
            _estimation(tukey_c_m),
            _REG.ICPConvergenceCriteria(max_iteration=max_iterations),
        )
        M = np.asarray(result.transformation)
        if not np.all(np.isfinite(M)):  # degenerate 6-DoF solve: report a failed match
            return IcpResult(np.asarray(T_init, float).copy(), np.eye(3) * 1e6, 0.0, np.inf, 0)
    T = from_matrix(np.asarray(result.transformation))  # 6-DoF -> (x, y, yaw)
    pairs = np.asarray(result.correspondence_set, dtype=int).reshape(-1, 2)
    if len(pairs) < 3:
        return IcpResult(T, np.eye(3) * 1e6, float(result.fitness), np.inf, len(pairs))
    v = _degenerate_direction(target_normals_xy[pairs[:, 1]], T[2], degeneracy_eigenvalue)
    if v is not None:  # keep the seed along v: T = T_init Exp(d - (v.d) v)
        d = between(np.asarray(T_init, float), T)
        d[:2] -= float(v @ d[:2]) * v
        T = compose(np.asarray(T_init, float), d)
    cov, rmse_m = point_to_plane_covariance(
        source_xy, target_xy, target_normals_xy, T, pairs, sigma_floor_m, covariance_inflation,
        tukey_c_m,
    )
    if not (np.all(np.isfinite(cov)) and np.isfinite(rmse_m)):
        return IcpResult(T, np.eye(3) * 1e6, 0.0, np.inf, len(pairs))
    if v is not None:
        cov[:2, :2] += degenerate_sigma_m**2 * np.outer(v, v)
    return IcpResult(T, cov, float(result.fitness), rmse_m, len(pairs), v is not None)


def _degenerate_direction(normals_xy: np.ndarray, theta_rad: float,
                          threshold: float) -> np.ndarray | None:
    """Unit body-frame translation direction with eigenvalue of mean(n' n'^T) < threshold."""
    if threshold <= 0.0 or len(normals_xy) == 0:
        return None
    n_body = normals_xy @ rotation(theta_rad)  # n' = R^T n, row-wise
    w, V = np.linalg.eigh(n_body.T @ n_body / len(n_body))
    return V[:, 0] if w[0] < threshold else None


def overlap_fraction(
    source_xy: np.ndarray, target_xy: np.ndarray, T_target_source: np.ndarray, radius_m: float,
    target_tree: cKDTree | None = None,
) -> float:
    """Symmetric overlap: the smaller of the fractions of source and of target points that have
    a partner of the other cloud within ``radius_m`` after alignment. ``target_tree``: a kd-tree
    of ``target_xy`` already built (a target matched many times)."""
    if len(source_xy) == 0 or len(target_xy) == 0:
        return 0.0
    R = rotation(T_target_source[2])
    src_in_target = source_xy @ R.T + T_target_source[:2]
    tree = target_tree if target_tree is not None else cKDTree(target_xy)
    d_src, _ = tree.query(src_in_target, k=1, distance_upper_bound=radius_m)
    d_tgt, _ = cKDTree(src_in_target).query(target_xy, k=1, distance_upper_bound=radius_m)
    return float(min(np.mean(np.isfinite(d_src)), np.mean(np.isfinite(d_tgt))))


def _as_4x4(T_xy_yaw: np.ndarray) -> np.ndarray:
    M3 = to_matrix(np.asarray(T_xy_yaw, dtype=float))
    M = np.eye(4)
    M[:2, :2] = M3[:2, :2]
    M[:2, 3] = M3[:2, 2]
    return M
