"""SLAM figures: point maps with trajectories, the pose graph by edge kind, odometry vs SLAM."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gnt_slam.slam.base import EdgeKind, GraphEdge  # noqa: E402

MAP_POINT_COLOUR = "0.15"
MAP_POINT_SIZE = 0.3
TRAJECTORY_COLOUR = "tab:blue"
EDGE_COLOURS = {EdgeKind.ICP: "tab:green", EdgeKind.ODOMETRY: "tab:orange",
                EdgeKind.LOOP: "tab:red"}
# odometry wide and faint under ICP, loop closures on top: (line width, alpha) in draw order
EDGE_STYLES = {EdgeKind.ODOMETRY: (2.5, 0.5), EdgeKind.ICP: (0.9, 1.0), EdgeKind.LOOP: (1.4, 1.0)}
KEYFRAME_COLOUR, KEYFRAME_SIZE = "k", 3.0


def draw_point_map_on_axes(ax, points_map_xy: np.ndarray, poses_map: np.ndarray | None = None,
                           title: str | None = None) -> list:
    """Map points and (optionally) the trajectory; equal aspect. Returns the artists."""
    artists = [ax.scatter(points_map_xy[:, 0], points_map_xy[:, 1], s=MAP_POINT_SIZE,
                          c=MAP_POINT_COLOUR, marker=".", linewidths=0)]
    if poses_map is not None and len(poses_map):
        artists += ax.plot(poses_map[:, 0], poses_map[:, 1], color=TRAJECTORY_COLOUR, lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return artists


def draw_pose_graph_on_axes(ax, poses_map: np.ndarray, edges: list[GraphEdge],
                            legend: bool = True) -> list:
    """Keyframes and their edges by kind (odometry under ICP, loop closures on top)."""
    artists = []
    for kind, (lw, alpha) in EDGE_STYLES.items():
        sel = [e for e in edges if e.kind == kind]
        if not sel:
            continue
        ij = np.array([[e.i, e.j] for e in sel])
        xs = np.stack([poses_map[ij[:, 0], 0], poses_map[ij[:, 1], 0]])
        ys = np.stack([poses_map[ij[:, 0], 1], poses_map[ij[:, 1], 1]])
        lines = ax.plot(xs, ys, color=EDGE_COLOURS[kind], lw=lw, alpha=alpha, zorder=2)
        lines[0].set_label(f"{kind.value} edges ({len(sel)})")
        artists += lines
    artists.append(ax.scatter(poses_map[:, 0], poses_map[:, 1], s=KEYFRAME_SIZE,
                              c=KEYFRAME_COLOUR, zorder=3, label="keyframes"))
    ax.set_aspect("equal")
    if legend:  # below the axes: a dense graph leaves no corner free
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), borderaxespad=2.5, ncol=4,
                  fontsize=7, frameon=False)  # a fixed distance under the tick labels
    return artists


def save_map_comparison(path: str | Path, odom_points_xy: np.ndarray, odom_poses: np.ndarray,
                        slam_points_xy: np.ndarray, slam_poses: np.ndarray,
                        slam_edges: list[GraphEdge] | None = None, dpi: int = 150) -> Path:
    """Odometry map and SLAM map side by side (plus the pose graph if edges are given)."""
    n = 3 if slam_edges else 2
    fig, axes = plt.subplots(1, n, figsize=(7 * n, 7))
    draw_point_map_on_axes(axes[0], odom_points_xy, odom_poses, "odometry only")
    draw_point_map_on_axes(axes[1], slam_points_xy, slam_poses, "SLAM (iSAM2 + ICP + loops)")
    if slam_edges:
        draw_pose_graph_on_axes(axes[2], slam_poses, slam_edges)
        axes[2].set_title("pose graph")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


RELATION_COLOUR, RELATION_LONG_COLOUR = "tab:blue", "tab:red"


def draw_relation_errors_on_axes(ax, errors, long_span_s: float = 20.0) -> list:
    """Translational relation error [m] against the relation's first stamp [s from the log's
    start]; long-span relations (> long_span_s) in their own colour."""
    t = errors.stamps_s[:, 0] - errors.stamps_s[:, 0].min()
    long_ = errors.span_s > long_span_s
    artists = [ax.scatter(t[~long_], errors.trans_m[~long_], s=4, c=RELATION_COLOUR,
                          label=f"span <= {long_span_s:g} s"),
               ax.scatter(t[long_], errors.trans_m[long_], s=6, c=RELATION_LONG_COLOUR,
                          label=f"span > {long_span_s:g} s")]
    ax.set_xlabel("time of the relation's first pose [s]")
    ax.set_ylabel("translational relation error [m]")
    ax.set_yscale("log")
    ax.legend(loc="best", fontsize=7)
    return artists


def save_relation_errors(path: str | Path, errors, dpi: int = 120) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4))
    draw_relation_errors_on_axes(ax, errors)
    ax.set_title(f"relation error along the log: mean {np.mean(errors.trans_m):.3f} m "
                 "(Kümmerle et al. 2009 relations, CC-BY)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
