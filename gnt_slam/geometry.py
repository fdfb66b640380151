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
