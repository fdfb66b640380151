"""Synthetic scenes for the planning tests: analytic laser ranges against wall segments."""

from __future__ import annotations

import numpy as np
import pytest

from gnt_slam.config import PlanningConfig, RobotConfig
from gnt_slam.planning.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from gnt_slam.scan import LaserScan
from gnt_slam.sim.raycast import raycast as sim_raycast
from gnt_slam.slam.base import Keyframe


def box_segments(xmin, ymin, xmax, ymax) -> np.ndarray:
    return np.array(
        [
            [xmin, ymin, xmax, ymin],
            [xmax, ymin, xmax, ymax],
            [xmax, ymax, xmin, ymax],
            [xmin, ymax, xmin, ymin],
        ],
        dtype=float,
    )


def raycast(segments_xy, T_world_robot, angles_rad, max_range_m) -> np.ndarray:
    """Exact ranges along robot-frame beams (the project's raycaster, gnt_slam.sim.raycast)."""
    return sim_raycast(T_world_robot[:2], angles_rad + T_world_robot[2], segments_xy, max_range_m)


def make_keyframes(
    segments_xy, poses, max_range_m=8.0, n_beams=360, fov_rad=2 * np.pi, nan_mask=None
) -> list[Keyframe]:
    angles = -fov_rad / 2 + fov_rad * np.arange(n_beams) / n_beams
    keyframes = []
    for i, T in enumerate(np.asarray(poses, dtype=float)):
        ranges = raycast(segments_xy, T, angles, max_range_m)
        if nan_mask is not None:
            ranges = np.where(nan_mask, np.nan, ranges)
        scan = LaserScan(ranges, angles, max_range_m, stamp_s=float(i))
        keyframes.append(Keyframe(i, float(i), T.copy(), T.copy(), scan.points_robot_xy(), scan))
    return keyframes


def grid_from_state(state_xy: np.ndarray, resolution_m=0.1, inflation_m=0.3) -> OccupancyGrid:
    """Grid from a hand-drawn state array indexed [row = y, col = x], origin (0, 0)."""
    return OccupancyGrid(state_xy, np.zeros(2), resolution_m, inflation_m)


@pytest.fixture
def planning_config() -> PlanningConfig:
    return PlanningConfig()


@pytest.fixture
def robot_config() -> RobotConfig:
    return RobotConfig()


@pytest.fixture
def scene():
    """Namespace of the helpers above for tests."""

    class Scene:
        box = staticmethod(box_segments)
        raycast = staticmethod(raycast)
        keyframes = staticmethod(make_keyframes)
        grid_from_state = staticmethod(grid_from_state)
        FREE, OCCUPIED, UNKNOWN = FREE, OCCUPIED, UNKNOWN

    return Scene
