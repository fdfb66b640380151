"""The laser scan as the robot sees it: shared by the simulator, log readers and SLAM.

This module is sensor data only; it knows nothing of the true world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gnt_slam.geometry import polar_to_xy


@dataclass(frozen=True)
class LaserScan:
    """One 2D laser scan in the robot frame.

    ``ranges_m[i]`` is measured along ``angles_rad[i]`` (robot frame, anticlockwise from the
    heading). A return of ``max_range_m`` or more means "no return"; NaN means a dropped beam.
    """

    ranges_m: np.ndarray
    angles_rad: np.ndarray
    max_range_m: float
    stamp_s: float = 0.0
    laser_offset_x_m: float = 0.0  # the laser sits this far ahead of the robot origin

    def has_readings(self) -> bool:
        """False for a lost scan (every beam NaN: the driver delivered nothing). An open hall
        whose beams all report max range still has readings: free space up to max range."""
        return bool(np.any(~np.isnan(self.ranges_m)))

    def valid_mask(self) -> np.ndarray:
        """Beams with a real return: finite, positive and short of max range."""
        r = self.ranges_m
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r > 0.0) & (r < self.max_range_m - 1e-6)

    def points_robot_xy(self) -> np.ndarray:
        """(N, 2) endpoints of the valid beams in the robot frame (NaN/max-range dropped)."""
        m = self.valid_mask()
        points = polar_to_xy(self.ranges_m[m], self.angles_rad[m])
        points[:, 0] += self.laser_offset_x_m
        return points
