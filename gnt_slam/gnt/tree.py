"""The Gap Navigation Tree (Murphy & Newman ICRA 2008, section III) with journal and repair.

One control step: the tracker's events are applied in order (each one journalled, each one
checked), the root is checked against the tracker's confirmed gaps, a broken tree is repaired,
and map-aware primitives relabel visible leaves whose hidden space the map has already seen.

Primitive or not:
- the gaps of the first observation (the first step with confirmed gaps) are non-primitive;
- an appearing gap is primitive when the map says the space it hides has been seen
  (``seen_fraction(gap) >= config.seen_fraction_primitive``); with no map (``seen_fraction``
  None) it is primitive, as with the paper's ideal sensor;
- a split leaf's children inherit its flag; a non-leaf's children come back unchanged;
- with ``config.map_aware_primitives`` a non-primitive leaf is relabelled primitive once the
  map has seen its hidden space, judged for a visible leaf from the tracker's estimate and for
  a hidden one (under a merged node) from its last sighting;
- missed merges (beyond the paper): a root child that stops being tracked while it still hides
  unseen space and is now behind a wall, or a merged gap that vanishes, moves under the tracked
  gap nearest in bearing; what a repair cannot re-home is kept in ``orphans`` until the map
  sees its space.

``is_complete()`` means every leaf is primitive and no orphan is left (after
``config.warmup_steps`` applies, since the tracker confirms gaps only after its persistence
count). ``next_target()`` may also be None
while the tree is incomplete, when no non-primitive target is currently chaseable (all
skipped, unpassable or unreachable); ``non_primitive_leaves()`` tells the two apart.

Worlds with loops: with the classic tree (``map_aware_primitives`` False) a gap at the end of a
wall round a block never disappears while the robot chases it (it keeps sliding ahead along the
wall, the paper's faux gaps), so the tree never completes and the mission hits its step cap.
Map-aware primitives end this: once the map has seen the space behind it, the gap is primitive.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable

import networkx as nx

from gnt_slam.config import GntConfig
from gnt_slam.gaps.types import EventKind, GapEvent, TrackedGap
from gnt_slam.gnt import operations as ops
from gnt_slam.gnt.hiding import MissedMerges
from gnt_slam.gnt.journal import (
    Journal,
    JournalEntry,
    canonical_node_link,
    children_of,
    tree_state,
    write_states,
)
from gnt_slam.gnt.operations import ROOT, TreeInconsistency, leaves_of, node_attrs
from gnt_slam.gnt.repair import reconcile, reorder_root, root_matches, structure_problems

log = logging.getLogger(__name__)

SeenFraction = Callable[[TrackedGap], float]


class TreeError(ValueError):
    """A caller asked the tree for something impossible (e.g. rolling back too far)."""


class GapNavigationTree(MissedMerges):
    def __init__(self, config: GntConfig | None = None) -> None:
        self.config = config if config is not None else GntConfig()
        self.graph: nx.DiGraph = ops.new_tree()
        self._journal = Journal()
        self.repairs = 0
        self.event_log: list[dict] = []
        self.applies = 0
        self.initialised = False
        self.target: int | None = None
        self._gaps_by_id: dict[int, TrackedGap] = {}
        self._last_seen: dict[int, TrackedGap] = {}  # each gap as the tracker last reported it
        # unexplored leaves a repair could not re-home (no tracked gap left to hide them):
        # kept with their last sighting until the map sees their hidden space
        self.orphans: dict[int, TrackedGap] = {}

    # --- one control step -------------------------------------------------------------------

    def apply(
        self,
        step: int,
        events: Iterable[GapEvent],
        gaps: list[TrackedGap],
        seen_fraction: SeenFraction | None = None,
        occluded: Callable[[TrackedGap], bool] | None = None,
    ) -> None:
        """Apply one step's events; ``gaps`` are the tracker's confirmed gaps in cyclic order.
        ``occluded(gap)`` tells whether a gap's last known tangent point is now behind a wall
        from the robot (used to recognise missed merges)."""
        self.applies += 1
        gaps = _unique(gaps)
        self._gaps_by_id = {g.id: g for g in gaps}
        events = list(events)
        hide = self._hider(gaps, seen_fraction, occluded)
        if not self.initialised:
            self._first_observation(step, events, gaps)
        else:
            problems = [
                p for ev in events if (p := self._apply_event(ev, gaps, seen_fraction, hide))
            ]
            self._check_root(step, gaps, problems, seen_fraction, hide)
        if self.config.map_aware_primitives and seen_fraction is not None:
            self._relabel_seen(step, seen_fraction)
            self._settle_orphans(step, seen_fraction)
        self._last_seen.update(self._gaps_by_id)

    def _first_observation(self, step: int, events: list[GapEvent], gaps: list[TrackedGap]):
        note = "taken in by the first observation" if gaps else "before the first observation"
        for ev in events:
            self.event_log.append({**_event_json(ev), "applied": False, "problem": note})
        if not gaps:
            return

        def build() -> None:
            for g in gaps:
                self.graph.add_node(g.id, **node_attrs(g.id, False, g.side.value, "first", step))
            ops.set_children(self.graph, ROOT, [g.id for g in gaps])

        self._op(step, "init", tuple(g.id for g in gaps), build)
        self.initialised = True
        self.event_log.append({"step": step, "kind": "first_observation", "after": _ids(gaps)})

    def _apply_event(
        self,
        event: GapEvent,
        gaps: list[TrackedGap],
        seen_fraction: SeenFraction | None,
        hide: Callable = lambda gap_id: None,
    ) -> str | None:
        """Apply one event; on an inconsistency the tree stays as it was and the problem text
        is returned."""
        by_id, order = self._gaps_by_id, _ids(gaps)
        actions = {
            EventKind.APPEAR: lambda: ops.appear(
                self.graph, event, by_id, order, self._appear_classifier(seen_fraction)
            ),
            EventKind.DISAPPEAR: lambda: self._disappear_or_hide(event, hide),
            EventKind.SPLIT: lambda: ops.split(self.graph, event, by_id),
            EventKind.MERGE: lambda: ops.merge(self.graph, event, by_id),
        }
        ids = tuple(event.before) + tuple(event.after)
        try:
            if event.kind not in actions:
                raise TreeInconsistency(f"unknown event kind {event.kind!r}")
            self._op(event.step, str(event.kind), ids, actions[event.kind])
        except TreeInconsistency as err:
            self.event_log.append({**_event_json(event), "applied": False, "problem": str(err)})
            return str(err)
        self.event_log.append({**_event_json(event), "applied": True})
        return None

    def _check_root(
        self,
        step: int,
        gaps: list[TrackedGap],
        problems: list[str],
        seen_fraction: SeenFraction | None,
        hide: Callable = lambda gap_id: None,
    ) -> None:
        same_set, same_order = root_matches(self.graph, _ids(gaps))
        if not same_set:
            problems.append(
                f"root children {children_of(self.graph, ROOT)} != tracked {_ids(gaps)}"
            )
        if problems:
            self._repair(step, gaps, problems, seen_fraction, hide)
        elif not same_order:
            ids = _ids(gaps)
            self._op(step, "reorder", tuple(ids), lambda: reorder_root(self.graph, ids))

    def _repair(self, step, gaps, problems, seen_fraction, hide) -> None:
        """The tree is at its last consistent state; re-derive the root from the tracker."""

        def classify(gap: TrackedGap) -> bool:
            return seen_fraction is not None and self._seen(seen_fraction, gap)

        summary: dict = {}
        self._op(
            step,
            "repair",
            tuple(_ids(gaps)),
            lambda: summary.update(reconcile(self.graph, gaps, step, classify, hide)),
        )
        self.repairs += 1
        log.warning("GNT repair %d at step %d: %s -> %s", self.repairs, step, problems, summary)
        self.orphans.update(
            {
                leaf: self._last_seen[leaf]
                for leaf in summary.get("lost", ())
                if leaf in self._last_seen
            }
        )
        self.event_log.append({"step": step, "kind": "repair", "problems": problems, **summary})

    def _relabel_seen(self, step: int, seen_fraction: SeenFraction) -> None:
        """Map-aware primitives: a non-primitive leaf whose hidden space is seen. Visible
        leaves use the tracker's current estimate; hidden ones their last sighting."""
        for gap_id in leaves_of(self.graph, ROOT):
            node = self.graph.nodes[gap_id]
            gap = self._gaps_by_id.get(gap_id, self._last_seen.get(gap_id))
            if node["primitive"] or gap is None:
                continue
            fraction = _finite(seen_fraction(gap))
            if fraction >= self.config.seen_fraction_primitive:
                self._op(
                    step,
                    "relabel",
                    (gap_id,),
                    lambda n=node: n.update(primitive=True, relabelled=True),
                )
                self.event_log.append(
                    {
                        "step": step,
                        "kind": "relabel",
                        "before": [gap_id],
                        "after": [gap_id],
                        "seen_fraction": fraction,
                    }
                )
                self._refresh_ancestors(gap_id)

    def _refresh_ancestors(self, gap_id: int) -> None:
        """Inner nodes' flags summarise their leaves."""
        for node in nx.ancestors(self.graph, gap_id) - {ROOT}:
            self.graph.nodes[node]["primitive"] = all(
                self.graph.nodes[leaf]["primitive"] for leaf in leaves_of(self.graph, node)
            )

    def _appear_classifier(self, seen_fraction: SeenFraction | None):
        def classify(gap: TrackedGap | None) -> bool:
            if seen_fraction is None or gap is None:
                return True  # the paper's ideal sensor: an appearing gap hides seen space
            return self._seen(seen_fraction, gap)

        return classify

    def _seen(self, seen_fraction: SeenFraction, gap: TrackedGap) -> bool:
        return _finite(seen_fraction(gap)) >= self.config.seen_fraction_primitive

    def _op(self, step: int, op: str, gap_ids: tuple, action: Callable[[], object]) -> None:
        """Run one operation, journal what it changed; undo it if it breaks the structure."""
        before = tree_state(self.graph)
        try:
            action()
            problems = structure_problems(self.graph)
            if problems:
                raise TreeInconsistency(f"{op}: {problems}")
        except TreeInconsistency:
            write_states(self.graph, {n: before.get(n) for n in tree_state(self.graph) | before})
            raise
        self._journal.record(step, op, gap_ids, before, tree_state(self.graph))

    # --- exploration ------------------------------------------------------------------------

    def next_target(
        self, cost: Callable[[TrackedGap], float], skip: Iterable[int] = frozenset()
    ) -> int | None:
        """Gap id to chase: the cheapest visible non-primitive leaf; failing that, the cheapest
        visible gap with non-primitive leaves under it (chasing it makes it split and brings
        them back). Unpassable, skipped and unreachable (inf cost) gaps are left out."""
        skip = set(skip)
        leaf_tier, inner_tier = [], []
        for rank, gap_id in enumerate(children_of(self.graph, ROOT)):
            gap = self._gaps_by_id.get(gap_id)
            if gap is None or not gap.passable or gap_id in skip:
                continue
            pending = [x for x in leaves_of(self.graph, gap_id) if not self._primitive(x)]
            if not pending:
                continue
            tier = inner_tier if self.graph.out_degree(gap_id) else leaf_tier
            tier.append((float(cost(gap)), rank, gap_id))
        for tier in (leaf_tier, inner_tier):
            reachable = [c for c in tier if math.isfinite(c[0])]
            if reachable:
                self.target = min(reachable)[2]
                return self.target
        self.target = None
        return None

    def is_complete(self) -> bool:
        """Every leaf is primitive, no orphaned unexplored leaf is left, and the tracker has had
        its warm-up steps."""
        return (
            self.applies >= self.config.warmup_steps
            and not self.non_primitive_leaves()
            and not self.orphans
        )

    def non_primitive_leaves(self) -> list[int]:
        return [n for n in leaves_of(self.graph, ROOT) if not self._primitive(n)]

    def open_leaves(self) -> list[int]:
        """What is left to explore: the non-primitive leaves and the orphans."""
        return [*self.non_primitive_leaves(), *self.orphans]

    def last_seen(self, gap_id: int) -> TrackedGap | None:
        """The gap as the tracker last reported it (None if it never was)."""
        return self._last_seen.get(gap_id, self.orphans.get(gap_id))

    def _primitive(self, node) -> bool:
        return bool(self.graph.nodes[node]["primitive"])

    # --- journal ------------------------------------------------------------------------------

    @property
    def journal(self) -> list[JournalEntry]:
        return list(self._journal.entries)

    def rollback(self, n: int) -> None:
        """Undo the newest ``n`` journal entries, restoring the exact earlier tree."""
        if not 0 <= n <= len(self._journal):
            raise TreeError(f"cannot roll back {n} entries of a journal of {len(self._journal)}")
        undone = self._journal.undo(self.graph, n)
        if any(e.op == "init" for e in undone):
            self.initialised = False

    def rollback_to(self, length: int) -> None:
        """Undo entries until the journal has ``length`` entries."""
        self.rollback(len(self._journal) - length)

    # --- output -------------------------------------------------------------------------------

    def visible_ids(self) -> list[int]:
        return children_of(self.graph, ROOT)

    @property
    def n_nodes(self) -> int:
        """Gap nodes in the tree (the root not counted)."""
        return self.graph.number_of_nodes() - 1

    def signature(self) -> dict:
        """Every node's attributes and ordered children: equal iff the trees are equal."""
        return tree_state(self.graph)

    def to_node_link(self) -> dict:
        """networkx node-link data of the tree, nodes in pre-order and edges in child order, so
        equal trees give equal dicts."""
        return canonical_node_link(self.graph, ROOT)


def _finite(value: float) -> float:
    value = float(value)
    return value if math.isfinite(value) else 0.0


def _event_json(event: GapEvent) -> dict:
    """The event's JSON line; also for a malformed event whose kind is not an EventKind."""
    return {
        "step": event.step,
        "kind": str(event.kind),
        "before": list(event.before),
        "after": list(event.after),
        "neighbours": list(event.neighbours),
    }


def _unique(gaps: Iterable[TrackedGap]) -> list[TrackedGap]:
    """The tracker's gaps with repeated ids dropped (the first one kept)."""
    out, seen = [], set()
    for gap in gaps:
        if gap.id in seen:
            log.warning("tracker reported gap %d twice; keeping the first", gap.id)
            continue
        seen.add(gap.id)
        out.append(gap)
    return out


def _ids(gaps: list[TrackedGap]) -> list[int]:
    return [g.id for g in gaps]
