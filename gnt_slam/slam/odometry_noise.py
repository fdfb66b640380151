"""The odometry factor's covariance, with its scale estimated from the log itself.

The shape is the four-alpha model (Thrun, Burgard, Fox, Probabilistic Robotics, Table 5.6) on
the [rot1, trans, rot2] decomposition of a keyframe increment. How noisy a particular robot's
wheels are is not known in advance (a simulator's alphas are not a Pioneer's), so the model is
scaled by s, estimated online from the increments that scan matching measured well:

    m_k = d_k^T Sigma_alpha(u_k)^-1 d_k,   d_k = Log(odom_k^-1 icp_k)   (~ s^2 chi2(3))
    s^2 = median(m_k) / chi2.ppf(0.5, 3)

over the latest ``scale_window`` increments (the median makes it robust to the few ICP results
that are themselves wrong). ICP's own error is ignored in d_k: it is much smaller than the
odometry's on every real log, so this slightly over-estimates s, the safe side.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.chi2 import chi2_ppf
from gnt_slam.config import OdometryConfig
from gnt_slam.geometry import between, wrap_angle

_MEDIAN_CHI2_3 = chi2_ppf(0.5, 3)


def _rot_trans_rot(T_i_j: np.ndarray) -> np.ndarray:
    """[rot1, trans, rot2] of an increment (backwards motion: negative trans)."""
    trans = float(np.hypot(T_i_j[0], T_i_j[1]))
    rot1 = float(np.arctan2(T_i_j[1], T_i_j[0])) if trans > 1e-9 else 0.0
    if abs(rot1) > np.pi / 2:
        rot1, trans = float(wrap_angle(rot1 - np.pi)), -trans
    return np.array([rot1, trans, float(wrap_angle(T_i_j[2] - rot1))])


def _from_rot_trans_rot(u: np.ndarray) -> np.ndarray:
    rot1, trans, rot2 = u
    return np.array([trans * np.cos(rot1), trans * np.sin(rot1), rot1 + rot2])


def alpha_covariance(T_i_j: np.ndarray, config: OdometryConfig) -> np.ndarray:
    """Four-alpha covariance of increment T_i_j in GTSAM's Pose2 tangent at the measurement
    (body frame of j, order x, y, theta), propagated through the (numerical) Jacobian of
    u -> Log(T(u0)^-1 T(u)); no floors."""
    c = config
    u0 = _rot_trans_rot(np.asarray(T_i_j, float))
    r1, tr, r2 = np.abs(u0)
    std = np.array([c.alpha1 * r1 + c.alpha2 * tr,
                    c.alpha3 * tr + c.alpha4 * (r1 + r2),
                    c.alpha1 * r2 + c.alpha2 * tr])
    T0 = _from_rot_trans_rot(u0)
    J = np.zeros((3, 3))
    h = 1e-6
    for k in range(3):
        du = np.zeros(3)
        du[k] = h
        J[:, k] = between(T0, _from_rot_trans_rot(u0 + du)) / h
    cov = J @ np.diag(std**2) @ J.T
    return 0.5 * (cov + cov.T)


def odometry_covariance(T_i_j: np.ndarray, config: OdometryConfig, scale: float = 1.0
                        ) -> np.ndarray:
    """s^2 Sigma_alpha + the configured floors."""
    floor = np.diag([config.sigma_floor_xy_m**2, config.sigma_floor_xy_m**2,
                     config.sigma_floor_theta_rad**2])
    return scale**2 * alpha_covariance(T_i_j, config) + floor


class OdometryNoiseEstimator:
    """Running estimate of the scale s of the odometry model (see the module docstring)."""

    def __init__(self, config: OdometryConfig):
        self.config = config
        self._m: list[float] = []
        self.scale = config.initial_scale

    def add(self, T_i_j_odom: np.ndarray, T_i_j_icp: np.ndarray) -> None:
        """One increment measured by both odometry and an accepted scan match."""
        cfg = self.config
        d = between(T_i_j_odom, T_i_j_icp)
        cov = odometry_covariance(T_i_j_odom, cfg, 1.0)
        self._m.append(float(d @ np.linalg.solve(cov, d)))  # m = d^T Sigma^-1 d
        self._m = self._m[-cfg.scale_window:]
        if cfg.estimate_scale and len(self._m) >= cfg.scale_min_samples:
            s = float(np.sqrt(np.median(self._m) / _MEDIAN_CHI2_3))
            self.scale = float(np.clip(s, *cfg.scale_bounds))

    def covariance(self, T_i_j_odom: np.ndarray) -> np.ndarray:
        return odometry_covariance(T_i_j_odom, self.config, self.scale)
