"""Each GNT operation on hand-built sequences with known resulting trees."""

from __future__ import annotations

import json
import logging
import math

import networkx as nx
import pytest

from gnt_slam.config import GntConfig
from gnt_slam.gaps.types import EventKind, GapEvent
from gnt_slam.gnt import ROOT, GapNavigationTree, TreeError
from gnt_slam.gnt.journal import children_of


def kids(tree, node=ROOT):
    return children_of(tree.graph, node)


def prim(tree, node):
    return tree.graph.nodes[node]["primitive"]


def started(scripted, sides="LRLRL", config=None):
    """A tree after its first observation of len(sides) gaps with ids 1..n."""
    tracker = scripted(list(sides))
    tree = GapNavigationTree(config or GntConfig())
    tree.apply(0, [], [])  # tracker warming up: nothing confirmed yet
    tree.apply(1, [], tracker.gaps())
    return tracker, tree


def step(tree, tracker, *events, seen=None):
    tracker.step += 1
    tree.apply(tracker.step, list(events), tracker.gaps(), seen)


def test_first_observation_is_non_primitive(scripted):
    tracker, tree = started(scripted, "LRL")
    assert kids(tree) == [1, 2, 3]
    assert not any(prim(tree, n) for n in (1, 2, 3))
    attrs = tree.graph.nodes[2]
    assert (attrs["gap_id"], attrs["side"], attrs["origin"], attrs["step"]) == (2, "R", "first", 1)
    assert tree.initialised and tree.repairs == 0


def test_appear_between_neighbours_primitive_without_map(scripted):
    tracker, tree = started(scripted, "LRL")
    step(tree, tracker, tracker.appear(pos=1, side="R"))
    assert kids(tree) == [1, 4, 2, 3]
    assert prim(tree, 4) and tree.graph.nodes[4]["origin"] == "appear"


def test_appear_classified_by_map(scripted):
    tracker, tree = started(scripted, "LRL")
    step(tree, tracker, tracker.appear(pos=3), seen=lambda gap: 0.2)
    step(tree, tracker, tracker.appear(pos=0), seen=lambda gap: 0.95 if gap.id == 5 else 0.2)
    assert kids(tree) == [5, 1, 2, 3, 4]
    assert not prim(tree, 4) and prim(tree, 5)


def test_appear_without_neighbours_uses_tracker_order(scripted):
    tracker, tree = started(scripted, "LRL")
    event = tracker.appear(pos=2)
    bare = GapEvent(EventKind.APPEAR, event.step, after=event.after)
    step(tree, tracker, bare)
    assert kids(tree) == [1, 2, 4, 3] and tree.repairs == 0


def test_disappear_removes_leaf(scripted):
    tracker, tree = started(scripted, "LRL")
    step(tree, tracker, tracker.disappear(2))
    assert kids(tree) == [1, 3] and 2 not in tree.graph


@pytest.mark.parametrize("primitive", [False, True])
def test_split_leaf_in_place_inherits_flag(scripted, primitive):
    tracker, tree = started(scripted, "LRL")
    tree.graph.nodes[2]["primitive"] = primitive
    step(tree, tracker, tracker.split(2))
    assert kids(tree) == [1, 4, 5, 3]
    assert prim(tree, 4) is primitive and prim(tree, 5) is primitive
    assert tree.graph.nodes[4]["origin"] == "split" and 2 not in tree.graph


def test_merge_makes_root_child_with_ordered_children(scripted):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(3, 2))
    assert kids(tree) == [1, 5, 4]
    assert kids(tree, 5) == [2, 3]  # sensor order, not the event's order
    assert tree.graph.nodes[5]["origin"] == "merge" and not prim(tree, 5)


def test_merge_across_the_cyclic_seam(scripted):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(1, 4))
    assert kids(tree, 5) == [4, 1]  # 4 then 1 going anticlockwise through the seam
    assert sorted(kids(tree)) == [2, 3, 5] and tree.repairs == 0


def test_split_of_non_leaf_returns_children_under_new_ids(scripted):
    tracker, tree = started(scripted, "LRLR")
    tree.graph.nodes[3]["primitive"] = True
    step(tree, tracker, tracker.merge(2, 3))  # -> 5 with children 2, 3
    step(tree, tracker, tracker.split(5))  # tracker names the returning gaps 6, 7
    assert kids(tree) == [1, 6, 7, 4] and 5 not in tree.graph
    assert tree.graph.nodes[6]["aliases"] == (2,) and tree.graph.nodes[7]["aliases"] == (3,)
    assert not prim(tree, 6) and prim(tree, 7)  # flags come back unchanged
    assert tree.graph.nodes[6]["origin"] == "first"


def test_split_of_non_leaf_with_reused_ids(scripted):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(2, 3))
    tracker.visible[1:2] = [2, 3]
    tracker.merged.clear()
    step(tree, tracker, GapEvent(EventKind.SPLIT, tracker.step + 1, before=(5,), after=(2, 3)))
    assert kids(tree) == [1, 2, 3, 4] and tree.graph.nodes[2]["aliases"] == ()
    assert tree.repairs == 0


def test_paper_fig5_story(scripted):
    """Gaps 2 and 4 merge into 12; 3 disappears; 12 is chased later, its children come back."""
    tracker, tree = started(scripted, "LRLRL")
    tracker.next_id = 12
    step(tree, tracker, tracker.disappear(3), tracker.merge(2, 4))
    assert kids(tree) == [1, 12, 5] and kids(tree, 12) == [2, 4]
    # 1 and 5 are explored (their hidden space is seen), so only 12 hides unexplored gaps
    step(tree, tracker, seen=lambda gap: 1.0 if gap.id in (1, 5) else 0.0)
    assert prim(tree, 1) and prim(tree, 5) and not prim(tree, 12)
    assert tree.next_target(lambda gap: 1.0) == 12
    step(tree, tracker, tracker.split(12))
    assert kids(tree) == [1, 13, 14, 5]
    assert [tree.graph.nodes[n]["aliases"] for n in (13, 14)] == [(2,), (4,)]
    assert tree.next_target(lambda gap: {13: 2.0, 14: 1.0}[gap.id]) == 14
    assert tree.repairs == 0
    kinds = [e["kind"] for e in tree.event_log]
    assert kinds == ["first_observation", "disappear", "merge", "relabel", "relabel", "split"]


def test_next_target_tiers_skip_and_unreachable(scripted):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(3, 4))  # 5 hides non-primitive 3, 4
    cost = {1: 5.0, 2: 1.0, 5: 0.5}
    assert tree.next_target(lambda g: cost[g.id]) == 2  # leaves before merged gaps
    assert tree.next_target(lambda g: cost[g.id], skip={2}) == 1
    assert tree.next_target(lambda g: math.inf if g.id < 5 else 0.5) == 5
    tracker.passable[5] = False
    step(tree, tracker)
    assert tree.next_target(lambda g: math.inf if g.id < 5 else 0.5) is None
    assert not tree.is_complete()
    assert sorted(tree.non_primitive_leaves()) == [1, 2, 3, 4]


def test_completion_and_warmup(scripted):
    tree = GapNavigationTree(GntConfig(warmup_steps=3))
    tree.apply(0, [], [])
    assert not tree.is_complete()  # the tracker is still confirming gaps
    tree.apply(1, [], [])
    tree.apply(2, [], [])
    assert tree.is_complete() and tree.next_target(lambda g: 0.0) is None


def test_map_aware_relabel_switch(scripted):
    for on in (True, False):
        tracker, tree = started(scripted, "LR", GntConfig(map_aware_primitives=on))
        step(tree, tracker, seen=lambda gap: 0.95 if gap.id == 1 else 0.5)
        assert prim(tree, 1) is on and not prim(tree, 2)
        assert tree.graph.nodes[1]["relabelled"] is on


def test_hidden_leaves_are_judged_from_their_last_sighting(scripted):
    """A leaf hidden under a merged node is relabelled from where it was last seen, and the
    merged node's flag follows its leaves."""
    tracker, tree = started(scripted, "LRL")
    step(tree, tracker, tracker.merge(1, 2), seen=lambda gap: 0.0)
    assert not prim(tree, 1) and not prim(tree, 2) and not prim(tree, 4)
    step(tree, tracker, seen=lambda gap: 1.0 if gap.id == 1 else 0.0)
    assert prim(tree, 1) and not prim(tree, 2) and not prim(tree, 4)
    step(tree, tracker, seen=lambda gap: 1.0)
    assert prim(tree, 2) and prim(tree, 4) and prim(tree, 3)


def test_journal_rollback_restores_exact_tree(scripted):
    tracker, tree = started(scripted, "LRLR")
    before, link_before = tree.signature(), tree.to_node_link()
    n0 = len(tree.journal)
    step(tree, tracker, tracker.merge(2, 3))
    step(tree, tracker, tracker.appear(pos=0), tracker.disappear(1))
    step(tree, tracker, tracker.split(5))
    assert [e.op for e in tree.journal[n0:]] == ["merge", "appear", "disappear", "split"]
    tree.rollback(len(tree.journal) - n0)
    assert tree.signature() == before and tree.to_node_link() == link_before
    with pytest.raises(TreeError):
        tree.rollback(len(tree.journal) + 1)
    tree.rollback_to(0)
    assert not tree.initialised and tree.n_nodes == 0


def test_node_link_is_json_and_round_trips(scripted):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(2, 3))
    data = json.loads(json.dumps(tree.to_node_link()))
    graph = nx.node_link_graph(data, edges="edges")
    assert list(graph.successors(5)) == [2, 3] and list(graph.successors(ROOT)) == [1, 5, 4]
    assert all(json.dumps(e) for e in tree.event_log)


def test_reorder_is_not_a_repair(scripted):
    tracker, tree = started(scripted, "LRLR")
    tracker.visible = [1, 3, 2, 4]  # two nearly aligned gaps swapped by bearing noise
    step(tree, tracker)
    assert kids(tree) == [1, 3, 2, 4] and tree.repairs == 0
    assert tree.journal[-1].op == "reorder"


@pytest.mark.parametrize(
    "corrupt",
    ["disappear_non_leaf", "unknown_disappear", "missed_split", "missed_merge", "appear_existing"],
)
def test_corrupted_events_are_repaired(scripted, invariants, corrupt, caplog):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(2, 3))  # 5 over 2, 3
    tracker.step += 1
    if corrupt == "disappear_non_leaf":
        events = [tracker.disappear(5)]
    elif corrupt == "unknown_disappear":
        events = [GapEvent(EventKind.DISAPPEAR, tracker.step, before=(99,))]
    elif corrupt == "missed_split":
        tracker.split(5)
        events = []
    elif corrupt == "missed_merge":
        tracker.merge(1, 5)
        events = []
    else:
        events = [GapEvent(EventKind.APPEAR, tracker.step, after=(1,))]
    with caplog.at_level(logging.WARNING, logger="gnt_slam.gnt.tree"):
        tree.apply(tracker.step, events, tracker.gaps())
    assert tree.repairs == 1 and "GNT repair" in caplog.text
    invariants(tree, tracker.visible)
    assert tree.event_log[-1]["kind"] == "repair"
    if corrupt == "missed_split":  # the unknown gaps are new, non-primitive: they get explored
        assert all(not prim(tree, n) for n in kids(tree)[1:3])


def test_repair_promotes_tracked_descendants(scripted, invariants):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(2, 3))
    tracker.visible = [1, 2, 3, 4]  # 5 vanished and its children are tracked again as 2, 3
    tracker.merged.clear()
    step(tree, tracker)
    assert kids(tree) == [1, 2, 3, 4] and tree.repairs == 1
    assert tree.graph.nodes[2]["origin"] == "first"  # kept, not rebuilt
    invariants(tree, tracker.visible)


def test_malformed_tracker_output_never_raises(scripted, invariants):
    tracker, tree = started(scripted, "LRL")
    odd = GapEvent("vanish", 2, before=(1,))  # not an EventKind
    short_split = GapEvent(EventKind.SPLIT, 2, before=(1,), after=(9,))
    tree.apply(2, [odd, short_split], tracker.gaps() + tracker.gaps()[:1])  # gap 1 twice
    assert tree.repairs == 1
    invariants(tree, tracker.visible)


def _step_occluded(tree, tracker, event, seen, occluded):
    tracker.step += 1
    tree.apply(tracker.step, [event], tracker.gaps(), seen, occluded)


def test_unexplored_gap_that_goes_behind_a_wall_hides_under_its_bearing_neighbour(scripted):
    """A missed merge: gap 1 stops being tracked while its hidden space is unseen and its
    tangent point is behind a wall; it becomes a child of the gap nearest in bearing."""
    tracker, tree = started(scripted, "LRL")
    tree.apply(2, [], tracker.gaps(), lambda g: 0.0, lambda g: False)  # remember sightings
    _step_occluded(tree, tracker, tracker.disappear(1), lambda g: 0.0, lambda g: True)
    assert kids(tree) == [2, 3] and list(tree.graph.successors(2)) == [1]
    assert not prim(tree, 1) and not prim(tree, 2) and tree.repairs == 0
    assert [e["kind"] for e in tree.event_log[-2:]] == ["hide", "disappear"]


@pytest.mark.parametrize(
    "seen, occluded", [(0.0, False), (1.0, True)], ids=["in-sight", "already-seen"]
)
def test_gap_disappears_when_in_sight_or_its_space_was_seen(scripted, seen, occluded):
    tracker, tree = started(scripted, "LRL")
    tree.apply(2, [], tracker.gaps(), lambda g: 0.0, lambda g: False)
    _step_occluded(tree, tracker, tracker.disappear(1), lambda g: seen, lambda g: occluded)
    assert kids(tree) == [2, 3] and 1 not in tree.graph


def test_repair_rehomes_a_lost_unexplored_subtree_instead_of_dropping_it(scripted):
    tracker, tree = started(scripted, "LRLR")
    step(tree, tracker, tracker.merge(1, 2), seen=lambda g: 0.0)  # 5 = merge(1, 2)
    # the tracker loses the merged gap without an event (a missed merge)
    tracker.visible.remove(5)
    tracker.step += 1
    tree.apply(tracker.step, [], tracker.gaps(), lambda g: 0.0, lambda g: True)
    assert tree.repairs == 1
    assert 5 in tree.graph and {1, 2} <= set(nx.descendants(tree.graph, 5))
    assert set(kids(tree)) == {3, 4} and tree.non_primitive_leaves()


def test_structure_problems_name_each_broken_invariant():
    """Invariant 3 on hand-made graphs: a tree passes; a second parent, a parent of the root
    and a cycle hanging off nothing are each reported."""
    from gnt_slam.gnt.repair import structure_problems

    tree = nx.DiGraph([(ROOT, 1), (ROOT, 2), (2, 3), (2, 4)])
    assert structure_problems(tree) == []
    two_parents = tree.copy()
    two_parents.add_edge(1, 4)
    assert "exactly one parent" in structure_problems(two_parents)[0]
    root_parent = tree.copy()
    root_parent.add_edge(3, ROOT)
    assert "root" in structure_problems(root_parent)[0]
    detached_cycle = tree.copy()
    detached_cycle.add_edges_from([(7, 8), (8, 7)])
    assert structure_problems(detached_cycle) == ["graph is not a tree rooted at the root"]
