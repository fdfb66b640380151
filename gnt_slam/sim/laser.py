"""Simulated planar laser (SICK-type by default): true ranges plus Gaussian noise and dropouts.

Measurement model: z_i = r_i + n_i, n_i ~ N(0, sigma^2) for beams that hit a wall within
range; beams with no wall within max range return exactly ``max_range_m`` ("no return", as real
drivers report it); noisy ranges are clipped to [0, max_range_m]; each beam is dropped (NaN)
independently with probability ``dropout_prob``. With ``faults`` (FaultsConfig.laser) each beam
then draws its component of the beam model mixture (:mod:`gnt_slam.sim.laser_faults`) from
``fault_rng``, so the Gaussian noise of the clean scan is the same draw with or without them.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.config import LaserConfig, LaserFaultsConfig
from gnt_slam.scan import LaserScan
from gnt_slam.sim.laser_faults import apply_beam_faults
from gnt_slam.sim.raycast import Raycaster, make_raycaster
from gnt_slam.world.model import World


def beam_angles(config: LaserConfig) -> np.ndarray:
    """Robot-frame bearings, anticlockwise, centred on the heading; a full circle has no repeat."""
    half = 0.5 * config.fov_rad
    full_circle = np.isclose(config.fov_rad, 2 * np.pi)
    return np.linspace(-half, half, config.n_beams, endpoint=not full_circle)


class Laser:
    """Laser(world, config, rng).scan(T_world_robot) -> LaserScan."""

    def __init__(
        self, world: World, config: LaserConfig, rng: np.random.Generator,
        raycaster: Raycaster | None = None, faults: LaserFaultsConfig | None = None,
        fault_rng: np.random.Generator | None = None,
    ):
        self.world = world
        self.raycaster = raycaster if raycaster is not None else make_raycaster(world)
        self.config = config
        self.rng = rng
        self.angles_rad = beam_angles(config)
        f = faults
        active = f is not None and bool(f.no_return_prob or f.short_prob or f.random_prob
                                        or f.dropout_prob or f.no_return_as_inf)
        self.faults = f if active else None
        self.fault_rng = fault_rng if fault_rng is not None else np.random.default_rng(0)
        # robot-frame bearings whose true ranges each scan casts too, for the evaluation
        # (coverage): one ray-casting call instead of two, the same ranges (every ray is traced
        # on its own); the last scan's are ``eval_ranges_m``
        self.eval_fan_rad: np.ndarray | None = None
        self.eval_ranges_m: np.ndarray | None = None

    def true_ranges(self, T_world_robot: np.ndarray, angles_rad: np.ndarray | None = None):
        """Noise-free ranges (capped at max range) along robot-frame bearings."""
        angles = self.angles_rad if angles_rad is None else angles_rad
        return self.raycaster.cast(
            T_world_robot[:2], angles + T_world_robot[2], self.config.max_range_m
        )

    def scan(self, T_world_robot: np.ndarray, stamp_s: float = 0.0) -> LaserScan:
        cfg = self.config
        T_world_robot = np.asarray(T_world_robot, dtype=float)
        if self.eval_fan_rad is None:
            true_m = self.true_ranges(T_world_robot)
        else:
            n = len(self.angles_rad)
            both_m = self.true_ranges(T_world_robot,
                                      np.concatenate([self.angles_rad, self.eval_fan_rad]))
            true_m, self.eval_ranges_m = both_m[:n], both_m[n:]
        hit = true_m < cfg.max_range_m
        noise = self.rng.normal(0.0, cfg.range_noise_std_m, size=true_m.shape)
        ranges_m = np.where(hit, np.clip(true_m + noise, 0.0, cfg.max_range_m), cfg.max_range_m)
        if cfg.dropout_prob > 0.0:
            ranges_m[self.rng.random(ranges_m.shape) < cfg.dropout_prob] = np.nan
        if self.faults is not None:
            ranges_m = apply_beam_faults(ranges_m, true_m, cfg.max_range_m, self.faults,
                                         self.fault_rng)
        return LaserScan(ranges_m, self.angles_rad.copy(), cfg.max_range_m, stamp_s)
