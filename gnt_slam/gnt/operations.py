"""The four Gap Navigation Tree operations (paper section III) on a networkx DiGraph.

Node keys are gap ids (int); the root is :data:`ROOT`. Every node carries the attributes
``gap_id`` (None for the root), ``primitive`` (bool), ``side`` ("L" | "R" | "" for the root),
``origin`` (root | first | appear | split | merge | repair), ``step`` (created), ``aliases``
(former gap ids of a node that came back from a split under a new tracker id) and
``relabelled`` (True once map-aware primitives turned it primitive). Children are ordered (the
successor order); root children are in the cyclic bearing order of the gap sensor.

Each operation checks its preconditions before touching the graph and raises
:class:`TreeInconsistency` when the event does not fit the tree (the tree then repairs itself).
"""

from __future__ import annotations

from collections.abc import Callable

import networkx as nx

from gnt_slam.gaps.types import GapEvent, TrackedGap
from gnt_slam.gnt.journal import children_of, set_children

ROOT = "root"


class TreeInconsistency(Exception):
    """An event that breaks a tree invariant (internal: the tree repairs, it never raises)."""


def node_attrs(gap_id: int | None, primitive: bool, side: str, origin: str, step: int) -> dict:
    return {
        "gap_id": gap_id,
        "primitive": bool(primitive),
        "side": side,
        "origin": origin,
        "step": int(step),
        "aliases": (),
        "relabelled": False,
    }


def new_tree() -> nx.DiGraph:
    graph = nx.DiGraph()
    graph.add_node(ROOT, **node_attrs(None, False, "", "root", -1))
    return graph


def _side_of(gap_id: int, gaps_by_id: dict[int, TrackedGap], default: str = "") -> str:
    gap = gaps_by_id.get(gap_id)
    return str(gap.side.value) if gap is not None else default


def _require_root_children(graph: nx.DiGraph, ids: tuple[int, ...], what: str) -> None:
    kids = set(children_of(graph, ROOT))
    missing = [i for i in ids if i not in kids]
    if missing:
        raise TreeInconsistency(f"{what}: gaps {missing} are not visible root children")


def _require_new(graph: nx.DiGraph, ids: tuple[int, ...], what: str) -> None:
    taken = [i for i in ids if i in graph]
    if taken:
        raise TreeInconsistency(f"{what}: gap ids {taken} already in the tree")


def _require_count(ids: tuple[int, ...], n_min: int, what: str) -> None:
    if len(ids) < n_min or len(set(ids)) != len(ids):
        raise TreeInconsistency(f"{what}: needs {n_min}+ distinct ids, got {list(ids)}")


def appear(
    graph: nx.DiGraph,
    event: GapEvent,
    gaps_by_id: dict[int, TrackedGap],
    order: list[int],
    classify: Callable[[TrackedGap | None], bool],
) -> None:
    """New root child between its sensor neighbours; primitive as ``classify`` says."""
    ids = event.after or event.before
    _require_count(ids, 1, "appear")
    gap_id = ids[0]
    _require_new(graph, (gap_id,), "appear")
    kids = children_of(graph, ROOT)
    idx = _insert_index(kids, gap_id, event.neighbours, order)
    gap = gaps_by_id.get(gap_id)
    attrs = node_attrs(gap_id, classify(gap), _side_of(gap_id, gaps_by_id), "appear", event.step)
    graph.add_node(gap_id, **attrs)
    set_children(graph, ROOT, kids[:idx] + [gap_id] + kids[idx:])


def _insert_index(
    kids: list[int], gap_id: int, neighbours: tuple[int | None, int | None], order: list[int]
) -> int:
    """Right after the previous sensor neighbour, else right before the next one, else after
    the nearest preceding gap of the tracker's current cyclic order, else at the end."""
    prev_id, next_id = neighbours
    if prev_id in kids:
        return kids.index(prev_id) + 1
    if next_id in kids:
        return kids.index(next_id)
    if gap_id in order:
        k = order.index(gap_id)
        for j in range(1, len(order)):
            before_id = order[(k - j) % len(order)]
            if before_id in kids:
                return kids.index(before_id) + 1
    return len(kids)


def disappear(graph: nx.DiGraph, event: GapEvent) -> None:
    """Remove the node; only a visible leaf may disappear."""
    _require_count(event.before, 1, "disappear")
    gap_id = event.before[0]
    _require_root_children(graph, (gap_id,), "disappear")
    if graph.out_degree(gap_id) > 0:
        raise TreeInconsistency(f"disappear: gap {gap_id} is not a leaf")
    graph.remove_node(gap_id)


def hide_under(graph: nx.DiGraph, gap_id: int, occluder_id: int, before: bool) -> None:
    """A missed merge: root child ``gap_id`` (with its subtree) becomes the first (``before``)
    or last child of the visible gap ``occluder_id`` that now hides it."""
    _require_root_children(graph, (gap_id, occluder_id), "hide")
    if gap_id == occluder_id:
        raise TreeInconsistency(f"hide: gap {gap_id} cannot hide under itself")
    set_children(graph, ROOT, [k for k in children_of(graph, ROOT) if k != gap_id])
    kids = children_of(graph, occluder_id)
    set_children(graph, occluder_id, [gap_id, *kids] if before else [*kids, gap_id])
    graph.nodes[occluder_id]["primitive"] = all(
        graph.nodes[leaf]["primitive"] for leaf in leaves_of(graph, occluder_id)
    )


def split(graph: nx.DiGraph, event: GapEvent, gaps_by_id: dict[int, TrackedGap]) -> None:
    """A leaf is replaced in place by new children (primitive iff it was); a non-leaf is
    removed and its children return to the root in order, under the tracker's new ids."""
    _require_count(event.before, 1, "split")
    _require_count(event.after, 2, "split")
    gap_id, new_ids = event.before[0], event.after
    _require_root_children(graph, (gap_id,), "split")
    old_kids = children_of(graph, gap_id)
    if old_kids and len(old_kids) != len(new_ids):
        raise TreeInconsistency(f"split: {gap_id} has {len(old_kids)} children, not {new_ids}")
    _require_new(graph, tuple(i for i in new_ids if i not in old_kids), "split")
    root_kids = children_of(graph, ROOT)
    idx = root_kids.index(gap_id)
    if old_kids:
        for old, new in zip(old_kids, new_ids, strict=True):
            _rename(graph, old, new, _side_of(new, gaps_by_id, graph.nodes[old]["side"]))
    else:
        primitive = graph.nodes[gap_id]["primitive"]
        for new in new_ids:
            side = _side_of(new, gaps_by_id, graph.nodes[gap_id]["side"])
            graph.add_node(new, **node_attrs(new, primitive, side, "split", event.step))
    graph.remove_node(gap_id)
    set_children(graph, ROOT, root_kids[:idx] + list(new_ids) + root_kids[idx + 1 :])


def _rename(graph: nx.DiGraph, old: int, new: int, side: str) -> None:
    """Give a returning node the tracker's new id, keeping its subtree and history."""
    if old == new:
        graph.nodes[old]["side"] = side
        return
    attrs = dict(graph.nodes[old])
    attrs.update(gap_id=new, side=side, aliases=(*attrs["aliases"], old))
    kids = children_of(graph, old)
    graph.add_node(new, **attrs)
    set_children(graph, new, kids)
    graph.remove_node(old)


def merge(graph: nx.DiGraph, event: GapEvent, gaps_by_id: dict[int, TrackedGap]) -> None:
    """New root child whose ordered children are the merged gaps (in sensor order)."""
    _require_count(event.before, 2, "merge")
    _require_count(event.after, 1, "merge")
    merged_id = event.after[0]
    _require_root_children(graph, event.before, "merge")
    _require_new(graph, (merged_id,), "merge")
    root_kids = children_of(graph, ROOT)
    members = cyclic_run(root_kids, tuple(event.before))
    first = root_kids.index(members[0])
    remaining = [k for k in root_kids if k not in members]
    idx = len([k for k in root_kids[:first] if k not in members])
    primitive = all(graph.nodes[leaf]["primitive"] for m in members for leaf in leaves_of(graph, m))
    side = _side_of(merged_id, gaps_by_id, graph.nodes[members[0]]["side"])
    graph.add_node(merged_id, **node_attrs(merged_id, primitive, side, "merge", event.step))
    set_children(graph, merged_id, members)
    set_children(graph, ROOT, remaining[:idx] + [merged_id] + remaining[idx:])


def cyclic_run(kids: list[int], preferred: tuple[int, ...]) -> list[int]:
    """The members in cyclic sensor order, starting after the largest run of non-members.
    On a tie (e.g. the only two gaps merge) the event's order wins, else the list order."""
    idx = sorted(kids.index(m) for m in preferred)
    n = len(kids)
    gaps_after = [((idx[(j + 1) % len(idx)] - i) % n or n) for j, i in enumerate(idx)]
    runs = []
    for j in reversed(range(len(idx))):
        if gaps_after[j] == max(gaps_after):
            start = (j + 1) % len(idx)
            runs.append([kids[i] for i in idx[start:] + idx[:start]])
    return next((r for r in runs if tuple(r) == tuple(preferred)), runs[0])


def leaves_of(graph: nx.DiGraph, node) -> list:
    """Leaves of the subtree under ``node`` (the node itself when it is a leaf), in order."""
    succ = graph._succ  # networkx's insertion-ordered successor dicts (no view per node)
    if not succ[node]:
        return [] if node == ROOT else [node]
    leaves, stack = [], [node]
    while stack:  # pre-order, children left to right
        n = stack.pop()
        kids = succ[n]
        if kids:
            stack.extend(reversed(kids))
        else:
            leaves.append(n)
    return leaves
