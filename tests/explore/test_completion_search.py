"""The completion test: no frontier left is complete; frontiers left that the navigator gave
up on are not (the run ends stuck), after the blacklist's one more chance."""

from dataclasses import replace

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


def test_a_robot_its_planners_margin_cuts_off_from_its_map_is_not_complete():
    """No frontier the planner reaches, but the robot's body reaches the unseen half through a
    doorway narrower than the planner's margin: not complete (the mission ends stuck); behind
    a closed wall the same room is complete."""
    robot_xy = np.array([2.5, 3.0])
    for doorway, complete in ((True, False), (False, True)):
        grid = _split_room(doorway)
        field = DistanceField(grid, PlanningConfig(), robot_xy)
        ctx = DecisionContext(step=100, T_map_robot=np.array([*robot_xy, 0.0]), grid=grid,
                              nav_status=NavStatus.IDLE, path_cost=lambda xy: np.zeros(len(xy)),
                              dist_field=lambda field=field: field,
                              is_blacklisted=lambda xy: False)
        search = FrontierSearch(FrontierConfig(), 0.5, body_margin_m=0.1)
        assert search.next_frontier(ctx) is None
        assert search.complete == complete and (search.cut_off > 0) == (not complete)


def test_the_robot_tries_its_own_way_through_the_pinch_once():
    """The narrow doorway of the split room: the search offers a try at a place just beyond it
    (the recovery), reachable when the grid is planned with the robot's own clearance and not
    with the planner's margin; the try runs until the navigator reached or gave up its goal,
    and once tried, that side of the pinch is not offered again."""
    robot_xy = np.array([2.5, 3.0])
    grid = _split_room(True)
    ctx = DecisionContext(step=100, T_map_robot=np.array([*robot_xy, 0.0]), grid=grid,
                          nav_status=NavStatus.IDLE, path_cost=lambda xy: np.zeros(len(xy)),
                          dist_field=lambda: DistanceField(grid, PlanningConfig(), robot_xy),
                          is_blacklisted=lambda xy: False)
    search = FrontierSearch(FrontierConfig(), 0.5, body_margin_m=0.1)
    assert search.next_frontier(ctx) is None and not search.complete
    squeeze = search.pinch(grid)
    pinch_xy = squeeze.goal_xy
    assert squeeze.squeeze and 4.2 < pinch_xy[0] < 5.0 and 2.6 < pinch_xy[1] < 3.5
    cell = grid.world_to_cell(pinch_xy)[0]
    assert not np.isfinite(DistanceField(grid, PlanningConfig(), robot_xy).cost[tuple(cell)])
    body = DistanceField(grid.squeezed(0.1), PlanningConfig(), robot_xy)
    assert np.isfinite(body.cost[tuple(cell)])
    assert search.trying(replace(ctx, nav_status=NavStatus.MOVING)).goal_xy is pinch_xy
    assert search.trying(replace(ctx, nav_status=NavStatus.STUCK)) is None  # given up
    assert search.next_frontier(ctx) is None and search.pinch(grid) is None  # tried once


def test_a_pinch_the_robot_was_stopped_in_during_its_try_no_longer_keeps_the_run_open():
    """Contact cells across the doorway: drawn before any try (a doorway grazed on the way)
    they change nothing, the run stays open; drawn during the try (the live scan stopped the
    robot), the body is not taken to fit there and the split room is complete. Cells the
    robot drove through stay open whatever the contacts: the unseen half is a frontier."""
    robot_xy = np.array([2.5, 3.0])
    base = _split_room(True)
    contact = np.zeros(base.shape, bool)
    contact[27:34, 39:43] = True

    def ctx_of(grid, status=NavStatus.IDLE):
        field = DistanceField(grid, PlanningConfig(), robot_xy)
        return DecisionContext(step=100, T_map_robot=np.array([*robot_xy, 0.0]), grid=grid,
                               nav_status=status, path_cost=lambda xy: np.zeros(len(xy)),
                               dist_field=lambda: field, is_blacklisted=lambda xy: False)

    def grid_with(contact_cells, driven=None):
        return OccupancyGrid(base.state, base.origin_xy, 0.1, 0.4, lethal_m=0.35,
                             contact=contact_cells, driven=driven)

    grazed = FrontierSearch(FrontierConfig(), 0.5, body_margin_m=0.1)
    assert grazed.next_frontier(ctx_of(grid_with(contact))) is None and not grazed.complete
    search = FrontierSearch(FrontierConfig(), 0.5, body_margin_m=0.1)
    assert search.next_frontier(ctx_of(base)) is None and search.pinch(base) is not None
    assert search.trying(ctx_of(grid_with(contact), NavStatus.STUCK)) is None  # stopped
    assert search.next_frontier(ctx_of(grid_with(contact))) is None and search.complete
    driven = FrontierSearch(FrontierConfig(), 0.5, body_margin_m=0.1)
    assert driven.next_frontier(ctx_of(grid_with(contact, driven=contact))) is not None
