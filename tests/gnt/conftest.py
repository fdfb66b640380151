"""A scripted gap tracker: emits valid GNT events and the matching confirmed-gap list."""

from __future__ import annotations

import numpy as np
import pytest

from gnt_slam.gaps.types import EventKind, GapEvent, Side, TrackedGap
from gnt_slam.gnt.journal import children_of
from gnt_slam.gnt.operations import ROOT


class ScriptedTracker:
    """Keeps the visible gaps in cyclic order and which of them are merges (so that valid
    sequences only make leaves disappear). Each method returns the event it emits."""

    def __init__(self, sides: list[str] | None = None, first_id: int = 1) -> None:
        sides = sides or []
        self.visible = list(range(first_id, first_id + len(sides)))
        self.sides = {i: Side(s) for i, s in zip(self.visible, sides, strict=True)}
        self.merged: dict[int, tuple] = {}  # merged gap id -> nested structure of its insides
        self.passable: dict[int, bool] = {}
        self.next_id = first_id + len(sides)
        self.step = 0

    def _new_id(self, side: Side) -> int:
        gap_id, self.next_id = self.next_id, self.next_id + 1
        self.sides[gap_id] = side
        return gap_id

    def gaps(self) -> list[TrackedGap]:
        n = max(len(self.visible), 1)
        out = []
        for k, gap_id in enumerate(self.visible):
            bearing = -np.pi + 2 * np.pi * (k + 0.5) / n
            xy = 3.0 * np.array([np.cos(bearing), np.sin(bearing)])
            out.append(TrackedGap(gap_id, xy, 0.01 * np.eye(2), self.sides[gap_id], bearing,
                                  self.passable.get(gap_id, True), 1.0))
        return out

    def appear(self, pos: int | None = None, side: str = "L") -> GapEvent:
        pos = len(self.visible) if pos is None else pos % (len(self.visible) + 1)
        gap_id = self._new_id(Side(side))
        prev_id = self.visible[pos - 1] if self.visible and pos > 0 else None
        next_id = self.visible[pos] if pos < len(self.visible) else None
        self.visible.insert(pos, gap_id)
        return GapEvent(EventKind.APPEAR, self.step, after=(gap_id,),
                        neighbours=(prev_id, next_id))

    def disappear(self, gap_id: int) -> GapEvent:
        self.visible.remove(gap_id)
        self.merged.pop(gap_id, None)
        return GapEvent(EventKind.DISAPPEAR, self.step, before=(gap_id,))

    def split(self, gap_id: int) -> GapEvent:
        pos = self.visible.index(gap_id)
        inside = self.merged.pop(gap_id, ((), ()))
        side = self.sides[gap_id]
        new_ids = tuple(self._new_id(side) for _ in inside)
        self.merged.update({i: s for i, s in zip(new_ids, inside, strict=True) if s})
        self.visible[pos : pos + 1] = list(new_ids)
        return GapEvent(EventKind.SPLIT, self.step, before=(gap_id,), after=new_ids)

    def merge(self, first_id: int, second_id: int) -> GapEvent:
        pos = min(self.visible.index(first_id), self.visible.index(second_id))
        merged_id = self._new_id(self.sides[first_id])
        self.visible = [g for g in self.visible if g not in (first_id, second_id)]
        self.visible.insert(min(pos, len(self.visible)), merged_id)
        self.merged[merged_id] = (self.merged.pop(first_id, ()), self.merged.pop(second_id, ()))
        return GapEvent(EventKind.MERGE, self.step, before=(first_id, second_id),
                        after=(merged_id,))

    def leaves(self) -> list[int]:
        return [g for g in self.visible if g not in self.merged]


def check_invariants(tree, gap_ids: list[int]) -> None:
    """The tree's invariants, checked independently of its own code."""
    graph = tree.graph
    kids = children_of(graph, ROOT)
    assert sorted(kids) == sorted(gap_ids)
    if kids:
        k = gap_ids.index(kids[0])
        assert kids == gap_ids[k:] + gap_ids[:k], (kids, gap_ids)
    assert graph.in_degree(ROOT) == 0
    assert all(graph.in_degree(n) == 1 for n in graph.nodes if n != ROOT)
    assert graph.number_of_edges() == graph.number_of_nodes() - 1


@pytest.fixture(scope="session")
def scripted():
    return ScriptedTracker


@pytest.fixture(scope="session")
def invariants():
    return check_invariants
