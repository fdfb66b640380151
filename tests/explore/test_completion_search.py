"""The completion test: no frontier left is complete; frontiers left that the navigator gave
up on are not (the run ends stuck), after the blacklist's one more chance."""

import numpy as np

from gnt_slam.config import FrontierConfig, PlanningConfig
from gnt_slam.explore.base import DecisionContext
from gnt_slam.explore.completion import FrontierSearch
from gnt_slam.planning.navigator import NavStatus
from gnt_slam.planning.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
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


def _split_room(doorway: bool) -> OccupancyGrid:
    """The seen room x 1-7, y 1-5, split by a wall at x = 4.0-4.2; with ``doorway`` a 0.5 m gap
    in it (y 2.8-3.3: clearance 0.3 m, above a 0.25 m body, below the 0.35 m lethal radius);
    the right half's far end (x 6-7) unseen."""
    state = np.full((60, 80), UNKNOWN, dtype=np.int8)
    state[9:51, 9:71] = OCCUPIED
    state[10:50, 10:70] = FREE
    state[10:50, 40:42] = OCCUPIED
    if doorway:
        state[28:33, 40:42] = FREE
    state[10:50, 60:70] = UNKNOWN
    return OccupancyGrid(state, np.zeros(2), 0.1, 0.4, lethal_m=0.35)


def test_frontiers_beyond_the_planners_margin_are_reported_and_a_driven_doorway_is_open():
    """No frontier the planner reaches, but the robot's body reaches the unseen half through a
    doorway narrower than the planner's margin: the run is complete, with the cut-off frontier
    reported; behind a closed wall nothing is reported. Had the robot driven through the
    doorway (its centre's cells), the unseen half is a frontier to go to."""
    robot_xy = np.array([2.5, 3.0])

    def search_in(grid):
        field = DistanceField(grid, PlanningConfig(), robot_xy)
        ctx = DecisionContext(step=100, T_map_robot=np.array([*robot_xy, 0.0]), grid=grid,
                              nav_status=NavStatus.IDLE, path_cost=lambda xy: np.zeros(len(xy)),
                              dist_field=lambda: field, is_blacklisted=lambda xy: False)
        search = FrontierSearch(FrontierConfig(), 0.5, body_margin_m=0.1)
        return search, search.next_frontier(ctx)

    for doorway in (True, False):
        search, frontier = search_in(_split_room(doorway))
        assert frontier is None and search.complete and (search.cut_off > 0) == doorway
    base = _split_room(True)
    driven = np.zeros(base.shape, bool)
    driven[30, 20:50] = True  # the robot's path through the doorway
    grid = OccupancyGrid(base.state, base.origin_xy, 0.1, 0.4, lethal_m=0.35, driven=driven)
    assert search_in(grid)[1] is not None


def test_a_frontier_that_hides_nothing_is_closed_by_the_map_not_given_up(walled_room):
    """GNT's test of what a frontier hides (``worth``): a frontier it rejects is neither a
    target nor, blacklisted, a reason to call the run stuck; without the test the same
    blacklisted frontier leaves the run incomplete."""
    grid = walled_room(with_pocket=True)
    search = FrontierSearch(FrontierConfig(), 0.5)
    assert search.frontiers(_ctx(grid, blacklisted=True), worth=lambda f: False) == []
    assert search.hiding_nothing == 1 and search.given_up == 0 and search.complete
    assert search.frontiers(_ctx(grid, blacklisted=True)) == []
    assert search.hiding_nothing == 1 and search.given_up == 1 and not search.complete
