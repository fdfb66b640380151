"""Four-alpha odometry noise: sample_motion_model_odometry (Thrun, Burgard & Fox,
Probabilistic Robotics, Table 5.6), in the standard-deviation form OdometryNoiseConfig documents.

A motion T_prev -> T_new is decomposed into (rot1, trans, rot2):
    rot1 = atan2(y' - y, x' - x) - theta,  trans = |(x', y') - (x, y)|,
    rot2 = theta' - theta - rot1
(backward motion uses rot1 - pi and a negative trans, so reversing is not a half turn). Then
    rot1^ = rot1 - N(0, (a1 |rot1| + a2 |trans|)^2)
    trans^ = trans - N(0, (a3 |trans| + a4 (|rot1| + |rot2|))^2)
    rot2^ = rot2 - N(0, (a1 |rot2| + a2 |trans|)^2)
and the odometry pose integrates the noisy increment.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.config import OdometryNoiseConfig
from gnt_slam.geometry import wrap_angle

_STILL_M = 1e-12


def odometry_delta(T_prev: np.ndarray, T_new: np.ndarray) -> np.ndarray:
    """[rot1, trans, rot2] of the motion T_prev -> T_new (both in the same frame)."""
    dxy = T_new[:2] - T_prev[:2]
    trans = float(np.hypot(*dxy))
    rot1 = float(wrap_angle(np.arctan2(dxy[1], dxy[0]) - T_prev[2])) if trans > _STILL_M else 0.0
    if abs(rot1) > np.pi / 2:  # driving backwards
        rot1, trans = float(wrap_angle(rot1 - np.pi)), -trans
    rot2 = float(wrap_angle(T_new[2] - T_prev[2] - rot1))
    return np.array([rot1, trans, rot2])


def delta_std(delta: np.ndarray, noise: OdometryNoiseConfig) -> np.ndarray:
    """Standard deviations [s_rot1, s_trans, s_rot2] of the four-alpha model."""
    rot1, trans, rot2 = np.abs(delta[..., 0]), np.abs(delta[..., 1]), np.abs(delta[..., 2])
    s_rot1 = noise.alpha1 * rot1 + noise.alpha2 * trans
    s_trans = noise.alpha3 * trans + noise.alpha4 * (rot1 + rot2)
    s_rot2 = noise.alpha1 * rot2 + noise.alpha2 * trans
    return np.stack([s_rot1, s_trans, s_rot2], axis=-1)


def sample_delta(
    delta: np.ndarray, noise: OdometryNoiseConfig, rng: np.random.Generator, size: int | None = None
) -> np.ndarray:
    """Noisy increment(s) [rot1^, trans^, rot2^]; shape (3,) or (size, 3)."""
    std = delta_std(np.asarray(delta, dtype=float), noise)
    shape = (3,) if size is None else (size, 3)
    return delta - rng.normal(0.0, 1.0, size=shape) * std


def apply_delta(T: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Integrate: x' = x + trans cos(theta + rot1), y' likewise, theta' = theta + rot1 + rot2."""
    rot1, trans, rot2 = delta
    heading = T[2] + rot1
    return np.array([
        T[0] + trans * np.cos(heading),
        T[1] + trans * np.sin(heading),
        float(wrap_angle(T[2] + rot1 + rot2)),
    ])
