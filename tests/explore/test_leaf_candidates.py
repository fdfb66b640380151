"""Every open leaf is a chase candidate, in sight or not, at the viewpoint of its own last
sighting: a leaf hidden under a merged gap is reached on the map, not through the merged gap
(which, after a missed merge, may lie anywhere)."""

import numpy as np

from gnt_slam.config import GapConfig, GntConfig, PlanningConfig
from gnt_slam.explore.base import DecisionContext
from gnt_slam.explore.chase import Chase
from gnt_slam.explore.gnt_strategy import GntStrategy
from gnt_slam.explore.viewpoint import gap_viewpoint
from gnt_slam.planning.navigator import NavStatus
from tests.gnt.conftest import ScriptedTracker
from tests.planning.conftest import grid_from_state


def _context(step, gaps, events=()):
    grid = grid_from_state(np.full((200, 200), -1, dtype=np.int8))  # unseen 20 x 20 m
    robot = np.array([10.0, 10.0, 0.0])
    return DecisionContext(
        step=step, T_map_robot=robot, grid=grid, nav_status=NavStatus.IDLE,
        path_cost=lambda xy: np.hypot(*(np.reshape(xy, (-1, 2)) - robot[:2]).T),
        dist_field=lambda: None, is_blacklisted=lambda xy: False,
        gaps=gaps, events=list(events))


def _shift(gaps):
    for g in gaps:  # the scripted gaps round the origin, moved round the robot at (10, 10)
        g.mean_xy = g.mean_xy + 10.0
    return gaps


def test_leaves_under_a_merged_gap_are_candidates_at_their_last_sighting():
    planning = PlanningConfig()
    # the pure tree (no frontier search): the map here is all unseen, with no field to search
    strategy = GntStrategy(GntConfig(), GapConfig(), planning, 0.2)
    tracker = ScriptedTracker(list("LRL"))
    strategy.tree.apply(0, [], [])
    first = _shift(tracker.gaps())
    strategy.tree.apply(1, [], first)
    robot_xy = np.array([10.0, 10.0])
    for g in first:
        strategy._sighting_xy[g.id] = robot_xy.copy()
    tracker.step = 2
    merge = tracker.merge(1, 2)  # leaves 1 and 2 now hidden under the merged gap 4
    now = _shift(tracker.gaps())
    strategy.tree.apply(2, [merge], now)
    assert set(strategy.tree.visible_ids()) == {3, 4}

    ctx = _context(3, now, [merge])
    strategy.judge.start_step(ctx.grid, robot_xy)
    candidates = {c.gap_id: c for c in strategy._candidates(ctx, {g.id: g for g in now})}
    assert set(candidates) == {1, 2, 3}  # the leaves, not the merged gap
    last = strategy.tree.last_seen(1)
    expected = gap_viewpoint(last, robot_xy, planning.viewpoint_offset_m, strategy._aside_m)
    np.testing.assert_allclose(candidates[1].goal_xy, expected)

    # chasing a hidden leaf drives to that viewpoint, fixed while the leaf is out of sight
    strategy.chase.target = None
    strategy._choose(ctx, {g.id: g for g in now})
    target = strategy.chase.target
    goal = strategy._chase_goal({g.id: g for g in now})
    np.testing.assert_allclose(goal, candidates[target].goal_xy)


def test_a_leaf_is_worth_its_shadow_or_with_the_option_all_the_space_behind_its_gap():
    from types import SimpleNamespace

    from gnt_slam.explore.hidden import HiddenRegion, SpaceBehind
    from gnt_slam.explore.hidden_judge import HiddenRegionJudge

    grid = grid_from_state(np.full((50, 50), -1, dtype=np.int8))
    mask = np.zeros((30, 30), dtype=bool)
    mask[:10, :] = True  # 300 cells behind the gap: 3 m^2 at 10 cm
    judge = HiddenRegionJudge(8.0, 0.25)
    judge._judged = lambda grid, gap, from_xy: SimpleNamespace(  # a shadow of 1 m^2
        region=HiddenRegion(0.5, 1.0), behind=SpaceBehind(np.zeros(2, int), mask, grid.origin_xy))
    gap = ScriptedTracker(list("L")).gaps()[0]
    assert judge.gain_m2(grid, gap, np.zeros(2)) == 1.0
    assert abs(judge.gain_m2(grid, gap, np.zeros(2), whole_space=True) - 3.0) < 1e-9


def test_the_strategy_weighs_leaves_by_the_gain_its_config_names():
    config = GntConfig()
    config.chase.leaf_gain_behind = True
    strategy = GntStrategy(config, GapConfig(), PlanningConfig(), 0.2)
    asked = []
    strategy.judge.gain_m2 = lambda grid, gap, from_xy, whole: asked.append(whole) or 1.0
    strategy.judge.space = lambda grid, gap, from_xy: None
    tracker = ScriptedTracker(list("LR"))
    strategy.tree.apply(0, [], [])
    gaps = _shift(tracker.gaps())
    strategy.tree.apply(1, [], gaps)
    ctx = _context(2, gaps)
    strategy._candidates(ctx, {g.id: g for g in gaps})
    assert asked and all(asked)


def test_tree_events_replan_at_the_maps_rate_unless_they_touch_the_chase_or_bring_a_target():
    from types import SimpleNamespace

    from gnt_slam.gaps.types import EventKind, GapEvent

    def due(strategy, events, map_changed):
        strategy._events_pending = bool(events)
        return strategy._events_due(SimpleNamespace(events=events), map_changed)

    strategy = GntStrategy(GntConfig(), GapConfig(), PlanningConfig(), 0.2)
    strategy.chase, strategy._branch = Chase(5, 0), {5, 8}
    elsewhere = [GapEvent(EventKind.DISAPPEAR, 3, before=(9,)),
                 GapEvent(EventKind.MERGE, 3, before=(1, 2), after=(10,))]
    assert not due(strategy, elsewhere, map_changed=False)  # waits for the next map
    assert due(strategy, elsewhere, map_changed=True)
    assert not due(strategy, [], map_changed=True)  # no event: the map alone is step 3's
    for now in ([GapEvent(EventKind.DISAPPEAR, 3, before=(5,))],  # the chase's own gap
                [GapEvent(EventKind.MERGE, 3, before=(8, 3), after=(11,))],  # its branch
                [GapEvent(EventKind.APPEAR, 3, after=(12,))],  # new targets
                [GapEvent(EventKind.SPLIT, 3, before=(4,), after=(13, 14))]):
        assert due(strategy, elsewhere + now, map_changed=False)
    strategy.config.chase.replan_every_event = True  # the old rule, every event at once
    assert due(strategy, elsewhere, map_changed=False)
