"""A frontier is worth the unseen space behind it, less what an open leaf already claims."""

import numpy as np

from gnt_slam.config import FrontierConfig, PlanningConfig
from gnt_slam.explore.frontier_targets import frontier_gain_m2
from gnt_slam.explore.hidden import SpaceBehind
from gnt_slam.planning.frontiers import find_frontiers
from gnt_slam.planning.occupancy import UNKNOWN
from gnt_slam.planning.paths import DistanceField

RES_M = 0.1


def _pocket_frontier(grid):
    field = DistanceField(grid, PlanningConfig(), np.array([4.0, 2.0]))
    frontiers = find_frontiers(grid, field, FrontierConfig())
    assert len(frontiers) == 1  # the walls close everything else
    return frontiers[0]


def test_a_frontier_is_worth_the_unknown_open_space_behind_it(walled_room):
    grid = walled_room()
    gain = frontier_gain_m2(grid, _pocket_frontier(grid), 8.0)
    # the open part of the pocket: cells farther than the lethal radius from its walls
    open_cells = (grid.open & (grid.state == UNKNOWN))[50:70, 20:50].sum()
    assert open_cells > 0
    assert abs(gain - open_cells * RES_M**2) <= 0.25  # the opening's open cells at most
    assert gain < 6.0  # never the outside of the building, nor the pocket's wall cells


def test_space_a_leaf_claims_is_not_counted_again_for_a_frontier(walled_room):
    grid = walled_room()
    frontier = _pocket_frontier(grid)
    whole = frontier_gain_m2(grid, frontier, 8.0)
    left = np.zeros((20, 15), dtype=bool)  # a leaf claims the pocket's left half, x 2-3.5
    left[:, :] = True
    claimed = SpaceBehind(np.array([50, 20]), left)
    rest = frontier_gain_m2(grid, frontier, 8.0, [claimed])
    in_left = (grid.open & (grid.state == UNKNOWN))[50:70, 20:35].sum() * RES_M**2
    assert in_left > 1.0
    assert abs(rest - (whole - in_left)) < 1e-9
    everything = SpaceBehind(np.array([0, 0]), np.ones(grid.shape, dtype=bool))
    assert frontier_gain_m2(grid, frontier, 8.0, [everything]) == 0.0
