"""Analytic scenes for the gap tests: wall segments, a vectorised raycaster, maps from poses.

Ground truth is used on purpose: the map is built from scans at the true poses, so the tests
check only the gap logic.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from gnt_slam.sim.raycast import raycast as sim_raycast
from gnt_slam.slam.point_map import PointMap


def raycast(segments_xy, T_world_robot, fov_rad=np.pi, n_beams=181, max_range_m=8.0):
    """Endpoints (world frame) of the beams that hit a segment within range (the project's
    exact raycaster, gnt_slam.sim.raycast)."""
    angles = np.linspace(-fov_rad / 2, fov_rad / 2, n_beams) + T_world_robot[2]
    ranges = sim_raycast(T_world_robot[:2], angles, segments_xy, max_range_m)
    hit = ranges < max_range_m
    return T_world_robot[:2] + ranges[hit, None] * np.column_stack(
        [np.cos(angles[hit]), np.sin(angles[hit])]
    )


def scan_map(segments_xy, poses, noise_m=0.0, seed=0, **laser):
    """A PointMap from scans at the given true poses (raw points, no downsampling), with
    optional seeded Gaussian noise on the points."""
    pts = np.vstack([raycast(segments_xy, np.asarray(T, float), **laser) for T in poses])
    rng = np.random.default_rng(seed)
    return PointMap(pts + rng.normal(0.0, noise_m, pts.shape) if noise_m > 0 else pts)


def t_junction():
    """Corridor y in [-1, 1] from x = -1 to x = 12, with an opening in the north wall at
    x in [4, 5.5] leading to a side corridor up to y = 7."""
    south = polyline(
        (-1, 1), (-1, -1), (12, -1), (12, 1), (5.5, 1), (5.5, 7), (4, 7), (4, 1), (-1, 1)
    )
    return south


def polyline(*xy):
    """Segments joining consecutive vertices."""
    v = np.asarray(xy, float)
    return np.hstack([v[:-1], v[1:]])


def l_corridor():
    """Corridor y in [-1, 1] from x = -1 east to x = 6; at x in [4, 6] it turns north to y = 8."""
    outer = polyline((-1, 1), (-1, -1), (6, -1), (6, 8), (4, 8))
    inner = polyline((4, 8), (4, 1), (-1, 1))
    return np.vstack([outer, inner])


def straight_corridor(length_m, half_width_m=1.0):
    return polyline(
        (0, half_width_m),
        (-1, half_width_m),
        (-1, -half_width_m),
        (length_m, -half_width_m),
        (length_m, half_width_m),
        (0, half_width_m),
    )


@pytest.fixture
def scenes():
    return SimpleNamespace(
        raycast=raycast,
        scan_map=scan_map,
        polyline=polyline,
        l_corridor=l_corridor,
        straight_corridor=straight_corridor,
        t_junction=t_junction,
    )
