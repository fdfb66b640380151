"""Scripted exploration with synthetic events: the tree drives the chase until it is complete.

The world is a tree of regions (simply connected). Each gap hides one region; the "map" has
seen a region once the robot went through its gap. Chasing a gap makes it disappear; the gaps
of the region behind it appear (hiding unseen regions, so non-primitive) together with a gap
back to where the robot came from (hiding seen space, so primitive)."""

from __future__ import annotations

import math

from gnt_slam.config import GntConfig
from gnt_slam.gnt import GapNavigationTree

REGIONS = {
    "A": ["A1", "A2"],
    "A1": [],
    "A2": ["A21"],
    "A21": [],
    "B": ["B1"],
    "B1": [],
    "C": [],
}


class ScriptedWorld:
    def __init__(self, scripted) -> None:
        self.tracker = scripted(["L", "R", "L"])
        self.hidden = dict(zip(self.tracker.visible, ["A", "B", "C"], strict=True))
        self.seen = {"start"}

    def seen_fraction(self, gap) -> float:
        return 1.0 if self.hidden[gap.id] in self.seen else 0.0

    def chase(self, gap_id: int) -> list:
        """The robot drives through the gap: it disappears, or splits if it is a merge."""
        tracker = self.tracker
        if gap_id in tracker.merged:
            event = tracker.split(gap_id)
            for new_id, region in zip(event.after, self.returning[gap_id], strict=True):
                self.hidden[new_id] = region
            return [event]
        region = self.hidden[gap_id]
        events = [tracker.disappear(gap_id)]
        self.seen.add(region)
        for child in REGIONS[region]:
            events.append(tracker.appear(side="L"))
            self.hidden[tracker.visible[-1]] = child
        events.append(tracker.appear(side="R"))  # looking back: hides seen space
        self.hidden[tracker.visible[-1]] = "start"
        return events

    def merge_b_and_c(self) -> list:
        """Seen from inside A, the gaps to B and C line up and merge (the paper's 2, 4 -> 12)."""
        b_id, c_id = (g for g in self.tracker.visible if self.hidden[g] in ("B", "C"))
        event = self.tracker.merge(b_id, c_id)
        merged_id = event.after[0]
        self.hidden[merged_id] = "B+C"
        self.returning = {merged_id: ["B", "C"]}
        return [event]


def explore(world: ScriptedWorld, tree: GapNavigationTree, max_steps: int) -> list[int]:
    tracker, chased = world.tracker, []
    tree.apply(0, [], tracker.gaps(), world.seen_fraction)
    for step in range(1, max_steps):
        target = tree.next_target(lambda gap: float(gap.id))
        if target is None:
            break
        chased.append(target)
        tracker.step = step
        events = world.chase(target)
        if world.hidden.get(target) == "A":
            events += world.merge_b_and_c()
        tree.apply(step, events, tracker.gaps(), world.seen_fraction)
    return chased


def test_scripted_exploration_completes_with_every_leaf_primitive(scripted, invariants):
    world = ScriptedWorld(scripted)
    tree = GapNavigationTree(GntConfig(warmup_steps=1))
    chased = explore(world, tree, max_steps=50)
    assert tree.is_complete() and tree.next_target(lambda g: 0.0) is None
    assert world.seen == {"start", *REGIONS}  # every region was visited
    assert tree.repairs == 0
    invariants(tree, world.tracker.visible)
    hidden = [world.hidden[g] for g in chased]
    assert "B+C" in hidden  # the merged gap was chased and its children came back
    assert hidden.index("B+C") > hidden.index("A21")  # leaves first, the merge after
    assert all(tree.graph.nodes[n]["primitive"] for n in tree.graph if n != "root")


def test_loop_terminates_only_with_map_aware_primitives(scripted):
    """A faux gap around a block never disappears while it is chased (wall following round the
    loop); the map sees a quarter of its hidden space per lap segment. With map-aware
    primitives the leaf is relabelled at the first step whose seen fraction reaches
    seen_fraction_primitive (0.9: the fourth, at 1.0), and the tree is complete there. The
    classic tree ignores the map: the same non-primitive gap stays the target although its
    hidden space is all seen."""
    config = GntConfig(warmup_steps=1)
    expected_relabel_step = math.ceil(config.seen_fraction_primitive / 0.25)
    aware = chase_round_the_block(scripted, map_aware=True, step_cap=40)
    assert aware["complete"] and aware["targets"] == [1] * expected_relabel_step
    assert aware["relabels"] == [(expected_relabel_step, 1)]
    assert aware["fractions"][-1] == 1.0
    classic = chase_round_the_block(scripted, map_aware=False, step_cap=40)
    assert not classic["complete"] and set(classic["targets"]) == {1}
    assert classic["relabels"] == [] and classic["non_primitive_leaves"] == [1]
    # the hidden space was all seen from the fourth step on: only the map could have ended it
    assert classic["fractions"][expected_relabel_step - 1:] == [1.0] * (40 - 3)


def chase_round_the_block(scripted, map_aware: bool, step_cap: int) -> dict:
    """Chase the one faux gap (id 1) while the map sees 0.25 more of its hidden space each step;
    returns the target at each step, the relabel events, the seen fractions, completion."""
    tracker = scripted(["L"])
    seen = {"fraction": 0.0}

    def seen_fraction(gap) -> float:
        return seen["fraction"]

    tree = GapNavigationTree(GntConfig(map_aware_primitives=map_aware, warmup_steps=1))
    tree.apply(0, [], tracker.gaps(), seen_fraction)
    targets, fractions = [], []
    for step in range(1, step_cap + 1):
        target = tree.next_target(lambda gap: 1.0)
        if target is None:
            break
        targets.append(target)
        seen["fraction"] = min(1.0, seen["fraction"] + 0.25)
        fractions.append(seen["fraction"])
        tree.apply(step, [], tracker.gaps(), seen_fraction)
    relabels = [(e["step"], *e["after"]) for e in tree.event_log if e["kind"] == "relabel"]
    return {"complete": tree.is_complete(), "targets": targets, "relabels": relabels,
            "fractions": fractions, "non_primitive_leaves": tree.non_primitive_leaves()}
