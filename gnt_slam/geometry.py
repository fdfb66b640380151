"""SE(2) helpers. A pose is a numpy array ``[x_m, y_m, theta_rad]``.

Naming: ``T_a_b`` is the pose of frame b expressed in frame a, so
``T_world_robot`` maps robot-frame points to world-frame points and
``compose(T_a_b, T_b_c) == T_a_c``.
"""

from __future__ import annotations

import numpy as np


def wrap_angle(angle_rad):
    """Wrap angle(s) to [-pi, pi)."""
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi


def pose(x_m: float, y_m: float, theta_rad: float) -> np.ndarray:
    return np.array([x_m, y_m, wrap_angle(theta_rad)], dtype=float)


def rotation(theta_rad: float) -> np.ndarray:
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    return np.array([[c, -s], [s, c]])


def compose(T_a_b: np.ndarray, T_b_c: np.ndarray) -> np.ndarray:
    """T_a_c = T_a_b * T_b_c."""
    xy = T_a_b[:2] + rotation(T_a_b[2]) @ T_b_c[:2]
    return np.array([xy[0], xy[1], wrap_angle(T_a_b[2] + T_b_c[2])])


def inverse(T_a_b: np.ndarray) -> np.ndarray:
    """T_b_a = T_a_b^-1."""
    R_T = rotation(T_a_b[2]).T
    xy = -R_T @ T_a_b[:2]
    return np.array([xy[0], xy[1], wrap_angle(-T_a_b[2])])


def between(T_w_a: np.ndarray, T_w_b: np.ndarray) -> np.ndarray:
    """T_a_b = T_w_a^-1 * T_w_b (the relative pose of b seen from a)."""
    return compose(inverse(T_w_a), T_w_b)


def to_matrix(T_a_b: np.ndarray) -> np.ndarray:
    """3x3 homogeneous matrix of an SE(2) pose."""
    M = np.eye(3)
    M[:2, :2] = rotation(T_a_b[2])
    M[:2, 2] = T_a_b[:2]
    return M


def from_matrix(M: np.ndarray) -> np.ndarray:
    """SE(2) pose from a 3x3 (or the planar part of a 4x4) homogeneous matrix."""
    M = np.asarray(M)
    if M.shape == (4, 4):
        return np.array([M[0, 3], M[1, 3], np.arctan2(M[1, 0], M[0, 0])])
    return np.array([M[0, 2], M[1, 2], np.arctan2(M[1, 0], M[0, 0])])


def transform_points(T_a_b: np.ndarray, points_b_xy: np.ndarray) -> np.ndarray:
    """Map (N, 2) points from frame b to frame a (vectorised)."""
    points_b_xy = np.asarray(points_b_xy, dtype=float).reshape(-1, 2)
    return points_b_xy @ rotation(T_a_b[2]).T + T_a_b[:2]


def polar_to_xy(ranges_m: np.ndarray, angles_rad: np.ndarray) -> np.ndarray:
    """(N,) ranges and bearings to (N, 2) Cartesian points in the same frame."""
    return np.column_stack([ranges_m * np.cos(angles_rad), ranges_m * np.sin(angles_rad)])


def _sinc_terms(theta_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A = sin(th) / th and B = (1 - cos(th)) / th, with their series near th = 0."""
    th = np.asarray(theta_rad, dtype=float)
    small = np.abs(th) < 1e-6
    safe = np.where(small, 1.0, th)
    A = np.where(small, 1.0 - th**2 / 6.0, np.sin(safe) / safe)
    B = np.where(small, th / 2.0 - th**3 / 24.0, (1.0 - np.cos(safe)) / safe)
    return A, B


def se2_log(T_a_b: np.ndarray) -> np.ndarray:
    """Twist (v_x, v_y, omega) of (N, 3) poses: T = exp(xi), with the translation
    t = V(th) v, V = [[A, -B], [B, A]], so v = V^-1 t (vectorised)."""
    T = np.atleast_2d(np.asarray(T_a_b, dtype=float))
    th = wrap_angle(T[:, 2])
    A, B = _sinc_terms(th)
    det = A**2 + B**2  # V^-1 = [[A, B], [-B, A]] / det
    vx = (A * T[:, 0] + B * T[:, 1]) / det
    vy = (-B * T[:, 0] + A * T[:, 1]) / det
    return np.column_stack([vx, vy, th])


def se2_exp(xi: np.ndarray) -> np.ndarray:
    """Poses (N, 3) of twists (N, 3): t = V(omega) v, theta = omega (inverse of se2_log)."""
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    A, B = _sinc_terms(xi[:, 2])
    return np.column_stack([A * xi[:, 0] - B * xi[:, 1], B * xi[:, 0] + A * xi[:, 1],
                            wrap_angle(xi[:, 2])])


def sample_segments(a_xy: np.ndarray, b_xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """(M, 2) points along the segments a[i] -> b[i] (N, 2 each), both ends included, no two
    neighbours farther apart than ``spacing_m`` (vectorised over the segments)."""
    a_xy = np.asarray(a_xy, dtype=float).reshape(-1, 2)
    e_xy = np.asarray(b_xy, dtype=float).reshape(-1, 2) - a_xy
    n = np.ceil(np.hypot(*e_xy.T) / spacing_m).astype(np.int64) + 1
    seg = np.repeat(np.arange(len(a_xy)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(np.maximum(n - 1, 1), n)
    return a_xy[seg] + t[:, None] * e_xy[seg]


def interpolate_poses(t_query_s: np.ndarray, t_s: np.ndarray, T_a_b: np.ndarray) -> np.ndarray:
    """Poses (M, 3) at ``t_query_s`` by SE(2) interpolation of stamped poses (t_s (N,)
    non-decreasing, T_a_b (N, 3); of two equal stamps the first counts):
    T(t) = T_i exp(alpha log(T_i^-1 T_i+1)), alpha = (t - t_i) / (t_i+1 - t_i), the
    constant-twist motion between the two samples (an arc of a circle at constant speed).
    Queries outside [t_0, t_N-1] are clamped to the end poses."""
    t_query_s = np.atleast_1d(np.asarray(t_query_s, dtype=float))
    T_a_b = np.asarray(T_a_b, dtype=float).reshape(-1, 3)
    if len(T_a_b) == 1:
        return np.repeat(T_a_b, len(t_query_s), axis=0)
    i = np.clip(np.searchsorted(t_s, t_query_s, side="right") - 1, 0, len(t_s) - 2)
    dt_s = t_s[i + 1] - t_s[i]
    alpha = np.clip((t_query_s - t_s[i]) / np.where(dt_s > 0.0, dt_s, 1.0), 0.0, 1.0)
    T_i = T_a_b[i]
    c, s = np.cos(T_i[:, 2]), np.sin(T_i[:, 2])
    d = T_a_b[i + 1] - T_i
    rel = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                           wrap_angle(d[:, 2])])  # T_i^-1 T_i+1
    step = se2_exp(alpha[:, None] * se2_log(rel))
    return np.column_stack([T_i[:, 0] + c * step[:, 0] - s * step[:, 1],
                            T_i[:, 1] + s * step[:, 0] + c * step[:, 1],
                            wrap_angle(T_i[:, 2] + step[:, 2])])


_OMEGA_EPS = 1e-9


def unicycle_arc(T: np.ndarray, v_mps: float, omega_radps: float, t_s: np.ndarray) -> np.ndarray:
    """(K, 3) exact poses after driving (v, omega) for each time in t_s.

    x(t) = x + v/w (sin(th + w t) - sin th), y(t) = y - v/w (cos(th + w t) - cos th), th + w t;
    straight line when w ~ 0.
    """
    t_s = np.atleast_1d(np.asarray(t_s, dtype=float))
    theta = T[2] + omega_radps * t_s
    if abs(omega_radps) < _OMEGA_EPS:
        x = T[0] + v_mps * t_s * np.cos(T[2])
        y = T[1] + v_mps * t_s * np.sin(T[2])
    else:
        r = v_mps / omega_radps
        x = T[0] + r * (np.sin(theta) - np.sin(T[2]))
        y = T[1] - r * (np.cos(theta) - np.cos(T[2]))
    return np.column_stack([x, y, wrap_angle(theta)])
