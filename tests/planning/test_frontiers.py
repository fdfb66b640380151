"""Frontier detection and explore_lite-style selection by path cost."""

import numpy as np
import pytest

from gnt_slam.config import FrontierConfig
from gnt_slam.planning.frontiers import choose_frontier, find_frontiers
from gnt_slam.planning.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from gnt_slam.planning.paths import DistanceField


def _never(_xy):
    return False


def test_half_seen_corridor_frontier_at_range_boundary(scene, planning_config):
    # corridor 12 x 4 m, seen from (2, 2) with a 5 m laser: known up to x ~ 6.6-7
    kfs = scene.keyframes(scene.box(0.05, 0.05, 12.05, 4.05), [(2.0, 2.0, 0.0)],
                          max_range_m=5.0, n_beams=720)
    grid = OccupancyGrid.from_keyframes(kfs, planning_config, 5.0, 0.2)
    field = DistanceField(grid, planning_config, np.array([2.0, 2.0]))
    frontiers = find_frontiers(grid, field, FrontierConfig())
    assert len(frontiers) == 1
    f = frontiers[0]
    assert f.cells_xy[:, 0].min() > 6.3 and f.cells_xy[:, 0].max() < 7.2
    assert np.ptp(f.cells_xy[:, 1]) > 3.0  # spans the corridor
    assert 4.0 < f.distance_m < 5.2  # path to the goal cell just inside the boundary
    assert grid.traversable_mask(f.goal_xy[None])[0]


def _two_opening_room(gain_cells=11):
    """Hand-drawn 10 x 10 m room (cells 10..109) with an internal wall at x = 6.05 up to
    y = 9; opening A in the bottom wall right of the internal wall, opening B in the left
    wall. Rows are y, columns x, 0.1 m cells."""
    state = np.full((120, 120), UNKNOWN, dtype=np.int8)
    state[9:111, 9:111] = OCCUPIED
    state[10:110, 10:110] = FREE
    state[10:90, 60] = OCCUPIED
    state[9, 62:62 + gain_cells] = UNKNOWN  # opening A
    state[50:61, 9] = UNKNOWN  # opening B (11 cells)
    return OccupancyGrid(state, np.zeros(2), 0.1, 0.3)


def test_frontier_cost_uses_path_not_straight_line(planning_config):
    grid = _two_opening_room()
    robot_xy = np.array([5.0, 1.5])
    field = DistanceField(grid, planning_config, robot_xy)
    frontiers = find_frontiers(grid, field, FrontierConfig())
    assert len(frontiers) == 2
    a = min(frontiers, key=lambda f: f.centroid_xy[1])  # bottom opening
    b = max(frontiers, key=lambda f: f.centroid_xy[1])
    assert np.hypot(*(a.centroid_xy - robot_xy)) < np.hypot(*(b.centroid_xy - robot_xy))
    assert a.distance_m > 14.0 and b.distance_m < 6.5  # around the wall vs direct
    chosen = choose_frontier(frontiers, FrontierConfig(), _never)
    assert chosen is b


def test_blacklist_and_gain_scale(planning_config):
    grid = _two_opening_room(gain_cells=21)
    field = DistanceField(grid, planning_config, np.array([5.0, 1.5]))
    cfg = FrontierConfig()
    frontiers = find_frontiers(grid, field, cfg)
    b = choose_frontier(frontiers, cfg, _never)
    a = next(f for f in frontiers if f is not b)
    # a failure at b's goal moves b's goal along its cells, at least 0.5 m away ...
    near_goal = lambda xy: np.hypot(*(xy - b.goal_xy)) < 0.5  # noqa: E731
    moved = choose_frontier(frontiers, cfg, near_goal)
    assert moved.label == b.label and np.hypot(*(moved.goal_xy - b.goal_xy)) >= 0.5
    assert moved.distance_m >= b.distance_m
    # ... and when every cell of b is excluded, a is chosen
    near_b = lambda xy: np.hypot(*(b.cells_xy - xy).T).min() < 0.6  # noqa: E731
    assert choose_frontier(frontiers, cfg, near_b).label == a.label
    assert choose_frontier(frontiers, cfg, lambda xy: True) is None
    greedy = FrontierConfig(potential_scale=1.0, gain_scale=20.0)
    big_first = choose_frontier(find_frontiers(grid, field, greedy), greedy, _never)
    assert big_first.centroid_xy[1] < 1.0  # opening A (its end cells are in the inflation)
    assert 17 <= big_first.n_cells <= 21
    assert big_first.cost == pytest.approx(big_first.distance_m - 20.0 * big_first.size_m)


def test_min_frontier_size_and_unreachable(planning_config):
    state = np.full((100, 100), FREE, dtype=np.int8)
    state[0, :] = state[-1, :] = state[:, 0] = state[:, -1] = OCCUPIED
    state[50, 50:52] = UNKNOWN  # a two-cell hole in open space
    state[20:25, 80] = OCCUPIED  # a sealed pocket: unknown cells behind closed walls
    grid = OccupancyGrid(state, np.zeros(2), 0.1, 0.3)
    field = DistanceField(grid, planning_config, np.array([2.0, 2.0]))
    assert find_frontiers(grid, field, FrontierConfig(min_frontier_size_m=0.3)) == []
    small = find_frontiers(grid, field, FrontierConfig(min_frontier_size_m=0.1))
    assert len(small) == 1 and small[0].n_cells == 2
    field_far = DistanceField(grid, planning_config, np.array([50.0, 50.0]))  # off the grid
    assert find_frontiers(grid, field_far, FrontierConfig(min_frontier_size_m=0.1)) == []


def test_goal_at_centroid_option(planning_config):
    grid = _two_opening_room(gain_cells=21)
    field = DistanceField(grid, planning_config, np.array([5.0, 1.5]))
    cfg = FrontierConfig(goal_at_centroid=True)
    for f in find_frontiers(grid, field, cfg):
        assert np.hypot(*(f.goal_xy - f.centroid_xy)) < 0.25
        assert grid.traversable_mask(f.goal_xy[None])[0]
