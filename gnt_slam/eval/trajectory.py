"""Trajectory errors: ATE and RPE of planar trajectories (Sturm et al., IROS 2012, TUM RGB-D).

Both trajectories start at the same pose here (map == world at t = 0), so ATE needs no alignment:
ATE_rmse = sqrt(mean ||p_est - p_gt||^2). RPE over a step of ``delta`` poses compares relative
motions: E_i = (Q_i^-1 Q_{i+d})^-1 (P_i^-1 P_{i+d}); translation and rotation RMSE of E_i.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.geometry import wrap_angle


def _check(est: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    est = np.asarray(est, dtype=float).reshape(-1, 3)
    gt = np.asarray(gt, dtype=float).reshape(-1, 3)
    if est.shape != gt.shape:
        raise ValueError(f"trajectories differ in length: {len(est)} vs {len(gt)}")
    return est, gt


def ate_rmse(poses_est: np.ndarray, poses_gt: np.ndarray) -> float:
    """Absolute trajectory error [m]: RMSE of the position differences (no alignment)."""
    est, gt = _check(poses_est, poses_gt)
    if len(est) == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum((est[:, :2] - gt[:, :2]) ** 2, axis=1))))


def relative_motions(poses: np.ndarray, delta: int) -> np.ndarray:
    """(N - delta, 3) relative poses P_i^-1 P_{i+delta} (vectorised)."""
    a, b = poses[:-delta], poses[delta:]
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[:, 2] - a[:, 2])])


def rpe_rmse(poses_est: np.ndarray, poses_gt: np.ndarray, delta: int = 1) -> tuple[float, float]:
    """Relative pose error: (translation RMSE [m], rotation RMSE [rad]) over ``delta`` steps."""
    est, gt = _check(poses_est, poses_gt)
    if len(est) <= delta:
        return float("nan"), float("nan")
    d_est, d_gt = relative_motions(est, delta), relative_motions(gt, delta)
    # E = d_gt^-1 d_est
    c, s = np.cos(d_gt[:, 2]), np.sin(d_gt[:, 2])
    ex = c * (d_est[:, 0] - d_gt[:, 0]) + s * (d_est[:, 1] - d_gt[:, 1])
    ey = -s * (d_est[:, 0] - d_gt[:, 0]) + c * (d_est[:, 1] - d_gt[:, 1])
    eth = wrap_angle(d_est[:, 2] - d_gt[:, 2])
    return float(np.sqrt(np.mean(ex**2 + ey**2))), float(np.sqrt(np.mean(eth**2)))
