"""Rooms of the map: free space falls apart at doorways narrower than a door's width."""

import numpy as np

from gnt_slam.config import ChaseConfig
from gnt_slam.explore.chase import Candidate, ChasePolicy
from gnt_slam.explore.rooms import RoomMap, RoomsOfGrid
from gnt_slam.planning.occupancy import FREE, OCCUPIED, OccupancyGrid

RES_M = 0.1


def _two_rooms(opening_m: float) -> OccupancyGrid:
    """Two seen 4 x 4 m rooms (x 1-5 and 5.1-9.1, y 1-5) parted by a wall at x 5-5.1 with an
    opening of ``opening_m`` centred at y = 3."""
    state = np.full((60, 102), OCCUPIED, dtype=np.int8)
    state[10:50, 10:91] = FREE
    state[10:50, 50] = OCCUPIED
    half = int(round(opening_m / RES_M / 2))
    state[30 - half:30 + half, 50] = FREE
    return OccupancyGrid(state, np.zeros(2), RES_M, 0.3, lethal_m=0.25)


def test_a_doorway_parts_two_rooms_and_a_wide_opening_does_not():
    left, right = np.array([[3.0, 3.0]]), np.array([[7.0, 3.0]])
    door = RoomMap(_two_rooms(0.8))
    assert door.room_of(left)[0] > 0 and door.room_of(right)[0] > 0
    assert door.room_of(left)[0] != door.room_of(right)[0]
    wide = RoomMap(_two_rooms(2.0))
    assert wide.room_of(left)[0] == wide.room_of(right)[0] > 0


def test_a_goal_beside_a_wall_belongs_to_the_room_it_is_in():
    """The room of a cell is its nearest core's: a goal 0.35 m from the parting wall (x 5-5.1)
    is in its own room, not the one behind the wall."""
    rooms = RoomMap(_two_rooms(0.8))
    assert rooms.room_of(np.array([[4.65, 1.5]]))[0] == rooms.room_of(np.array([[3.0, 3.0]]))[0]
    assert rooms.room_of(np.array([[5.45, 1.5]]))[0] == rooms.room_of(np.array([[7.0, 3.0]]))[0]


def test_room_first_finishes_the_room_before_a_better_target_elsewhere():
    here = Candidate(1, np.array([1.0, 0.0]), 1.0, 1.0, in_room=True)
    better = Candidate(2, np.array([3.0, 0.0]), 3.0, 40.0)  # 40 / 4 against 1 / 2
    robot = np.zeros(2)
    assert ChasePolicy(ChaseConfig(room_first=True), 1.0).choose(
        [here, better], None, robot).gap_id == 1
    assert ChasePolicy(ChaseConfig(room_first=False), 1.0).choose(
        [here, better], None, robot).gap_id == 2
    # with no target in the room, the best anywhere
    assert ChasePolicy(ChaseConfig(room_first=True), 1.0).choose(
        [better], None, robot).gap_id == 2


def test_the_targets_in_the_robots_room_are_flagged():
    rooms = RoomsOfGrid()
    targets = [Candidate(1, np.array([4.0, 4.0]), 1.0, 1.0),
               Candidate(-1, np.array([8.0, 2.0]), 1.0, 1.0)]
    grid = _two_rooms(0.8)
    assert [c.in_room for c in rooms.mark(grid, np.array([2.0, 2.0]), targets)] == [True, False]
    assert [c.in_room for c in rooms.mark(grid, np.array([7.0, 4.0]), targets)] == [False, True]
    wide = _two_rooms(2.0)
    wide.version = grid.version + 1  # a new grid: segmented again
    assert [c.in_room for c in rooms.mark(wide, np.array([2.0, 2.0]), targets)] == [True, True]


def test_gnt_with_room_first_drives_to_the_target_in_its_room():
    """In the strategy's loop: a frontier in the robot's room is chosen over one worth ten
    times as much at the same cost behind the wall; without the rule, the better one."""
    from gnt_slam.config import FrontierConfig, GapConfig, GntConfig, PlanningConfig
    from gnt_slam.explore.base import DecisionContext
    from gnt_slam.explore.gnt_strategy import GntStrategy
    from gnt_slam.planning.navigator import NavStatus

    here_xy, there_xy = np.array([4.0, 4.0]), np.array([8.0, 2.0])

    def goal(room_first: bool) -> np.ndarray:
        config = GntConfig()
        config.chase.room_first = room_first
        strategy = GntStrategy(config, GapConfig(), PlanningConfig(),
                               frontier_config=FrontierConfig())
        strategy._candidates = lambda ctx, gaps: []
        strategy._frontier_candidates = lambda ctx, fresh: [
            Candidate(-1, here_xy, 3.0, 1.0), Candidate(-2, there_xy, 3.0, 10.0)]
        return strategy.decide(DecisionContext(
            step=0, T_map_robot=np.array([2.0, 2.0, 0.0]), grid=_two_rooms(0.8),
            nav_status=NavStatus.IDLE, path_cost=lambda xy: np.full(len(xy), 3.0),
            dist_field=lambda: None, is_blacklisted=lambda xy: False,
            forgive_blacklist=lambda: False, gaps=[], events=[])).goal_xy

    assert np.allclose(goal(True), here_xy)
    assert np.allclose(goal(False), there_xy)
