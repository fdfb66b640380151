"""Journal of tree operations: each entry keeps what one operation changed, so it can be undone.

A node's state is ``(attrs, children)``: its attribute dict and the ordered tuple of its
children. An entry stores, for every node the operation touched, the state before and after
(``None`` = the node did not exist). Undoing an entry writes the ``before`` states back, which
restores the exact earlier tree: the same nodes, attributes and child order. The paper names a
corrupted tree (a missed split or merge) as the GNT's weakness and suggests exactly this.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import networkx as nx

NodeState = tuple[dict[str, Any], tuple[Any, ...]]
TreeState = dict[Any, NodeState]


def children_of(graph: nx.DiGraph, node: Any) -> list[Any]:
    """Ordered children: the successor order of a networkx DiGraph is insertion order."""
    return list(graph.successors(node))


def set_children(graph: nx.DiGraph, node: Any, kids: list[Any] | tuple[Any, ...]) -> None:
    """Replace the out-edges of ``node`` so that its children are ``kids`` in this order."""
    graph.remove_edges_from([(node, k) for k in children_of(graph, node)])
    graph.add_edges_from((node, k) for k in kids)


def tree_state(graph: nx.DiGraph) -> TreeState:
    """A copy of every node's attributes and ordered children (attribute values are immutable)."""
    succ = graph._succ  # networkx's own dicts: no view object per node
    return {n: (dict(attrs), tuple(succ[n])) for n, attrs in graph._node.items()}


def diff_states(before: TreeState, after: TreeState) -> tuple[dict, dict]:
    """The nodes whose state differs, with their before and after states (None = absent)."""
    touched = [n for n in before if after.get(n) != before[n]]
    touched += [n for n in after if n not in before]
    return {n: before.get(n) for n in touched}, {n: after.get(n) for n in touched}


def write_states(graph: nx.DiGraph, states: dict[Any, NodeState | None]) -> None:
    """Write node states into the graph: remove absent nodes, then set attributes, then edges."""
    graph.remove_nodes_from([n for n, s in states.items() if s is None and n in graph])
    present = {n: s for n, s in states.items() if s is not None}
    for n, (attrs, _) in present.items():
        graph.add_node(n)
        graph.nodes[n].clear()
        graph.nodes[n].update(attrs)
    for n, (_, kids) in present.items():
        set_children(graph, n, kids)


def canonical_node_link(graph: nx.DiGraph, root: Any) -> dict:
    """node-link data with nodes in pre-order and edges in child order (tuples as lists), so
    equal trees give equal dicts whatever order their nodes were inserted in."""
    order, stack = [], [root]
    while stack:
        n = stack.pop()
        order.append(n)
        stack.extend(reversed(children_of(graph, n)))
    canonical = nx.DiGraph()
    for n in order:
        attrs = graph.nodes[n].items()
        canonical.add_node(n, **{k: list(v) if isinstance(v, tuple) else v for k, v in attrs})
    for n in order:
        canonical.add_edges_from((n, k) for k in children_of(graph, n))
    return nx.node_link_data(canonical, edges="edges")


@dataclass(frozen=True)
class JournalEntry:
    """One tree operation: ``op`` is appear | disappear | split | merge | init | relabel |
    reorder | repair; ``gap_ids`` the ids it concerned; ``before``/``after`` the touched states."""

    index: int
    step: int
    op: str
    gap_ids: tuple[int, ...]
    before: dict[Any, NodeState | None] = field(repr=False)
    after: dict[Any, NodeState | None] = field(repr=False)

    def to_json(self) -> dict:
        return {
            "index": self.index,
            "step": self.step,
            "op": self.op,
            "gap_ids": list(self.gap_ids),
            "nodes_changed": [str(n) for n in self.before],
        }


class Journal:
    """Append-only list of entries with undo of the newest ones."""

    def __init__(self) -> None:
        self.entries: list[JournalEntry] = []

    def __len__(self) -> int:
        return len(self.entries)

    def record(
        self, step: int, op: str, gap_ids: tuple[int, ...], before: TreeState, after: TreeState
    ) -> JournalEntry | None:
        """Append the difference between two tree states; nothing when the tree is unchanged."""
        b, a = diff_states(before, after)
        if not b:
            return None
        entry = JournalEntry(len(self.entries), step, op, tuple(gap_ids), b, a)
        self.entries.append(entry)
        return entry

    def undo(self, graph: nx.DiGraph, n: int) -> list[JournalEntry]:
        """Undo the newest ``n`` entries on ``graph`` (newest first); returns them."""
        undone = []
        for _ in range(n):
            entry = self.entries.pop()
            write_states(graph, entry.before)
            undone.append(entry)
        return undone
