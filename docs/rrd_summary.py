"""What a gnt_slam rerun recording holds, without a screen: read the .rrd back with the rerun
SDK (gnt_slam/viz/rrd_read.py) and draw the last logged state of each entity, plus a table of
entity paths and row counts.

    python docs/rrd_summary.py runs/office.rrd --out docs/figures/rrd_summary.png
    python docs/rrd_summary.py runs/mit.rrd --timeline scan    # a `gnt-slam slam` recording

Panels: the map (occupancy grid image placed by its transform, point map, true / estimated /
odometry trajectories, tracked gaps with their 95 % ellipses, the goal), the Gap Navigation
Tree as logged (GraphNodes / GraphEdges), the scalars over the timeline, and the entity table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from gnt_slam.viz.rrd_read import (  # noqa: E402
    RrdRecording,
    positions_xy,
    read_rrd,
    scalar,
    strips_xy,
)
from gnt_slam.viz.tree import tree_layout  # noqa: E402

TRAJECTORY_COLOURS = {"true": "tab:green", "estimated": "tab:blue", "odometry": "tab:orange"}
SIDE_COLOURS = {"L": "tab:blue", "R": "tab:red"}
MAP_POINT_SIZE, SCAN_POINT_SIZE = 1.0, 2.0


def _last(rec: RrdRecording, entity: str, component: str):
    col = rec.column(entity, component)
    return None if col is None else col.last()


def draw_grid(ax: Axes, rec: RrdRecording) -> list:
    """The last occupancy grid image, placed by its pixel -> metre transform."""
    fmt = _last(rec, "/map/grid/image", "Image:format")
    buf = _last(rec, "/map/grid/image", "Image:buffer")
    t = _last(rec, "/map/grid", "Transform3D:translation")
    m = _last(rec, "/map/grid", "Transform3D:mat3x3")
    if fmt is None or buf is None or t is None or m is None:
        return []
    w, h = fmt.as_py()[0]["width"], fmt.as_py()[0]["height"]
    image = np.asarray(buf.as_py()[0], dtype=np.uint8).reshape(h, w)
    tx, ty, _ = t.as_py()[0]
    res = m.as_py()[0][0]
    return [ax.imshow(image, cmap="gray", vmin=0, vmax=255, origin="upper", zorder=0,
                      extent=[tx, tx + w * res, ty - h * res, ty])]


def draw_map(ax: Axes, rec: RrdRecording) -> list:
    """Grid, point map, the three trajectories, gaps with ellipses and the goal, as last logged."""
    artists = draw_grid(ax, rec)
    points = positions_xy(_last(rec, "/map/points", "Points2D:positions"))
    artists.append(ax.scatter(points[:, 0], points[:, 1], s=MAP_POINT_SIZE, c="0.3",
                              linewidths=0, label=f"map/points ({len(points)})"))
    scan = positions_xy(_last(rec, "/map/scan", "Points2D:positions"))
    if len(scan):
        artists.append(ax.scatter(scan[:, 0], scan[:, 1], s=SCAN_POINT_SIZE, c="m",
                                  linewidths=0, label="map/scan (last)"))
    for what, colour in TRAJECTORY_COLOURS.items():
        for xy in strips_xy(_last(rec, f"/map/trajectory/{what}", "LineStrips2D:strips")):
            (line,) = ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=1.0,
                              label=f"map/trajectory/{what}")
            artists.append(line)
    for xy in strips_xy(_last(rec, "/map/gaps/ellipses", "LineStrips2D:strips")):
        artists += ax.plot(xy[:, 0], xy[:, 1], color="tab:purple", lw=0.8)
    gaps = positions_xy(_last(rec, "/map/gaps", "Points2D:positions"))
    labels = _last(rec, "/map/gaps", "Points2D:labels")
    for xy, label in zip(gaps, labels.as_py() if labels is not None else [], strict=False):
        colour = SIDE_COLOURS.get(label[-1], "k")
        artists += ax.plot(*xy, "s", ms=5, color=colour)
        artists.append(ax.annotate(label, xy, xytext=(3, 3), textcoords="offset points",
                                   fontsize=7, color=colour))
    goal = positions_xy(_last(rec, "/map/goal", "Points2D:positions"))
    if len(goal):
        artists += ax.plot(goal[:, 0], goal[:, 1], "*", ms=12, color="tab:red", label="map/goal")
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=7)
    ax.set_title("map (last logged state)")
    return artists


def draw_logged_tree(ax: Axes, rec: RrdRecording) -> list:
    """The last logged GraphNodes / GraphEdges of ``/tree`` in the GNT's layout."""
    ids = _last(rec, "/tree", "GraphNodes:node_ids")
    edges = _last(rec, "/tree", "GraphEdges:edges")
    ax.set_axis_off()
    if ids is None:
        ax.set_title("no /tree in this recording")
        return []
    labels = dict(zip(ids.as_py(), _last(rec, "/tree", "GraphNodes:labels").as_py(),
                      strict=True))
    graph = nx.DiGraph()
    graph.add_nodes_from(ids.as_py())
    graph.add_edges_from((e["first"], e["second"]) for e in (edges.as_py() if edges else []))
    pos = tree_layout(graph)
    artists = [ax.plot([pos[a][0], pos[b][0]], [pos[a][1], pos[b][1]], "k-", lw=0.6)[0]
               for a, b in graph.edges]
    for node, (x, y) in pos.items():
        artists.append(ax.text(x, y, labels.get(node, node), ha="center", va="center",
                               fontsize=7, bbox={"boxstyle": "circle", "fc": "w", "lw": 0.6}))
    ax.set_title(f"tree: {graph.number_of_nodes()} nodes (step "
                 f"{rec.column('/tree', 'GraphNodes:node_ids').index[-1]})")
    ax.autoscale()
    return artists


def draw_scalars(ax: Axes, rec: RrdRecording) -> list:
    artists = []
    for entity, component in sorted(rec.columns):
        if component == "Scalars:scalars":
            col = rec.columns[(entity, component)]
            y = np.array([scalar(v) for v in col.values])
            if np.ptp(y) > 0:
                y = (y - y.min()) / np.ptp(y)
            (line,) = ax.plot(col.index, y, lw=1.0, label=f"{entity} (scaled)")
            artists.append(line)
    ax.set_xlabel(rec.timeline)
    ax.legend(fontsize=7)
    ax.set_title("scalars")
    return artists


def entity_table(rec: RrdRecording) -> list[tuple[str, int]]:
    return [(e, rec.rows(e)) for e in rec.entity_paths if not e.startswith("/__")]


def draw_table(ax: Axes, rec: RrdRecording) -> list:
    ax.set_axis_off()
    steps = rec.timeline_values()
    rows = [[e, str(n)] for e, n in entity_table(rec)]
    table = ax.table(cellText=rows, colLabels=["entity path", "rows"], loc="center",
                     colLoc="left", cellLoc="left")
    table.auto_set_font_size(False)
    table.set_fontsize(7)
    ax.set_title(f"{len(steps)} {rec.timeline}s logged ({steps.min() if len(steps) else '-'}"
                 f"..{steps.max() if len(steps) else '-'})")
    return [table]


def save_summary(rec: RrdRecording, out: Path) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(13, 10))
    draw_map(axes[0, 0], rec)
    draw_logged_tree(axes[0, 1], rec)
    draw_scalars(axes[1, 0], rec)
    draw_table(axes[1, 1], rec)
    fig.suptitle(f"{rec.path.name}: read back with rerun.chunk.RrdReader")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rrd", type=Path)
    parser.add_argument("--timeline", default="step", help="step (explore) or scan (slam)")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/rrd_summary.png"))
    args = parser.parse_args()
    rec = read_rrd(args.rrd, args.timeline)
    for entity, rows in entity_table(rec):
        print(f"{entity:32s} {rows:6d}")
    print(f"{len(rec.timeline_values())} {args.timeline}s; wrote {save_summary(rec, args.out)}")


if __name__ == "__main__":
    main()
