"""Completion of GNT exploration in the full loop (issue 5), with ground-truth poses so that
only the tree and the gap logic are under test."""

import networkx as nx
import numpy as np
import pytest

from gnt_slam.config import GntSlamConfig
from gnt_slam.explore.mission import Mission
from gnt_slam.world import load_world


def gnt_mission(world: str, map_aware: bool = True, fallback: bool = False,
                frontiers: bool = True) -> Mission:
    config = GntSlamConfig()
    config.explore.mapping = "ground-truth"
    config.gnt.map_aware_primitives = map_aware
    config.gnt.frontier_fallback = fallback
    config.gnt.chase.frontiers = frontiers
    return Mission(load_world(world), config)


def fallback_coverages(mission: Mission) -> list[float]:
    """Coverage at every step the robot drove to a frontier."""
    return [r.coverage for r in mission.recorder.steps if r.target == "frontier"]


@pytest.mark.slow
def test_simply_connected_world_is_explored_by_the_tree_alone():
    """The tree explores the world: with frontiers only as a fallback (``gnt.chase.frontiers``
    off), before the world is 95 % covered it drives to one at most 1 % of the steps (1 of 399
    with the tour: the step between a leaf closed by the map and the next gap's confirmation);
    the run ends by the map's completion test (no reachable frontier left) with every leaf of
    the tree closed (by the map seeing its hidden space, or by its gap disappearing), none
    unresolved."""
    mission = gnt_mission("paper_corridor", fallback=True, frontiers=False)
    assert mission.run(1500) == "complete"
    tree = mission.strategy.tree
    early = sum(c < 0.95 for c in fallback_coverages(mission))
    assert early <= 0.01 * mission.state.step
    closed = mission.strategy.leaves_closed_by
    assert closed["unresolved"] == len(tree.non_primitive_leaves()) + len(tree.orphans) == 0
    assert closed["map"] > 0
    assert mission.coverage.coverage >= 0.95


@pytest.mark.slow
def test_loop_world_terminates_with_map_aware_primitives():
    """A world with a loop: merges the tracker misses lose leaves (the paper's failure mode);
    the map makes the leaves it saw primitive and the fallback visits what the tree lost, so
    the run ends complete with no leaf unresolved. (The fallback's share of the steps is
    reported, not bounded: 91 of 476 here, see the issue 12 note.)"""
    mission = gnt_mission("loop", map_aware=True, fallback=True)
    assert mission.run(3000) == "complete"
    tree = mission.strategy.tree
    assert any(e["kind"] == "relabel" for e in tree.event_log)  # the map made leaves primitive
    closed = mission.strategy.leaves_closed_by
    assert closed["map"] > 0 and closed["unresolved"] == 0
    assert mission.coverage.coverage >= 0.95


@pytest.mark.slow
def test_classic_tree_in_the_loop_world_stops_with_open_leaves_out_of_sight():
    """Without map-aware primitives (the paper's tree, no frontier fallback) the loop world
    cannot be finished: gaps dropped by missed merges round the block are orphaned, and a
    merged gap that hides open leaves is chased again and again at one place until the place
    memory refuses it; the tree then has nothing to chase and open leaves it cannot close.
    The robot does see the ring (a gap that appears is judged from the map, which filters the
    faux ones), but the run stops by itself "stuck" (no target, and the tree is not complete),
    long before the step cap; the note on issue 5 explains it."""
    mission = gnt_mission("loop", map_aware=False, fallback=False)
    max_steps = 1500
    assert mission.run(max_steps) == "stuck"
    assert mission.state.step < max_steps // 2
    tree, closed = mission.strategy.tree, mission.strategy.leaves_closed_by
    kinds = {e["kind"] for e in tree.event_log}
    assert {"merge", "split", "repair"} <= kinds and "relabel" not in kinds
    assert tree.repairs >= 1 and closed["map"] == 0 and closed["tree"] > 0
    # the tree knows it is not done: its open leaves are counted, and are orphans or lie under
    # a visible gap whose place was chased max_chases_per_place times (so nothing is chosen)
    open_leaves = set(tree.non_primitive_leaves()) | set(tree.orphans)
    assert not tree.is_complete() and len(tree.orphans) >= 1
    assert closed["unresolved"] == len(tree.non_primitive_leaves()) + len(tree.orphans)
    gaps = {g.id: g for g in mission.gap_result.gaps}
    places, hiding = mission.strategy.places, set()
    for gap_id in tree.visible_ids():
        hidden = open_leaves & ({gap_id} | nx.descendants(tree.graph, gap_id))
        if hidden:
            assert not places.allows(gaps[gap_id].mean_xy) and not places.failed_xy
            hiding |= hidden
    assert hiding | set(tree.orphans) == open_leaves


@pytest.mark.parametrize("once", [False, True])
def test_targets_are_priced_from_the_first_decision_on_a_grid_when_asked(once):
    """``explore.price_once_per_map``: on, every price the strategy asks for on one grid comes
    from one pose, carried to the robot's position of the moment, and a new grid moves it;
    off, every price comes from the robot's pose of the moment (the navigator's calls as the
    mission makes them)."""
    config = GntSlamConfig()
    config.explore.mapping = "ground-truth"
    config.explore.price_once_per_map = once
    mission = Mission(load_world("rooms"), config)
    calls = []  # (grid, pose priced from, robot position then)
    priced = mission.nav.path_cost_from

    def recording(T_from, grid, now_xy=None):
        calls.append((grid, np.array(T_from, dtype=float), np.array(now_xy, dtype=float)))
        return priced(T_from, grid, now_xy=now_xy)

    mission.nav.path_cost_from = recording
    for _ in range(mission._spin_steps + 80):
        mission.step()
    assert len({id(grid) for grid, _, _ in calls}) >= 3
    carried = sum(not np.array_equal(T_from[:2], now_xy) for _, T_from, now_xy in calls)
    if not once:
        assert carried == 0
        return
    assert carried > 0
    poses_by_grid: dict[int, set] = {}
    for grid, T_from, _ in calls:
        poses_by_grid.setdefault(id(grid), set()).add(tuple(T_from))
    assert all(len(poses) == 1 for poses in poses_by_grid.values())
    assert len({poses.pop() for poses in poses_by_grid.values()}) >= 2
