"""Drawing the Gap Navigation Tree."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from gnt_slam.gaps.types import EventKind, GapEvent, Side, TrackedGap
from gnt_slam.gnt import ROOT, GapNavigationTree
from gnt_slam.viz.tree import draw_tree, tree_layout


def gap(gap_id, side, k, n):
    bearing = -np.pi + 2 * np.pi * (k + 0.5) / n
    return TrackedGap(gap_id, np.array([np.cos(bearing), np.sin(bearing)]), np.eye(2) * 0.01,
                      Side(side), bearing)


def fig5_tree() -> GapNavigationTree:
    tree = GapNavigationTree()
    first = [gap(i, s, k, 5) for k, (i, s) in enumerate(zip(range(1, 6), "LRLRL", strict=True))]
    tree.apply(0, [], first)
    events = [GapEvent(EventKind.DISAPPEAR, 1, before=(3,)),
              GapEvent(EventKind.MERGE, 1, before=(2, 4), after=(12,))]
    now = [gap(1, "L", 0, 4), gap(12, "R", 1, 4), gap(5, "L", 2, 4), gap(6, "R", 3, 4)]
    events.append(GapEvent(EventKind.APPEAR, 1, after=(6,), neighbours=(5, None)))
    tree.apply(1, events, now, lambda g: 1.0 if g.id in (1, 6) else 0.0)
    tree.next_target(lambda g: 2.0 if g.id == 5 else 1.0)
    return tree


def test_layout_root_on_top_children_in_order():
    tree = fig5_tree()
    pos = tree_layout(tree.graph)
    assert pos[ROOT][1] == 0.0 and all(p[1] < 0 for n, p in pos.items() if n != ROOT)
    xs = [pos[n][0] for n in tree.visible_ids()]
    assert xs == sorted(xs)
    assert pos[2][0] < pos[4][0] and pos[2][1] == pos[4][1] == -2.0


def test_draw_tree_returns_artists_and_marks(tmp_path):
    tree = fig5_tree()
    assert tree.target == 5
    fig, ax = plt.subplots(figsize=(5, 3))
    artists = draw_tree(ax, tree)
    labels = {t.get_text() for t in ax.texts}
    assert {"root", "1L", "12R", "2R", "4R", "5L", "6R"} <= labels
    assert len(artists) >= 2 * tree.graph.number_of_nodes() + tree.graph.number_of_edges()
    fig.savefig(tmp_path / "tree.png", dpi=80)
    plt.close(fig)
    assert (tmp_path / "tree.png").stat().st_size > 1000
