"""Figures of the gap tracker in the style of the paper's Fig. 5.

Each ``draw_*`` function takes the Axes first and returns its artists. Tracked gaps are squares
with their id, coloured by side, inside their 95% covariance ellipse; this step's detections are
dotted bearing lines from the robot. The ellipse scale is the 2-dof chi-square quantile: a
point x lies inside the 95% region of N(m, P) when (x - m)^T P^-1 (x - m) <= chi2.ppf(0.95, 2)
= 5.991, so the semi-axes are sqrt(5.991 * eigenvalue).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Ellipse

from gnt_slam.chi2 import chi2_ppf
from gnt_slam.gaps.types import GapDetection, Side, TrackedGap

ELLIPSE_PROBABILITY = 0.95
ELLIPSE_SCALE = float(np.sqrt(chi2_ppf(ELLIPSE_PROBABILITY, 2)))  # Mahalanobis radius
SIDE_COLOURS = {Side.L: "tab:blue", Side.R: "tab:red"}
MAP_COLOUR, MAP_SIZE = "0.35", 1.0
TRAJECTORY_COLOUR, ROBOT_COLOUR = "tab:green", "tab:green"
RAY_COLOUR = "0.5"
GAP_MARKER_SIZE = 6.0
LABEL_FONT_SIZE = 7


@dataclass
class GapSnapshot:
    """What one Fig. 5 panel shows."""

    points_xy: np.ndarray
    trajectory_xy: np.ndarray
    T_map_robot: np.ndarray
    gaps: Sequence[TrackedGap]
    detections: Sequence[GapDetection]
    title: str = ""


def draw_point_map(ax: Axes, points_xy: np.ndarray):
    return ax.scatter(points_xy[:, 0], points_xy[:, 1], s=MAP_SIZE, c=MAP_COLOUR, linewidths=0)


def draw_trajectory(ax: Axes, trajectory_xy: np.ndarray):
    (line,) = ax.plot(trajectory_xy[:, 0], trajectory_xy[:, 1], "-", color=TRAJECTORY_COLOUR,
                      linewidth=1.0)
    return line


def draw_robot(ax: Axes, T_map_robot: np.ndarray, radius_m: float = 0.2) -> list:
    body = ax.add_patch(Circle(T_map_robot[:2], radius_m, fill=False, color=ROBOT_COLOUR))
    tip = T_map_robot[:2] + 1.5 * radius_m * np.array([np.cos(T_map_robot[2]),
                                                       np.sin(T_map_robot[2])])
    (heading,) = ax.plot(*np.column_stack([T_map_robot[:2], tip]), color=ROBOT_COLOUR)
    return [body, heading]


def covariance_ellipse(mean_xy: np.ndarray, cov: np.ndarray, **kwargs) -> Ellipse:
    """The 95% ellipse of N(mean, cov): semi-axes sqrt(chi2.ppf(0.95, 2) * lambda_i)."""
    lam, V = np.linalg.eigh(cov)
    width, height = 2.0 * ELLIPSE_SCALE * np.sqrt(np.maximum(lam[::-1], 0.0))
    angle_deg = float(np.degrees(np.arctan2(V[1, 1], V[0, 1])))
    return Ellipse(mean_xy, width, height, angle=angle_deg, fill=False, **kwargs)


def draw_tracked_gaps(ax: Axes, gaps: Sequence[TrackedGap]) -> list:
    artists = []
    for g in gaps:
        colour = SIDE_COLOURS[Side(g.side)]
        artists.append(ax.add_patch(covariance_ellipse(g.mean_xy, g.cov, color=colour, lw=0.8)))
        (mark,) = ax.plot(*g.mean_xy, "s", ms=GAP_MARKER_SIZE, mfc="none" if g.passable else
                          colour, mec=colour)
        label = ax.annotate(f"{g.id}{Side(g.side).value}", g.mean_xy, xytext=(4, 4),
                            textcoords="offset points", fontsize=LABEL_FONT_SIZE, color=colour)
        artists += [mark, label]
    return artists


def draw_detection_rays(ax: Axes, T_map_robot: np.ndarray, detections: Sequence[GapDetection]):
    artists = []
    for d in detections:
        (ray,) = ax.plot([T_map_robot[0], d.tangent_xy[0]], [T_map_robot[1], d.tangent_xy[1]],
                         ":", color=RAY_COLOUR, linewidth=0.8)
        artists.append(ray)
    return artists


def draw_gap_snapshot(ax: Axes, snap: GapSnapshot, robot_radius_m: float = 0.2) -> list:
    """One Fig. 5 panel: map, trajectory, robot, detections and tracked gaps."""
    artists = [draw_point_map(ax, snap.points_xy), draw_trajectory(ax, snap.trajectory_xy)]
    artists += draw_detection_rays(ax, snap.T_map_robot, snap.detections)
    artists += draw_robot(ax, snap.T_map_robot, robot_radius_m)
    artists += draw_tracked_gaps(ax, snap.gaps)
    ax.set_aspect("equal")
    ax.set_title(snap.title, fontsize=9)
    ax.tick_params(labelsize=7)
    return artists


def gap_figure(snapshots: Sequence[GapSnapshot], ncols: int = 2, size_in: float = 4.5) -> Figure:
    """A grid of panels (the paper's Fig. 5 has four)."""
    nrows = int(np.ceil(len(snapshots) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(size_in * ncols, size_in * nrows),
                             squeeze=False)
    for ax, snap in zip(axes.flat, snapshots, strict=False):
        draw_gap_snapshot(ax, snap)
    for ax in list(axes.flat)[len(snapshots):]:
        ax.set_axis_off()
    fig.tight_layout()
    return fig
