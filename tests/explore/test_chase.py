"""The chase policy's rules, each against a known answer."""

import itertools

import numpy as np
import pytest

from gnt_slam.config import ChaseConfig
from gnt_slam.explore.chase import Candidate, ChasePolicy, tour_order

ROBOT = np.zeros(2)


def cand(i, xy, cost=None, area=1.0, branch=False):
    xy = np.asarray(xy, float)
    return Candidate(i, xy, float(np.hypot(*xy)) if cost is None else cost, area, branch)


def policy(**kw):
    cfg = {"tour": False, "hysteresis": 0.0, "utility": False, "depth_first": True, **kw}
    return ChasePolicy(ChaseConfig(**cfg), offset_m=1.0)


def test_utility_prefers_more_unseen_area_per_metre():
    near_small, far_big = cand(1, [2, 0], area=1.0), cand(2, [5, 0], area=10.0)
    assert policy(utility=True).choose([near_small, far_big], None, ROBOT).gap_id == 2  # 10/6
    assert policy(utility=False).choose([near_small, far_big], None, ROBOT).gap_id == 1  # > 1/3


def test_unreachable_candidates_are_never_chosen():
    assert policy().choose([cand(1, [1, 0], cost=np.inf)], None, ROBOT) is None


def test_depth_first_finishes_the_branch_before_crossing_the_building():
    other, branch = cand(1, [1, 0], area=5.0), cand(2, [9, 0], area=1.0, branch=True)
    assert policy().choose([other, branch], None, ROBOT).gap_id == 2
    assert policy(depth_first=False).choose([other, branch], None, ROBOT).gap_id == 1


def test_hysteresis_keeps_the_chase_unless_a_much_better_leaf_appears():
    current, slightly_better = cand(1, [3, 0]), cand(2, [2.5, 0])  # scores 1/4 vs 1/3.5
    sticky = policy(hysteresis=0.5)
    assert sticky.choose([current, slightly_better], 1, ROBOT).gap_id == 1
    assert policy().choose([current, slightly_better], 1, ROBOT).gap_id == 2
    much_better = cand(3, [0.2, 0])  # 1/1.2: more than 1.5x the current's 1/4
    assert sticky.choose([current, much_better], 1, ROBOT).gap_id == 3


def _open_path_m(points, order):
    route = [ROBOT, *(points[k] for k in order)]
    return sum(np.hypot(*(b - a)) for a, b in zip(route[:-1], route[1:], strict=True))


@pytest.mark.parametrize("seed", range(5))
def test_tour_is_as_short_as_the_best_order_on_small_sets(seed):
    """Greedy + 2-opt against brute force over all orders (6 leaves, straight-line costs)."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-10, 10, (6, 2))
    cands = [cand(i, p) for i, p in enumerate(points)]
    order = tour_order(cands, ROBOT)
    assert sorted(order) == list(range(6))
    best = min(_open_path_m(points, p) for p in itertools.permutations(range(6)))
    assert _open_path_m(points, order) <= 1.1 * best


def test_tour_goes_along_a_corridor_instead_of_to_the_nearest_end():
    """Leaves at x = -1, 2, 4, 6: nearest-first goes to -1 first and back; the shortest open
    tour starts at -1 too (-1 then 2..6: 1 + 7 = 8 m vs 6 + 7 = 13 m from the far end)."""
    points = np.array([[-1.0, 0], [2.0, 0], [4.0, 0], [6.0, 0]])
    order = tour_order([cand(i, p) for i, p in enumerate(points)], ROBOT)
    assert order == [0, 1, 2, 3]
    points = np.array([[-4.0, 0], [1.0, 0], [2.0, 0], [3.0, 0]])
    order = tour_order([cand(i, p) for i, p in enumerate(points)], ROBOT)
    assert order == [1, 2, 3, 0]  # right first: 3 + 7 = 10 m; left first: 4 + 7 = 11 m


def test_the_tour_takes_in_a_small_target_beside_the_robot_before_the_big_far_ones():
    """Eight rooms' worth of unseen area 10-17 m ahead, a pocket of a robot's footprint 1 m
    behind: by utility the pocket ranks last, out of the tour's best eight; with
    ``tour_nearest`` it is in the tour as one of the nearest, and visiting it first saves the
    return trip at the end."""
    far = [cand(i, [10.0 + i, 0.0], area=20.0) for i in range(8)]
    pocket = cand(99, [-1.0, 0.0], area=0.25)
    tour = policy(tour=True, utility=True, depth_first=False, tour_candidates=8,
                  tour_nearest=True)
    assert tour.choose([*far, pocket], None, ROBOT).gap_id == 99
    best_only = policy(tour=True, utility=True, depth_first=False, tour_candidates=8)
    assert best_only.choose([*far, pocket], None, ROBOT).gap_id == 0
    assert policy(utility=True, depth_first=False).choose([*far, pocket], None, ROBOT).gap_id == 0


def _latency_m3(points, gains, order):
    route = [ROBOT, *(points[k] for k in order)]
    arrival = np.cumsum([np.hypot(*(b - a)) for a, b in zip(route[:-1], route[1:], strict=True)])
    return float(np.dot([gains[k] for k in order], arrival))


@pytest.mark.parametrize("seed", range(5))
def test_latency_tour_is_near_the_best_order_on_small_sets(seed):
    """Ratio greedy + 2-opt against brute force over all orders of 6 stops: the sum of each
    stop's gain x the path until it is reached."""
    rng = np.random.default_rng(seed)
    points, gains = rng.uniform(-10, 10, (6, 2)), rng.uniform(0.25, 30.0, 6)
    cands = [cand(i, p, area=a) for i, (p, a) in enumerate(zip(points, gains, strict=True))]
    order = tour_order(cands, ROBOT, gains, "latency")
    assert sorted(order) == list(range(6))
    best = min(_latency_m3(points, gains, p) for p in itertools.permutations(range(6)))
    assert _latency_m3(points, gains, order) <= 1.1 * best


def test_latency_tour_takes_the_big_room_behind_before_the_pockets_ahead():
    """Pockets at x = 1, 2, 3 (0.25 m^2 each), a room of 40 m^2 at x = -4: the shortest tour
    takes the pockets first (3 + 7 = 10 m against 4 + 7 = 11 m) and reaches the room after
    10 m; by gain x path the room comes first (4 m), the pockets after."""
    points = np.array([[-4.0, 0], [1.0, 0], [2.0, 0], [3.0, 0]])
    gains = np.array([40.0, 0.25, 0.25, 0.25])
    cands = [cand(i, p, area=a) for i, (p, a) in enumerate(zip(points, gains, strict=True))]
    assert tour_order(cands, ROBOT) == [1, 2, 3, 0]
    assert tour_order(cands, ROBOT, gains, "latency") == [0, 1, 2, 3]
    assert policy(tour=True, utility=True, depth_first=False,
                  tour_objective="latency").choose(cands, None, ROBOT).gap_id == 0
