"""A frontier is worth the unseen space behind it, less what an open leaf already claims."""

import numpy as np

from gnt_slam.config import FrontierConfig, GntConfig, PlanningConfig
from gnt_slam.explore.frontier_targets import frontier_gain_m2
from gnt_slam.explore.hidden import SpaceBehind
from gnt_slam.planning.frontiers import find_frontiers
from gnt_slam.planning.occupancy import OCCUPIED, UNKNOWN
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
    claimed = SpaceBehind(np.array([50, 20]), left, grid.origin_xy)
    rest = frontier_gain_m2(grid, frontier, 8.0, [claimed])
    in_left = (grid.open & (grid.state == UNKNOWN))[50:70, 20:35].sum() * RES_M**2
    assert in_left > 1.0
    assert abs(rest - (whole - in_left)) < 1e-9
    everything = SpaceBehind(np.array([0, 0]), np.ones(grid.shape, dtype=bool), grid.origin_xy)
    assert frontier_gain_m2(grid, frontier, 8.0, [everything]) == 0.0


def test_a_nook_the_robot_cannot_enter_is_worth_nothing(walled_room):
    """A 0.2 m deep nook in the room's top wall is a frontier (1.2 m of free cells border its
    unknown) but hides no open cell: GNT closes it by the map (gain under the leaves' floor),
    where the pocket behind the same opening is worth its floor area."""
    grid = walled_room(with_pocket=False)
    state = grid.state.copy()
    state[50:52, 30:42] = UNKNOWN  # the nook: two cell rows deep, behind the wall's line
    state[52, 29:43] = OCCUPIED  # its back wall
    nook_grid = type(grid)(state, grid.origin_xy, grid.resolution_m, 0.3)
    nook = _pocket_frontier(nook_grid)
    assert nook.size_m >= FrontierConfig().min_frontier_size_m  # explore_lite would visit it
    floor_m2 = GntConfig().chase.min_hidden_area_m2
    assert frontier_gain_m2(nook_grid, nook, 8.0) < floor_m2
    pocket_grid = walled_room(with_pocket=True)
    assert frontier_gain_m2(pocket_grid, _pocket_frontier(pocket_grid), 8.0) > 4 * floor_m2


def _decide_until_warm(grid):
    from gnt_slam.config import GapConfig
    from gnt_slam.explore.base import DecisionContext
    from gnt_slam.explore.gnt_strategy import GntStrategy
    from gnt_slam.planning.navigator import NavStatus

    robot_xy = np.array([4.0, 2.0])
    field = DistanceField(grid, PlanningConfig(), robot_xy)
    strategy = GntStrategy(GntConfig(), GapConfig(), PlanningConfig(),
                           frontier_config=FrontierConfig())
    for step in range(GntConfig().warmup_steps + 1):
        decision = strategy.decide(DecisionContext(
            step=step, T_map_robot=np.array([*robot_xy, 0.0]), grid=grid,
            nav_status=NavStatus.IDLE, path_cost=lambda xy: np.hypot(*(
                np.reshape(xy, (-1, 2)) - robot_xy).T),
            dist_field=lambda: field, is_blacklisted=lambda xy: False,
            forgive_blacklist=lambda: False, gaps=[], events=[]))
    return strategy, decision


def test_gnt_finishes_at_a_nook_and_goes_to_a_pocket(walled_room):
    """In the loop of the strategy: the nook's frontier is closed by the map and the run is
    complete; the pocket's is a target."""
    grid = walled_room(with_pocket=False)
    state = grid.state.copy()
    state[50:52, 30:42] = UNKNOWN
    state[52, 29:43] = OCCUPIED
    strategy, decision = _decide_until_warm(type(grid)(state, grid.origin_xy,
                                                       grid.resolution_m, 0.3))
    assert decision.done and decision.complete
    assert strategy.search.hiding_nothing == 1
    _, decision = _decide_until_warm(walled_room(with_pocket=True))
    assert not decision.done and decision.target == "frontier"


def test_the_frontier_in_progress_keeps_its_hysteresis_when_it_is_weighed_again(walled_room):
    """At each re-selection (explore_lite's planning rate) the frontier being driven to is
    weighed again as the target in progress: a rival a little better (within the policy's
    hysteresis) does not take over, a much better one does."""
    from gnt_slam.config import GapConfig
    from gnt_slam.explore.base import DecisionContext
    from gnt_slam.explore.chase import Candidate
    from gnt_slam.explore.gnt_strategy import GntStrategy
    from gnt_slam.planning.navigator import NavStatus

    grid, robot_xy = walled_room(), np.array([4.0, 2.0])
    strategy = GntStrategy(GntConfig(), GapConfig(), PlanningConfig(),
                           frontier_config=FrontierConfig())
    a_xy, b_xy = np.array([1.0, 5.0]), np.array([7.0, 5.0])
    rival = {"gain": 5.0}  # B's gain; A's is 10 at the same cost
    strategy._candidates = lambda ctx, gaps: []
    strategy._frontier_candidates = lambda ctx, fresh: [
        Candidate(-1, a_xy, 4.0, 10.0), Candidate(-2, b_xy, 4.0, rival["gain"])]

    def goal_at(step):
        return strategy.decide(DecisionContext(
            step=step, T_map_robot=np.array([*robot_xy, 0.0]), grid=grid,
            nav_status=NavStatus.MOVING, path_cost=lambda xy: np.hypot(*(
                np.reshape(xy, (-1, 2)) - robot_xy).T),
            dist_field=lambda: None, is_blacklisted=lambda xy: False,
            forgive_blacklist=lambda: False, gaps=[], events=[])).goal_xy

    every = FrontierConfig().reselect_every_steps
    assert np.allclose(goal_at(0), a_xy)
    rival["gain"] = 12.0  # 1.2 x A: within the hysteresis (1.5 x)
    assert all(np.allclose(goal_at(step), a_xy) for step in range(1, 3 * every))
    rival["gain"] = 20.0  # 2 x A
    assert np.allclose(goal_at(4 * every), b_xy)
