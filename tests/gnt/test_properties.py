"""Property tests: random event sequences keep the invariants; rollback is exact; corrupted
sequences are repaired, counted and never raise."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from gnt_slam.gaps.types import EventKind, GapEvent
from gnt_slam.gnt import GapNavigationTree

OPS = st.lists(
    st.tuples(st.sampled_from(["appear", "disappear", "split", "merge"]), st.integers(0, 1000)),
    min_size=1,
    max_size=30,
)
SETTINGS = settings(max_examples=60, deadline=None)


def valid_event(tracker, op: str, pick: int):
    """One valid event of kind ``op`` on the scripted tracker, or None when impossible."""
    visible, leaves = tracker.visible, tracker.leaves()
    if op == "appear" or not visible:
        return tracker.appear(pos=pick, side="LR"[pick % 2])
    if op == "disappear":
        return tracker.disappear(leaves[pick % len(leaves)]) if leaves else None
    if op == "split":
        return tracker.split(visible[pick % len(visible)])
    if len(visible) < 2:
        return None
    k = pick % len(visible)
    return tracker.merge(visible[k], visible[(k + 1) % len(visible)])


def started(scripted, n_first: int):
    tracker = scripted(["L", "R"] * n_first)
    tree = GapNavigationTree()
    tree.apply(0, [], tracker.gaps())
    return tracker, tree


@SETTINGS
@given(ops=OPS, n_first=st.integers(0, 3))
def test_valid_sequences_keep_invariants(scripted, invariants, ops, n_first):
    tracker, tree = started(scripted, n_first)
    for op, pick in ops:
        tracker.step += 1
        event = valid_event(tracker, op, pick)
        tree.apply(tracker.step, [event] if event else [], tracker.gaps())
        invariants(tree, tracker.visible)
        assert tree.repairs == 0
        # merged gaps of the tracker are exactly the tree's inner root children
        inner = [n for n in tree.visible_ids() if tree.graph.out_degree(n)]
        assert sorted(inner) == sorted(tracker.merged)


@SETTINGS
@given(ops=OPS, k=st.integers(0, 30))
def test_rollback_k_events_restores_the_earlier_graph(scripted, ops, k):
    tracker, tree = started(scripted, 2)
    history = [tree.signature()]
    for op, pick in ops:
        tracker.step += 1
        event = valid_event(tracker, op, pick)
        if event is None:
            continue
        tree.apply(tracker.step, [event], tracker.gaps())
        history.append(tree.signature())
    k = min(k, len(history) - 1)
    tree.rollback(k)  # one journal entry per event (no map, so no relabels)
    assert tree.signature() == history[-1 - k]


def corrupt_event(tracker, tree, kind: int, pick: int):
    """A corrupted step: what a noisy tracker may emit."""
    visible = tracker.visible
    inner = [g for g in visible if tree.graph.out_degree(g)]
    if kind == 0 and inner:  # a gap the tree knows as merged disappears: a non-leaf
        return [tracker.disappear(inner[pick % len(inner)])]
    if kind == 1:  # an id the tree never saw
        return [GapEvent(EventKind.DISAPPEAR, tracker.step, before=(10_000 + pick,))]
    if kind == 2 and visible:  # a missed split: the tracker's gaps change without an event
        tracker.split(visible[pick % len(visible)])
        return []
    if kind == 3 and len(visible) >= 2:  # a missed merge
        k = pick % len(visible)
        tracker.merge(visible[k], visible[(k + 1) % len(visible)])
        return []
    if kind == 4 and visible:  # a split naming the wrong number of children
        return [GapEvent(EventKind.SPLIT, tracker.step, before=(visible[0],), after=(20_000,))]
    return None


@SETTINGS
@given(
    ops=OPS,
    corruptions=st.lists(st.tuples(st.integers(0, 4), st.integers(0, 1000)), max_size=8),
    data=st.data(),
)
def test_corrupted_sequences_are_repaired_and_counted(scripted, invariants, ops, corruptions,
                                                      data):
    tracker, tree = started(scripted, 2)
    where = {data.draw(st.integers(0, len(ops) - 1)): c for c in corruptions}
    expected = 0
    for i, (op, pick) in enumerate(ops):
        tracker.step += 1
        events = corrupt_event(tracker, tree, *where[i]) if i in where else None
        if events is None:
            event = valid_event(tracker, op, pick)
            events = [event] if event else []
        else:
            expected += 1
        tree.apply(tracker.step, events, tracker.gaps())
        invariants(tree, tracker.visible)
    assert tree.repairs == expected
    assert sum(e["kind"] == "repair" for e in tree.event_log) == expected
