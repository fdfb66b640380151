"""Gamma: the map-shaped process noise of a gap's tangent point (paper eqs. 4-6).

The tangent point of a gap slides along the map structure near it as the robot moves, so the
prediction inflates the filter covariance by the shape of that structure:

    eq. (4): p(g_k | g_{k-1}, m_k) = N(g_{k-1}, P_{k-1} + Gamma(g_{k-1}, m_k))
    eq. (6): cov(K(m_k, g_k)) = V Lambda V^T, K = the n map points nearest g within radius R
    eq. (5): Gamma = V D Lambda V^T, D = diag(major_scale, 1) on the sorted axes

Because K takes the n *nearest* points, density shapes Gamma: at a densely seen corner the n
points sit within a few centimetres (small ellipse); at the sparse visible end of a wall they
string out along the wall (long ellipse parallel to it). An eigenvalue floor keeps Gamma
positive definite. With fewer than three neighbours there is no local structure to speak of,
and Gamma is the covariance of a point uniform in the search disc, (R^2 / 4) I.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.slam.point_map import PointMap

MIN_NEIGHBOURS = 3  # below this a 2x2 sample covariance says nothing about shape


def neighbourhood_covariance(points_xy: np.ndarray) -> np.ndarray:
    """Sample covariance (1/N normalisation) of (N, 2) points: V Lambda V^T of eq. (6)."""
    centred = points_xy - points_xy.mean(axis=0)
    return centred.T @ centred / len(points_xy)


def shape_covariance(cov: np.ndarray, major_scale: float, floor_m2: float) -> np.ndarray:
    """eq. (5): Gamma = V D Lambda V^T with Lambda floored and the largest axis scaled by D;
    ``cov`` one 2 x 2 matrix or a stack (..., 2, 2), each shaped on its own (a stack is one
    LAPACK call per matrix, the same numbers as one at a time)."""
    lam, V = np.linalg.eigh(cov)  # ascending eigenvalues
    lam = np.maximum(lam, floor_m2)
    lam[..., -1] *= major_scale  # D exaggerates the major axis
    return (V * lam[..., None, :]) @ np.swapaxes(V, -1, -2)


def gamma(
    point_map: PointMap,
    gap_xy: np.ndarray,
    n: int,
    radius_m: float,
    major_scale: float,
    floor_m2: float,
) -> np.ndarray:
    """Gamma(g, m) of eqs. (5)-(6) from the open3d hybrid kd-tree search of the point map."""
    return gammas(point_map, np.reshape(gap_xy, (1, 2)), n, radius_m, major_scale, floor_m2)[0]


def gammas(
    point_map: PointMap,
    gaps_xy: np.ndarray,
    n: int,
    radius_m: float,
    major_scale: float,
    floor_m2: float,
) -> np.ndarray:
    """:func:`gamma` of (T, 2) gaps at once (T, 2, 2): a kd-tree search and a neighbourhood
    covariance per gap, one eigendecomposition of the stack."""
    gaps_xy = np.asarray(gaps_xy, dtype=float).reshape(-1, 2)
    out = np.empty((len(gaps_xy), 2, 2))
    out[:] = np.eye(2) * max(radius_m**2 / 4.0, floor_m2)  # uniform disc: var = R^2 / 4
    shaped, covs = [], []
    for k, xy in enumerate(gaps_xy):
        neighbours_xy = point_map.neighbours(xy, n, radius_m)
        if len(neighbours_xy) >= MIN_NEIGHBOURS:
            shaped.append(k)
            covs.append(neighbourhood_covariance(neighbours_xy))
    if shaped:
        out[shaped] = shape_covariance(np.array(covs), major_scale, floor_m2)
    return out


def round_like(gamma_m2: np.ndarray) -> np.ndarray:
    """Ablation of the paper's claim: an isotropic covariance with the same trace as Gamma
    (the same total uncertainty, without the map-given shape)."""
    return np.eye(2) * (np.trace(gamma_m2) / 2.0)


def major_axis(cov: np.ndarray) -> tuple[float, float, np.ndarray]:
    """(major eigenvalue, minor eigenvalue, unit major axis) of a 2x2 covariance."""
    lam, V = np.linalg.eigh(cov)
    return float(lam[1]), float(lam[0]), V[:, 1]
