"""The completion test: no frontier left is complete; frontiers left that the navigator gave
up on are not (the run ends stuck), after the blacklist's one more chance."""

import numpy as np

from gnt_slam.config import FrontierConfig, PlanningConfig
from gnt_slam.explore.base import DecisionContext
from gnt_slam.explore.completion import FrontierSearch
from gnt_slam.planning.navigator import NavStatus
from gnt_slam.planning.paths import DistanceField

ROBOT_XY = np.array([4.0, 2.0])


def _ctx(grid, blacklisted: bool) -> DecisionContext:
    field = DistanceField(grid, PlanningConfig(), ROBOT_XY)
    return DecisionContext(
        step=100, T_map_robot=np.array([*ROBOT_XY, 0.0]), grid=grid,
        nav_status=NavStatus.IDLE,
        path_cost=lambda xy: np.hypot(*(np.reshape(xy, (-1, 2)) - ROBOT_XY).T),
        dist_field=lambda: field, is_blacklisted=lambda xy: blacklisted,
        forgive_blacklist=lambda: True)


def test_no_frontier_left_is_complete(walled_room):
    search = FrontierSearch(FrontierConfig(), 0.5)
    assert search.next_frontier(_ctx(walled_room(with_pocket=False), blacklisted=False)) is None
    assert search.complete and search.given_up == 0


def test_a_frontier_left_that_the_navigator_gave_up_on_is_not_complete(walled_room):
    search = FrontierSearch(FrontierConfig(), 0.5)
    grid = walled_room(with_pocket=True)
    assert search.next_frontier(_ctx(grid, blacklisted=False)) is not None
    assert search.complete  # a usable frontier: the search goes on, nothing given up
    assert search.next_frontier(_ctx(grid, blacklisted=True)) is None  # nothing to go to ...
    assert search.given_up == 1 and not search.complete  # ... but it is not complete
