"""Odometry faults of a differential drive: what the wheel encoders report for a true motion.

A step of the unicycle travels an arc of length s [m] while turning by dtheta [rad]; the wheels
travel s_R = s + dtheta b / 2 and s_L = s - dtheta b / 2 (b the true track width). The odometry
integrates them with the wheel radii and track width it *assumes* (Borenstein & Feng, IEEE T-RA
12(6), 1996: unequal wheel diameters, uncertain wheelbase):
    s_R' = (1 + e_r + e_d / 2) s_R,   s_L' = (1 + e_r - e_d / 2) s_L,
    s' = (s_R' + s_L') / 2,           dtheta' = (s_R' - s_L') / (b (1 + e_b)),
so a straight drive is reported (1 + e_r) times too long (and curving by e_d s / b), a turn on
the spot (1 + e_r) / (1 + e_b) times too large. A slip spike adds U(0, f) of the step's travel
and a Gaussian heading error; a blocked robot's wheels still turn: U(0, f) of the command.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.config import OdometryFaultsConfig


def odometry_faults_active(config: OdometryFaultsConfig) -> bool:
    """Any fault that changes the reported motion of a free step (not the collision slip)."""
    return bool(config.wheel_radius_error or config.wheel_radius_difference
                or config.track_width_error or config.slip_prob)


def reported_arc(arc_m: float, dtheta_rad: float, config: OdometryFaultsConfig
                 ) -> tuple[float, float]:
    """(s', dtheta') the encoders report for a true arc (s, dtheta) (module docstring)."""
    b_m = config.track_width_m
    e_r, e_d = config.wheel_radius_error, config.wheel_radius_difference
    s_right_m = (1.0 + e_r + 0.5 * e_d) * (arc_m + 0.5 * dtheta_rad * b_m)
    s_left_m = (1.0 + e_r - 0.5 * e_d) * (arc_m - 0.5 * dtheta_rad * b_m)
    return (0.5 * (s_right_m + s_left_m),
            (s_right_m - s_left_m) / (b_m * (1.0 + config.track_width_error)))


def slip_spike(arc_m: float, config: OdometryFaultsConfig, rng: np.random.Generator
               ) -> tuple[float, float]:
    """Extra (s, dtheta) of a wheel slip spike this step, zero when no spike is drawn."""
    if config.slip_prob <= 0.0 or rng.random() >= config.slip_prob:
        return 0.0, 0.0
    extra_m = rng.uniform(0.0, config.slip_max_fraction) * arc_m  # the wheels spin ahead
    return float(extra_m), float(rng.normal(0.0, config.slip_rotation_std_rad))


def collision_slip(arc_m: float, dtheta_rad: float, config: OdometryFaultsConfig,
                   rng: np.random.Generator) -> tuple[float, float]:
    """(s, dtheta) the wheels report while a wall blocks the commanded arc (s, dtheta)."""
    fraction = rng.uniform(0.0, config.collision_slip_fraction)
    return fraction * arc_m, fraction * dtheta_rad
