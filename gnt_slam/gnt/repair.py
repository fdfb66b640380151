"""Invariant checks and self-repair of the Gap Navigation Tree.

Invariants (checked after every event, and the first one after every control step):
1. the root children are exactly the tracker's confirmed gaps, in cyclic sensor order;
2. only leaves disappear (enforced by :func:`operations.disappear`);
3. the graph is a tree rooted at ROOT: every non-root node has exactly one parent.

When a noisy tracker's events break them (a missed split or merge, an unknown id), the tree
keeps the last consistent state and :func:`reconcile` re-derives the root from the tracker's
current gaps, keeping as much of the old tree as still fits.
"""

from __future__ import annotations

from collections.abc import Callable

import networkx as nx

from gnt_slam.gaps.types import TrackedGap
from gnt_slam.gnt.journal import children_of, set_children
from gnt_slam.gnt.operations import ROOT, leaves_of, node_attrs


def structure_problems(graph: nx.DiGraph) -> list[str]:
    """Invariant 3: a tree rooted at ROOT, every non-root node with one parent."""
    problems = []
    pred, succ = graph._pred, graph._succ  # networkx's own dicts: no view per node
    if ROOT not in graph or len(pred[ROOT]) != 0:
        problems.append("root missing or has a parent")
    multi = [n for n, parents in pred.items() if n != ROOT and len(parents) != 1]
    if multi:
        problems.append(f"nodes without exactly one parent: {multi}")
    if not problems and _count_from_root(succ) != len(graph):
        problems.append("graph is not a tree rooted at the root")
    return problems


def _count_from_root(succ: dict) -> int:
    """Nodes reached from ROOT, when every other node has one parent and ROOT none: then no
    path from ROOT enters a cycle (it would need a node with two parents), so the walk needs
    no visited set, and the graph is a tree rooted at ROOT exactly when it reaches every
    node (a cycle's nodes have their parents in the cycle)."""
    count, stack = 0, [ROOT]
    while stack:
        count += 1
        stack.extend(succ[stack.pop()])
    return count


def is_cyclic_rotation(a: list[int], b: list[int]) -> bool:
    """True when ``a`` is ``b`` rotated (both are cyclic bearing orders)."""
    if len(a) != len(b):
        return False
    if not a:
        return True
    if a[0] not in b:
        return False
    k = b.index(a[0])
    return a == b[k:] + b[:k]


def root_matches(graph: nx.DiGraph, gap_ids: list[int]) -> tuple[bool, bool]:
    """Invariant 1: (same set of gaps, same cyclic order)."""
    kids = children_of(graph, ROOT)
    same_set = len(kids) == len(gap_ids) and set(kids) == set(gap_ids)
    return same_set, same_set and is_cyclic_rotation(kids, gap_ids)


def reorder_root(graph: nx.DiGraph, gap_ids: list[int]) -> None:
    """Root children in the tracker's order (bearing noise can swap nearly aligned gaps)."""
    set_children(graph, ROOT, list(gap_ids))


def reconcile(
    graph: nx.DiGraph,
    gaps: list[TrackedGap],
    step: int,
    classify: Callable[[TrackedGap], bool],
    hide: Callable[[int], tuple[int, bool] | None] = lambda gap_id: None,
) -> dict:
    """Re-derive the root children from the tracker's gaps. Tracked ids found deeper in the tree
    return to the root with their subtrees; root children no longer tracked are dropped with
    their subtrees; tracked ids unknown to the tree become new nodes (primitive only when
    ``classify`` says so). Returns what changed, for the event log."""
    ids = [g.id for g in gaps]
    promoted = [i for i in ids if i in graph and i != ROOT and _parent(graph, i) != ROOT]
    for gap_id in promoted:
        graph.remove_edge(_parent(graph, gap_id), gap_id)
    kept = set(children_of(graph, ROOT)) | set(promoted)
    dropped = [k for k in children_of(graph, ROOT) if k not in set(ids)]
    hidden = {}
    for k in dropped:  # missed merges: re-home what still hides unseen space
        occluder = hide(k)
        if occluder is not None and occluder[0] in kept and occluder[0] not in dropped:
            hidden[k] = occluder
    dropped = [k for k in dropped if k not in hidden]
    for k, (occluder, before) in hidden.items():
        set_children(graph, ROOT, [c for c in children_of(graph, ROOT) if c != k])
        kids = children_of(graph, occluder)
        set_children(graph, occluder, [k, *kids] if before else [*kids, k])
    lost_targets = [
        leaf for k in dropped for leaf in leaves_of(graph, k) if not graph.nodes[leaf]["primitive"]
    ]
    for k in dropped:
        graph.remove_nodes_from(list(nx.descendants(graph, k)) + [k])
    added = []
    for gap in gaps:
        if gap.id not in kept:
            attrs = node_attrs(gap.id, classify(gap), gap.side.value, "repair", step)
            graph.add_node(gap.id, **attrs)
            added.append(gap.id)
    _refresh_internal_primitive(graph)
    set_children(graph, ROOT, ids)
    return {"promoted": promoted, "dropped": dropped, "added": added, "lost": lost_targets,
            "hidden": {str(k): v[0] for k, v in hidden.items()}}


def _parent(graph: nx.DiGraph, node) -> object:
    preds = list(graph.predecessors(node))
    return preds[0] if preds else None


def _refresh_internal_primitive(graph: nx.DiGraph) -> None:
    """Inner nodes' flags summarise their leaves (a node left childless keeps its flag): one
    pass, children before parents, each inner node's flag from its children's (a leaf's own,
    an inner child's summary), the same as from all the leaves under it."""
    succ, attrs = graph._succ, graph._node
    for top in [n for n, parents in graph._pred.items() if not parents]:
        order, stack = [], [top]
        while stack:  # pre-order: a parent before its children
            n = stack.pop()
            order.append(n)
            stack.extend(succ[n])
        for n in reversed(order):
            if n != ROOT and succ[n]:
                attrs[n]["primitive"] = all(attrs[k]["primitive"] for k in succ[n])
