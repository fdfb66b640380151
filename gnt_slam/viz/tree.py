"""Draw the Gap Navigation Tree on a given Axes: root at top, children in order.

Each node is a circle labelled with its gap id and side (L/R); primitive nodes are filled grey,
non-primitive ones white with a dark edge (the nodes still to explore), relabelled nodes (map-aware
primitives) carry a small "m", nodes that came back from a split under a new tracker id say
which id they had ("was 2"). The chased node gets a thick red ring.
"""

from __future__ import annotations

import networkx as nx
from matplotlib.axes import Axes
from matplotlib.patches import Circle

from gnt_slam.gnt.journal import children_of
from gnt_slam.gnt.operations import ROOT
from gnt_slam.gnt.tree import GapNavigationTree

NODE_RADIUS = 0.32
LEVEL_HEIGHT = 1.0
COLOR_PRIMITIVE = "0.75"
COLOR_NON_PRIMITIVE = "white"
COLOR_ROOT = "0.35"
COLOR_EDGE = "0.2"
COLOR_CHASED = "tab:red"
FONT_SIZE = 8
LEGEND = "grey: primitive   white: to explore   m: map-aware primitive   red ring: chased"


def tree_layout(graph: nx.DiGraph) -> dict:
    """(x, y) of every node: leaves at consecutive x in child order, parents centred over their
    children, depth d at y = -d."""
    pos: dict = {}
    next_x = [0.0]

    def place(node, depth: int) -> float:
        kids = children_of(graph, node)
        if kids:
            xs = [place(k, depth + 1) for k in kids]
            x = 0.5 * (xs[0] + xs[-1])
        else:
            x = next_x[0]
            next_x[0] += 1.0
        pos[node] = (x, -depth * LEVEL_HEIGHT)
        return x

    place(ROOT, 0)
    return pos


def draw_tree(
    ax: Axes, tree: GapNavigationTree | nx.DiGraph, chased: int | None = None, legend: bool = True
) -> list:
    """Draw the tree on ``ax``; ``chased`` defaults to the tree's last target. Returns artists."""
    graph = tree.graph if isinstance(tree, GapNavigationTree) else tree
    if chased is None and isinstance(tree, GapNavigationTree):
        chased = tree.target
    pos = tree_layout(graph)
    artists = []
    for parent, child in graph.edges:
        (x0, y0), (x1, y1) = pos[parent], pos[child]
        artists += ax.plot([x0, x1], [y0, y1], color=COLOR_EDGE, lw=1.0, zorder=1)
    for node, (x, y) in pos.items():
        artists += _draw_node(ax, graph.nodes[node], node, x, y, node == chased)
    if legend:
        artists.append(ax.text(0.0, 0.0, LEGEND, transform=ax.transAxes, fontsize=FONT_SIZE - 2,
                               color=COLOR_EDGE, va="bottom"))
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    ax.set_xlim(min(xs) - 1.0, max(xs) + 1.0)
    ax.set_ylim(min(ys) - 0.8, max(ys) + 0.8)
    ax.set_aspect("equal")
    ax.set_axis_off()
    return artists


def _draw_node(ax: Axes, attrs: dict, node, x: float, y: float, is_chased: bool) -> list:
    if node == ROOT:
        face, label, text_color = COLOR_ROOT, "root", "white"
    else:
        face = COLOR_PRIMITIVE if attrs["primitive"] else COLOR_NON_PRIMITIVE
        label, text_color = f"{attrs['gap_id']}{attrs['side']}", "black"
    edge_width = 2.0 if node != ROOT and not attrs["primitive"] else 1.0
    circle = Circle((x, y), NODE_RADIUS, facecolor=face, edgecolor=COLOR_EDGE, lw=edge_width,
                    zorder=2)
    artists = [ax.add_patch(circle)]
    size = FONT_SIZE - 2 if node == ROOT else FONT_SIZE
    artists.append(ax.text(x, y, label, ha="center", va="center", fontsize=size,
                           color=text_color, zorder=3))
    if node != ROOT and attrs.get("aliases"):
        former = ",".join(str(a) for a in attrs["aliases"])
        artists.append(ax.text(x, y - 1.5 * NODE_RADIUS, f"was {former}", ha="center",
                               va="top", fontsize=FONT_SIZE - 2, color=COLOR_EDGE, zorder=3))
    if node != ROOT and attrs.get("relabelled"):
        artists.append(ax.text(x + NODE_RADIUS, y + NODE_RADIUS, "m", fontsize=FONT_SIZE - 2,
                               color=COLOR_EDGE, zorder=3))
    if is_chased:
        ring = Circle((x, y), NODE_RADIUS * 1.35, fill=False, edgecolor=COLOR_CHASED, lw=2.5,
                      zorder=4)
        artists.append(ax.add_patch(ring))
    return artists
