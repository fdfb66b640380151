"""Run-folder figures: the paper's Fig. 5 view (map, gaps, tree) and coverage curves."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gnt_slam.explore.recorder import Snapshot  # noqa: E402
from gnt_slam.viz.gaps import GapSnapshot, draw_gap_snapshot  # noqa: E402
from gnt_slam.viz.tree import draw_tree  # noqa: E402

TRUE_WALL_COLOUR = "0.85"
TRUE_TRAJECTORY_COLOUR = "0.55"
GOAL_COLOUR = "tab:purple"
STRATEGY_COLOURS = {"gnt": "tab:blue", "frontier": "tab:orange"}
FIG_DPI = 110
TREE_MAX_NODES = 30  # larger trees are drawn to depth TREE_SHOWN_DEPTH, with a count of the rest
TREE_SHOWN_DEPTH = 2


def draw_true_walls(ax: Axes, segments_xy: np.ndarray) -> list:
    """The true world, faintly, for the reader (the robot never sees it)."""
    xs = np.column_stack([segments_xy[:, 0], segments_xy[:, 2], np.full(len(segments_xy), np.nan)])
    ys = np.column_stack([segments_xy[:, 1], segments_xy[:, 3], np.full(len(segments_xy), np.nan)])
    return ax.plot(xs.ravel(), ys.ravel(), color=TRUE_WALL_COLOUR, linewidth=2.0, zorder=0)


def draw_mission_view(
    ax_map: Axes, ax_tree: Axes | None, snap: Snapshot, segments_xy: np.ndarray | None = None,
    goal_xy: np.ndarray | None = None, robot_radius_m: float = 0.2, title: str = "",
) -> list:
    """One Fig. 5 panel: point map, trajectory, robot, tracked gaps, detections; tree beside."""
    artists = [] if segments_xy is None else draw_true_walls(ax_map, segments_xy)
    gap_snap = GapSnapshot(
        points_xy=snap.points_map_xy, trajectory_xy=snap.trajectory_map_xy.reshape(-1, 2),
        T_map_robot=snap.T_map_robot, gaps=snap.gaps, detections=snap.detections,
        title=title or f"step {snap.step}: {snap.target or 'idle'}",
    )
    artists += draw_gap_snapshot(ax_map, gap_snap, robot_radius_m)
    if goal_xy is not None:
        artists += ax_map.plot(*goal_xy, "*", color=GOAL_COLOUR, markersize=12, label="goal")
    if ax_tree is not None:
        ax_tree.set_axis_off()
        title = "Gap Navigation Tree"
        if snap.tree:
            graph = nx.node_link_graph(snap.tree, directed=True, edges="edges")
            shown = readable_tree(graph)
            if shown.number_of_nodes() < graph.number_of_nodes():
                title += (f" ({graph.number_of_nodes() - 1} nodes; "
                          f"depth <= {TREE_SHOWN_DEPTH} shown)")
            artists += draw_tree(ax_tree, shown, chased=snap.chased_id)
        ax_tree.set_title(title)
    return artists


def _draw_snapshot_panel(ax_map: Axes, ax_tree: Axes | None, mission, snap: Snapshot) -> None:
    """Map (with the faint true world and true path) and tree of one snapshot."""
    goal = next((r.goal_xy for r in reversed(mission.recorder.steps) if r.step <= snap.step), None)
    draw_mission_view(
        ax_map, ax_tree, snap, mission.world.segments_xy, goal, mission.config.sim.robot.radius_m
    )
    true_xy = mission.recorder.array("T_world_robot")[: snap.step + 1, :2]
    ax_map.plot(true_xy[:, 0], true_xy[:, 1], ":", color=TRUE_TRAJECTORY_COLOUR, label="true path")
    record = mission.recorder.steps[min(snap.step, len(mission.recorder.steps) - 1)]
    ax_map.set_title(f"step {snap.step}: {snap.target or 'idle'}, coverage {record.coverage:.2f}")


def readable_tree(graph: nx.DiGraph, root="root") -> nx.DiGraph:
    """The tree itself when small; else its top TREE_SHOWN_DEPTH levels (child order kept)."""
    if graph.number_of_nodes() <= TREE_MAX_NODES or root not in graph:
        return graph
    depth = nx.single_source_shortest_path_length(graph, root, cutoff=TREE_SHOWN_DEPTH)
    return graph.subgraph(n for n, d in depth.items() if d <= TREE_SHOWN_DEPTH).copy()


def mission_figure(mission, snap: Snapshot | None = None) -> Figure:
    """One moment: map with gaps (left) and the Gap Navigation Tree (right)."""
    snap = snap or mission.recorder.snapshots[-1]
    fig, (ax_map, ax_tree) = plt.subplots(
        1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.6, 1.0]}
    )
    _draw_snapshot_panel(ax_map, ax_tree, mission, snap)
    ex = mission.config.explore
    fig.suptitle(f"{mission.world.name} / {ex.strategy} / {ex.mapping}")
    fig.tight_layout()
    return fig


def story_snapshots(snapshots: Sequence[Snapshot], n: int = 4) -> list[Snapshot]:
    """n moments for the paper's Fig. 5 layout: evenly spread, preferring ones with a tree."""
    with_tree = [s for s in snapshots if s.tree and len(s.tree.get("nodes", [])) > 1]
    pool = with_tree if len(with_tree) >= n - 1 else list(snapshots)
    idx = np.unique(np.linspace(0, len(pool) - 1, n - 1).round().astype(int))
    chosen = [pool[i] for i in idx]
    if snapshots and chosen[-1] is not snapshots[-1]:
        chosen.append(snapshots[-1])
    return chosen[-n:]


def story_figure(mission) -> Figure:
    """figures/final.png: like the paper's Fig. 5, maps with tracked gaps (top row) and the
    tree (bottom row) at moments through the run, the last one the end of the run."""
    snaps = story_snapshots(mission.recorder.snapshots)
    has_tree = getattr(mission.strategy, "tree", None) is not None
    rows = 2 if has_tree else 1  # frontier exploration has no tree to draw
    fig, axes = plt.subplots(
        rows, len(snaps), figsize=(4.6 * len(snaps), 8.5 if has_tree else 5.5), squeeze=False,
        gridspec_kw={"height_ratios": [1.5, 1.0] if has_tree else [1.0]},
    )
    for k, snap in enumerate(snaps):
        _draw_snapshot_panel(axes[0, k], axes[1, k] if has_tree else None, mission, snap)
    ex, m = mission.config.explore, mission.state
    fig.suptitle(
        f"{mission.world.name} / {ex.strategy} / {ex.mapping}, seed {mission.config.seed}: "
        f"{m.terminated}, coverage {mission.coverage.coverage:.3f}, "
        f"path {mission.sim.path_length_m:.1f} m"
    )
    fig.tight_layout()
    return fig


def save_final_figure(path: Path, mission) -> Path:
    """figures/final.png: the story of the mission in the style of the paper's Fig. 5."""
    snaps = mission.recorder.snapshots
    if not snaps or snaps[-1].step != mission.state.step - 1:
        snaps.append(
            mission.snapshot(mission.state.step - 1, mission.mapper.T_map_robot, _no_decision())
        )
    fig = story_figure(mission)
    fig.savefig(path, dpi=FIG_DPI)
    plt.close(fig)
    return path


def _no_decision():
    from gnt_slam.explore.base import Decision

    return Decision(None)


def draw_coverage_curves(ax: Axes, runs: Sequence[dict]) -> list:
    """Coverage against true path length, one line per run, coloured by strategy."""
    artists, labelled = [], set()
    for m in runs:
        curve = np.asarray(m["coverage_curve"], dtype=float).reshape(-1, 2)
        strategy = m.get("label", m["strategy"])
        colour = STRATEGY_COLOURS.get(m["strategy"], "0.3")
        label = None if strategy in labelled else strategy
        labelled.add(strategy)
        artists += ax.plot(curve[:, 0], curve[:, 1], color=colour, label=label, linewidth=1.2)
    for level in (0.9, 0.95):
        artists.append(ax.axhline(level, color="0.8", linestyle="--", linewidth=0.8))
    ax.set_xlabel("path length [m]")
    ax.set_ylabel("coverage (fraction of reachable free area)")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    if labelled:
        ax.legend(loc="lower right")
    return artists


def save_coverage_figure(path: Path, runs: Sequence[dict], title: str = "") -> Path:
    fig, ax = plt.subplots(figsize=(6, 4))
    draw_coverage_curves(ax, runs)
    ax.set_title(title or (runs[0]["world"] if runs else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=FIG_DPI)
    plt.close(fig)
    return path
