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
    """``explore.price_once_per_map``: on, a grid's targets are priced from where the robot
    stood at the first decision on it, until the next grid; off, from the robot's pose of
    every step."""
    config = GntSlamConfig()
    config.explore.mapping = "ground-truth"
    config.explore.price_once_per_map = once
    mission = Mission(load_world("rooms"), config)
    held = moved = 0
    for _ in range(mission._spin_steps + 60):
        mission.step()
        T_now = mission.mapper.T_map_robot
        first = mission._pricing_pose(T_now)
        if once and mission._pricing_pose(T_now + [0.5, 0.0, 0.0]) is first:
            held += 1
        if not np.array_equal(first, T_now):
            moved += 1
    if once:
        assert held == 60 + mission._spin_steps and moved > 0
    else:
        assert moved == 0
