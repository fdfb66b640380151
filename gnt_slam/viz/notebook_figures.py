"""Figures behind the notebooks: pose graph before/after a loop closure, error over time, factor
residuals, the GNT story at chosen moments, SLAM stage timing.

Drawing functions take the Axes first and return their artists. Residuals are whitened: a
factor with measurement Z_ij and information Omega has error e = Z_ij^-1 (X_i^-1 X_j) (x, y,
theta) and squared Mahalanobis error e^T Omega e, chi-square with 3 dof when the factor is right.
A loop closure under a Cauchy kernel with threshold k counts with weight
w = 1 / (1 + e^T Omega e / k^2); a weight well below 1 means the optimiser has discounted it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes

from gnt_slam.chi2 import chi2_ppf
from gnt_slam.geometry import between, wrap_angle
from gnt_slam.slam.base import EdgeKind, GraphEdge, Keyframe
from gnt_slam.viz.slam import EDGE_COLOURS, draw_pose_graph_on_axes

TRUE_COLOUR, ODOM_COLOUR, EST_COLOUR = "0.45", "tab:brown", "tab:blue"  # ODOM: the path
# drawn bottom to top: odometry constraints (wide, faint) under ICP ones, loop closures on top
ZOOM_MARGIN_M = 1.0
DOWN_WEIGHTED_COLOUR = "tab:purple"
DOWN_WEIGHTED_BELOW = 0.5  # a loop factor with Cauchy weight below this is "down-weighted"
FACTOR_GATE_PROBABILITY = 0.95  # chi-square(3) line drawn on the residual plot
RESIDUAL_FLOOR = 1e-3  # smaller residuals are drawn at this value (log axis)
LOOP_EVENT_COLOUR = "tab:red"


# --- pose graph -------------------------------------------------------------------------------
@dataclass(frozen=True)
class FactorResidual:
    index: int  # position in mapper.edges
    i: int
    j: int
    kind: EdgeKind
    error: np.ndarray  # e = Z_ij^-1 (X_i^-1 X_j), (x, y, theta)
    chi2: float  # e^T Omega e
    weight: float  # Cauchy weight of loop factors; 1 for Gaussian factors

    @property
    def down_weighted(self) -> bool:
        return self.kind == EdgeKind.LOOP and self.weight < DOWN_WEIGHTED_BELOW


def factor_residuals(poses_map: np.ndarray, edges: Sequence[GraphEdge],
                     robust_k: float) -> list[FactorResidual]:
    """Whitened error of every factor at the given (optimised) keyframe poses."""
    out = []
    for n, edge in enumerate(edges):
        predicted = between(poses_map[edge.i], poses_map[edge.j])  # X_i^-1 X_j
        e = between(edge.measurement, predicted)  # Z_ij^-1 X_i^-1 X_j
        e[2] = wrap_angle(e[2])
        s = float(e @ edge.information @ e)  # e^T Omega e
        w = 1.0 / (1.0 + s / robust_k**2) if edge.kind == EdgeKind.LOOP else 1.0
        out.append(FactorResidual(n, edge.i, edge.j, EdgeKind(edge.kind), e, s, w))
    return out


def keyframe_step_indices(keyframes: Sequence[Keyframe], step_times_s: np.ndarray) -> np.ndarray:
    """Index of the step record each keyframe was taken at (matched by scan stamp)."""
    stamps = np.array([kf.stamp_s for kf in keyframes])
    idx = np.searchsorted(step_times_s, stamps - 1e-9)
    return np.clip(idx, 0, len(step_times_s) - 1)


def draw_path_on_axes(ax: Axes, poses: np.ndarray, label: str, colour: str,
                      style: str = "-", lw: float = 1.0) -> list:
    return ax.plot(poses[:, 0], poses[:, 1], style, color=colour, lw=lw, label=label)


def zoom_to(ax: Axes, points_xy: np.ndarray, margin_m: float = ZOOM_MARGIN_M) -> None:
    """Limit an equal-aspect map view to the given points plus a margin."""
    if len(points_xy):
        lo, hi = points_xy.min(axis=0) - margin_m, points_xy.max(axis=0) + margin_m
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])


def draw_down_weighted_loops(ax: Axes, poses_map: np.ndarray,
                             residuals: Sequence[FactorResidual]) -> list:
    """Loop factors the robust kernel discounts: thick dashed lines over the graph."""
    artists = []
    for r in (r for r in residuals if r.down_weighted):
        xy = poses_map[[r.i, r.j], :2]
        label = None if artists else f"down-weighted loop (w < {DOWN_WEIGHTED_BELOW})"
        artists += ax.plot(xy[:, 0], xy[:, 1], "--", color=DOWN_WEIGHTED_COLOUR, lw=2.5,
                           label=label, zorder=4)
    return artists


def draw_graph_against_truth(ax: Axes, poses_map: np.ndarray, edges: Sequence[GraphEdge],
                             true_xy: np.ndarray, odom_xy: np.ndarray, title: str = "",
                             residuals: Sequence[FactorResidual] | None = None) -> list:
    """The pose graph (edges by kind) over the true and the odometry-only trajectories."""
    artists = draw_path_on_axes(ax, true_xy, "true path", TRUE_COLOUR, ":", 1.5)
    artists += draw_path_on_axes(ax, odom_xy, "odometry only", ODOM_COLOUR, "--", 1.0)
    artists += draw_pose_graph_on_axes(ax, poses_map, edges, legend=False)
    if residuals:
        artists += draw_down_weighted_loops(ax, poses_map, residuals)
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title, fontsize=9)
    return artists


def draw_errors_over_time(ax: Axes, t_s: np.ndarray, errors_m: dict[str, np.ndarray],
                          events_t_s: Sequence[float] = (), colours: dict | None = None) -> list:
    """Position error per step (thin) and the running ATE RMSE (thick), loop closures marked."""
    colours = colours or {}
    artists = []
    for label, err in errors_m.items():
        colour = colours.get(label)
        running = np.sqrt(np.cumsum(err**2) / np.arange(1, len(err) + 1))  # ATE up to t
        artists += ax.plot(t_s, err, color=colour, lw=0.6, alpha=0.5)
        artists += ax.plot(t_s, running, color=colour or artists[-1].get_color(), lw=1.8,
                           label=f"{label}: ATE {running[-1]:.3f} m")
    for n, t in enumerate(events_t_s):
        artists.append(ax.axvline(t, color=LOOP_EVENT_COLOUR, lw=0.6, alpha=0.5,
                                  label="loop closure" if n == 0 else None))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [m] (thin: per step, thick: running ATE RMSE)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return artists


def draw_factor_residuals(ax: Axes, residuals: Sequence[FactorResidual], robust_k: float) -> list:
    """e^T Omega e of every factor (log scale), coloured by kind; down-weighted loops ringed."""
    artists = []
    for kind, colour in EDGE_COLOURS.items():
        sel = [r for r in residuals if r.kind == kind]
        if sel:
            shown = [max(r.chi2, RESIDUAL_FLOOR) for r in sel]
            artists.append(ax.scatter([r.index for r in sel], shown, s=10, color=colour,
                                      label=f"{kind.value} ({len(sel)})", zorder=3))
    down = [r for r in residuals if r.down_weighted]
    if down:
        artists.append(ax.scatter([r.index for r in down], [r.chi2 for r in down], s=120,
                                  facecolors="none", edgecolors=DOWN_WEIGHTED_COLOUR, lw=1.5,
                                  label=f"down-weighted loop (w < {DOWN_WEIGHTED_BELOW})",
                                  zorder=4))
        for r in down:
            artists.append(ax.annotate(f"{r.i}-{r.j} w={r.weight:.2f}", (r.index, r.chi2),
                                       xytext=(5, 5), textcoords="offset points", fontsize=7,
                                       color=DOWN_WEIGHTED_COLOUR))
    gate = chi2_ppf(FACTOR_GATE_PROBABILITY, 3)
    artists.append(ax.axhline(gate, color="0.4", ls="--", lw=0.8,
                              label=f"chi2(3) {FACTOR_GATE_PROBABILITY:.0%} = {gate:.2f}"))
    # w < DOWN_WEIGHTED_BELOW  <=>  e^T Omega e > k^2 (1 / w - 1)
    limit = robust_k**2 * (1.0 / DOWN_WEIGHTED_BELOW - 1.0)
    artists.append(ax.axhline(limit, color=DOWN_WEIGHTED_COLOUR, ls=":", lw=0.8,
                              label=f"Cauchy w = {DOWN_WEIGHTED_BELOW} (k = {robust_k:g})"))
    ax.set_yscale("log")
    ax.set_xlabel("factor index (order added)")
    ax.set_ylabel("whitened residual e^T Omega e")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return artists


# --- real log ---------------------------------------------------------------------------------
def draw_loop_closures_on_axes(ax: Axes, poses_map: np.ndarray, edges: Sequence[GraphEdge],
                               label: str = "trajectory") -> list:
    """A keyframe trajectory with its loop-closure edges drawn as chords."""
    artists = draw_path_on_axes(ax, poses_map, label, EST_COLOUR, "-", 0.8)
    loops = [e for e in edges if e.kind == EdgeKind.LOOP]
    for n, e in enumerate(loops):
        xy = poses_map[[e.i, e.j], :2]
        artists += ax.plot(xy[:, 0], xy[:, 1], "o-", color=EDGE_COLOURS[EdgeKind.LOOP], lw=1.2,
                           ms=3, label=f"loop closures ({len(loops)})" if n == 0 else None)
    ax.set_aspect("equal")
    ax.legend(fontsize=7)
    return artists


def draw_stage_timing(ax: Axes, timing_ms: dict[str, list[float]]) -> list:
    """Box plot of the time per call of each SLAM stage (log scale)."""
    stages = [s for s, v in timing_ms.items() if len(v)]
    if not stages:
        return [ax.text(0.5, 0.5, "no timing recorded", ha="center", transform=ax.transAxes)]
    box = ax.boxplot([timing_ms[s] for s in stages], showfliers=True)
    ax.set_xticks(range(1, len(stages) + 1), stages)
    ax.set_yscale("log")
    ax.set_ylabel("time per call [ms]")
    ax.grid(alpha=0.3, axis="y", which="both")
    return [a for group in box.values() for a in group]


def timing_rows(timing_ms: dict[str, list[float]]) -> list[tuple[str, int, float, float, float]]:
    """(stage, calls, median ms, 95th percentile ms, total s) per stage."""
    return [(s, len(v), float(np.median(v)), float(np.percentile(v, 95)), float(np.sum(v)) / 1e3)
            for s, v in timing_ms.items() if len(v)]


# --- the GNT story (gap_tracking notebook) ----------------------------------------------------
@dataclass(frozen=True)
class Moment:
    label: str
    step: int


def _applied(event_log: Sequence[dict], kind: str, after_step: int) -> dict | None:
    return next((e for e in event_log if e["kind"] == kind and e.get("applied", True)
                 and e["step"] > after_step), None)


def choose_moments(event_log: Sequence[dict],
                   chased_by_step: dict[int, int | None]) -> list[Moment]:
    """Four moments of a run: the first observation, the first merge, the first disappearance
    after it, and the start of a new chase after that (each falls back to a later step)."""
    last = max(chased_by_step) if chased_by_step else 0
    first = next((e["step"] for e in event_log if e["kind"] == "first_observation"), 0)
    merge = _applied(event_log, "merge", first)
    merge_step = merge["step"] if merge else first
    gone = _applied(event_log, "disappear", merge_step) or _applied(event_log, "disappear", first)
    gone_step = gone["step"] if gone else merge_step
    steps = sorted(chased_by_step)
    chase_step = next((k for k, prev in zip(steps[1:], steps, strict=False) if k > gone_step
                       and chased_by_step[k] is not None
                       and chased_by_step[k] != chased_by_step[prev]), last)
    moments = [Moment("first observation", first), Moment("first merge", merge_step),
               Moment("a gap disappears", gone_step), Moment("a new chase", chase_step)]
    return [m for n, m in enumerate(moments) if m.step not in {p.step for p in moments[:n]}]


def gap_sides(trees: Sequence[dict | None]) -> dict[int, str]:
    """gap id -> side (L/R) from node-link trees (hidden and vanished gaps included)."""
    sides: dict[int, str] = {}
    for tree in trees:
        for node in (tree or {}).get("nodes", []):
            if node.get("gap_id") is not None:
                sides[int(node["gap_id"])] = node["side"]
    return sides


def _children(tree: dict) -> dict:
    kids: dict = {}
    for e in tree.get("edges", []):
        kids.setdefault(e["source"], []).append(e["target"])
    return kids


def _event_text(e: dict, name) -> str:
    before = ", ".join(name(g) for g in e.get("before", []))
    after = ", ".join(name(g) for g in e.get("after", []))
    kind = e["kind"]
    if kind == "first_observation":
        text = (f"first observation: the robot sees gaps {after}; they become the root's "
                "children, all non-primitive (what they hide is unexplored)")
    elif kind == "merge":
        text = (f"gaps {before} merged into {after}: from here one gap hides both regions, so "
                f"{before} become children of {after} in the tree")
    elif kind == "split":
        text = (f"gap {before} split into {after}: a leaf is replaced by the new gaps (same "
                "primitive flag); a merged node gives its children back to the root")
    elif kind == "disappear":
        text = (f"gap {before} disappeared: the robot now sees the space it hid, so its "
                "node is deleted")
    elif kind == "appear":
        nb = [name(g) if g is not None else "-" for g in e.get("neighbours", [])]
        text = f"gap {after} appeared between {' and '.join(nb)}"
    elif kind == "relabel":
        seen = e.get("seen_fraction")
        share = f" ({seen:.0%} of it)" if seen is not None else ""
        text = (f"gap {before} relabelled primitive: the map has already seen the space it "
                f"hides{share}, so it needs no chase (map-aware primitive)")
    elif kind == "repair":
        text = (f"tree repaired from the tracker (dropped {e.get('dropped')}, added "
                f"{e.get('added')})")
    else:
        text = kind
    if not e.get("applied", True) and kind not in ("first_observation", "repair"):
        text += f" (not applied: {e.get('problem')})"
    return text


def describe_moment(moment: Moment, event_log: Sequence[dict], tree: dict | None,
                    chased_id: int | None, chase_start: int | None,
                    sides: dict[int, str], previous_id: int | None = None) -> str:
    """Markdown text: the tree events of this step and which gap is chased and why
    (``previous_id``: the gap chased before this chase began)."""
    def name(g) -> str:
        return f"{g}{sides.get(int(g), '')}"

    lines = [f"**Step {moment.step}: {moment.label}.**"]
    lines += [f"- {_event_text(e, name)}" for e in event_log if e["step"] == moment.step]
    if tree is not None:
        nodes = {n["id"]: n for n in tree.get("nodes", [])}
        kids = _children(tree)
        root = kids.get("root", [])
        reachable, stack = [], list(root)
        while stack:  # pre-order from the root: nodes left unattached do not count
            n = stack.pop(0)
            reachable.append(n)
            stack[:0] = kids.get(n, [])
        open_leaves = [n for n in reachable if not kids.get(n) and not nodes[n]["primitive"]]
        lines.append(f"- root children (what the robot sees now): "
                     f"{', '.join(name(g) for g in root) or 'none'}; non-primitive leaves "
                     f"still to explore: {', '.join(name(g) for g in open_leaves) or 'none'}")
    if chased_id is None:
        lines.append("- no gap is chased at this step (looking around, or nothing left)")
    else:
        since = f" since step {chase_start}" if chase_start is not None else ""
        lines.append(f"- chasing gap {name(chased_id)}{since}: it is (or hides) a non-primitive "
                     "leaf, and of those it has the shortest planned path to its viewpoint")
    if previous_id is not None and previous_id != chased_id:
        lines.append(f"- the previous target {name(previous_id)} "
                     f"{_fate(event_log, previous_id, chase_start or moment.step)}")
    return "\n".join(lines)


def _fate(event_log: Sequence[dict], gap_id: int, until_step: int) -> str:
    """What last happened to a gap up to a step, as a phrase."""
    for e in reversed([e for e in event_log if e["step"] <= until_step]):
        if gap_id in e.get("before", []) and e.get("applied", True):
            if e["kind"] == "relabel":
                return (f"was relabelled primitive at step {e['step']} (the map had seen what "
                        "it hides), so its chase ended")
            if e["kind"] == "disappear":
                return f"disappeared at step {e['step']}, so its chase ended"
            return f"ended in a {e['kind']} at step {e['step']} (into {e.get('after')})"
        if gap_id in e.get("dropped", []):
            return f"was dropped by a tree repair at step {e['step']}"
    return ("is still tracked: it became primitive (the map has seen what it hides) or its "
            "chase was given up")
