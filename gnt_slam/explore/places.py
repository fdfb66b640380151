"""Places a strategy should not chase again: where chases failed, and places chased too often.

Gaps change ids on every split and merge and flicker under new ids at a doorway the robot
passes, so a failure is remembered by place (within ``radius_m``), not by gap id.
"""

from __future__ import annotations

import numpy as np


class PlaceMemory:
    def __init__(self, radius_m: float, max_chases_per_place: int):
        self.radius_m = radius_m
        self.max_chases_per_place = max_chases_per_place
        self.failed_xy: list[np.ndarray] = []
        self.chase_starts_xy: list[np.ndarray] = []

    def _near(self, points: list[np.ndarray], xy: np.ndarray) -> int:
        if not points:
            return 0
        return int((np.hypot(*(np.array(points) - np.asarray(xy)[:2]).T) < self.radius_m).sum())

    def record_failure(self, xy: np.ndarray) -> None:
        self.failed_xy.append(np.asarray(xy, dtype=float)[:2].copy())

    def record_chase(self, xy: np.ndarray) -> None:
        self.chase_starts_xy.append(np.asarray(xy, dtype=float)[:2].copy())

    def allows(self, xy: np.ndarray) -> bool:
        """Not where a chase failed, and chased fewer than ``max_chases_per_place`` times."""
        return not self._near(self.failed_xy, xy) and (
            self._near(self.chase_starts_xy, xy) < self.max_chases_per_place)
