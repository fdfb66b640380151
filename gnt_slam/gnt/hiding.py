"""Missed merges (beyond the paper): unexplored space never just vanishes from the tree.

The paper names a missed split or merge as the GNT's failure mode. With a map-based gap sensor
it happens whenever the robot's own motion hides a gap behind a wall: the tracker reports a
disappear (or nothing) where the ideal sensor would report a merge. With map-aware primitives
the tree can tell: a root child that still hides unseen space and whose tangent point is now
behind a wall (or a merged gap that vanishes) moves under the tracked gap nearest in bearing,
and what a repair cannot re-home is kept as an orphan until the map sees its space.
Mixed into :class:`gnt_slam.gnt.tree.GapNavigationTree`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from gnt_slam.gaps.types import GapEvent, TrackedGap
from gnt_slam.gnt import operations as ops
from gnt_slam.gnt.operations import leaves_of

SeenFraction = Callable[[TrackedGap], float]


class MissedMerges:
    """Re-homing of unexplored subtrees and orphans (uses the tree's graph, config, event log,
    ``_last_seen``, ``orphans`` and ``_seen``)."""

    def _settle_orphans(self, step: int, seen_fraction: SeenFraction) -> None:
        for gap_id, gap in list(self.orphans.items()):
            if self._seen(seen_fraction, gap):
                del self.orphans[gap_id]
                self.event_log.append({"step": step, "kind": "orphan_seen", "before": [gap_id]})

    def _hider(self, gaps: list[TrackedGap], seen_fraction: SeenFraction | None, occluded):
        """With map-aware primitives, a root child that stops being tracked while it still
        hides unseen space, and whose tangent point is now behind a wall (or which is a merged
        gap, whose children cannot all have been crossed at once), did not disappear: the
        robot's own motion put it behind another gap (a merge or split the tracker missed, the
        paper's failure mode). Returns a function giving the tracked gap nearest to it in
        bearing, and whether it lies clockwise of that gap, or None when the node may go."""
        if not (self.config.map_aware_primitives and seen_fraction and occluded):
            return lambda gap_id: None

        def hider(gap_id: int) -> tuple[int, bool] | None:
            last = self._last_seen.get(gap_id)
            others = [g for g in gaps if g.id != gap_id and g.id in self.graph]
            # a leaf in sight really disappeared (the robot crossed it); a merged gap that
            # vanishes hides its children somewhere, and an occluded one went behind a wall
            if last is None or not others:
                return None
            if self.graph.out_degree(gap_id) == 0 and not occluded(last):
                return None
            if not self._hides_unseen(gap_id, seen_fraction):
                return None
            diffs = [math.remainder(last.bearing_rad - g.bearing_rad, math.tau) for g in others]
            k = min(range(len(others)), key=lambda i: abs(diffs[i]))
            return others[k].id, diffs[k] < 0.0

        return hider

    def _hides_unseen(self, gap_id: int, seen_fraction: SeenFraction) -> bool:
        """Some non-primitive leaf under ``gap_id`` hides space the map has not seen."""
        for leaf in leaves_of(self.graph, gap_id):
            if self.graph.nodes[leaf]["primitive"]:
                continue
            last = self._last_seen.get(leaf)
            if last is None or not self._seen(seen_fraction, last):
                return True
        return False

    def _disappear_or_hide(self, event: GapEvent, hide: Callable) -> None:
        gap_id = event.before[0] if event.before else None
        occluder = hide(gap_id) if gap_id in self.graph else None
        if occluder is None:
            ops.disappear(self.graph, event)
        else:
            ops.hide_under(self.graph, gap_id, *occluder)
            self.event_log.append(
                {"step": event.step, "kind": "hide", "before": [gap_id], "after": [occluder[0]]}
            )

