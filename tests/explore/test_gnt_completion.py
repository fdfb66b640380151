"""Completion of GNT exploration in the full loop (issue 5), with ground-truth poses so that
only the tree and the gap logic are under test."""

import networkx as nx
import pytest

from gnt_slam.config import GntSlamConfig
from gnt_slam.explore.mission import Mission
from gnt_slam.world import load_world


def gnt_mission(world: str, map_aware: bool = True, fallback: bool = False) -> Mission:
    config = GntSlamConfig()
    config.explore.mapping = "ground-truth"
    config.gnt.map_aware_primitives = map_aware
    config.gnt.frontier_fallback = fallback
    return Mission(load_world(world), config)


@pytest.mark.slow
def test_simply_connected_world_is_explored_by_the_tree_alone():
    """The tree alone (the frontier fallback is allowed but never needed) explores the world;
    the run ends by the map's completion test (no reachable frontier left). Leaves the tree
    could not close (faux gaps whose hidden space lies outside what the map can ever reach)
    are not hidden: they are counted as unresolved, in the tree and in the metrics."""
    mission = gnt_mission("paper_corridor", fallback=True)
    assert mission.run(1500) == "complete"
    tree = mission.strategy.tree
    assert mission.strategy.frontier_fallback_steps == 0  # the tree alone did it
    closed = mission.strategy.leaves_closed_by
    assert closed["unresolved"] == len(tree.non_primitive_leaves()) + len(tree.orphans)
    assert closed["tree"] > 0 and closed["map"] > 0
    assert mission.coverage.coverage >= 0.95


@pytest.mark.slow
def test_loop_world_terminates_with_map_aware_primitives():
    mission = gnt_mission("loop", map_aware=True, fallback=True)
    assert mission.run(3000) == "complete"
    tree = mission.strategy.tree
    assert any(e["kind"] == "relabel" for e in tree.event_log)  # the map made leaves primitive
    closed = mission.strategy.leaves_closed_by
    # the tree did most of the work: more leaves closed by their gap disappearing (the paper's
    # way) than by the map (the frontier fallback's share of steps is reported, not bounded:
    # 17 % here, see the issue 12 note)
    assert closed["tree"] > 2 * closed["map"] > 0
    assert mission.coverage.coverage >= 0.95


@pytest.mark.slow
def test_classic_tree_in_the_loop_world_stops_with_open_leaves_out_of_sight():
    """Without map-aware primitives (the paper's tree, no frontier fallback) the loop world is
    not explored: faux gaps round the block merge, the merged gap that hides the open leaves is
    chased again and again at one place until the place memory refuses it, and gaps dropped by
    missed merges are orphaned; the tree then has nothing to chase while half the ring is
    unseen. The run stops by itself ("stuck": no target, and the map's completion test
    disagrees), long before the step cap; the note on issue 5 explains it."""
    mission = gnt_mission("loop", map_aware=False, fallback=False)
    max_steps = 1500
    assert mission.run(max_steps) == "stuck"
    assert mission.state.step < max_steps // 2
    assert 0.4 < mission.coverage.coverage < 0.7  # about half the ring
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
