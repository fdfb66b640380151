"""Completion of GNT exploration in the full loop (issue 5), with ground-truth poses so that
only the tree and the gap logic are under test."""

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
def test_classic_tree_in_the_loop_world_under_a_step_cap():
    """Without map-aware primitives (the paper's tree, no frontier fallback) the loop world is
    not explored to completion: faux gaps round the block and gaps dropped by missed
    merges leave the tree claiming nothing is left (or chasing) while half the ring is
    unseen. What it does is recorded here; the note on issue 5 explains it."""
    mission = gnt_mission("loop", map_aware=False, fallback=False)
    terminated = mission.run(1500)
    tree = mission.strategy.tree
    # the classic tree does not finish the ring (recorded, not a goal) ...
    assert terminated != "complete" and mission.coverage.coverage < 0.95
    # ... and knows it: what it could not explore is still in the tree, orphaned or skipped
    assert tree.non_primitive_leaves() or tree.orphans or mission.strategy.places.failed_xy
    assert not any(e["kind"] == "relabel" for e in tree.event_log)  # no map-aware relabels
