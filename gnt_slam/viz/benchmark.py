"""Benchmark figures: coverage against path length, and position error over time.

Drawing functions take the Axes first and return their artists; ``save_*`` wrap them in a
figure. One line per run; colour per strategy label (coverage) or per estimate (error).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
    from gnt_slam.eval.summary import PositionErrors

LABEL_COLOURS = {"gnt": "tab:blue", "frontier": "tab:orange",
                 "gnt[no-map-primitives]": "tab:green", "gnt[round-covariance]": "tab:purple"}
FALLBACK_COLOURS = ("tab:red", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
MAPPING_LINESTYLES = {"slam": "-", "odometry": "--", "ground-truth": ":"}
ESTIMATE_COLOURS = {"slam": "tab:blue", "odometry": "tab:orange", "ground-truth": "tab:green"}
ODOMETRY_COLOUR = "0.55"
LINE_WIDTH = 1.1
LINE_ALPHA = 0.8
FIGURE_SIZE_IN = (6.4, 4.2)
FIGURE_DPI = 120


@dataclass
class CurveRun:
    """One run's identity and, for coverage figures, its (N, 2) [path_length_m, coverage]."""

    label: str
    mapping: str
    seed: int
    curve: np.ndarray | None


def label_colour(label: str, order: list[str]) -> str:
    if label in LABEL_COLOURS:
        return LABEL_COLOURS[label]
    return FALLBACK_COLOURS[order.index(label) % len(FALLBACK_COLOURS)]


def _legend_once(ax, artist, text: str, seen: set[str]) -> None:
    """Label only the first line of each kind, so the legend has one entry per kind."""
    if text not in seen:
        artist.set_label(text)
        seen.add(text)


def draw_coverage_on_axes(ax, runs: list[CurveRun]) -> list:
    """Coverage against true path length, a line per run; colour = label, style = mapping."""
    order = list(dict.fromkeys(r.label for r in runs))
    multiple_mappings = len({r.mapping for r in runs}) > 1
    artists, seen = [], set()
    for run in runs:
        if run.curve is None or len(run.curve) == 0:
            continue
        (line,) = ax.plot(run.curve[:, 0], run.curve[:, 1], lw=LINE_WIDTH, alpha=LINE_ALPHA,
                          color=label_colour(run.label, order),
                          ls=MAPPING_LINESTYLES.get(run.mapping, "-."))
        text = f"{run.label} ({run.mapping})" if multiple_mappings else run.label
        _legend_once(ax, line, text, seen)
        artists.append(line)
    ax.set_xlabel("path length [m]")
    ax.set_ylabel("coverage")
    ax.set_ylim(0.0, 1.02)
    ax.grid(True, alpha=0.3)
    if artists:
        ax.legend(loc="lower right", fontsize="small")
    return artists


def draw_position_errors_on_axes(ax, runs: list[tuple[CurveRun, PositionErrors]]) -> list:
    """Error of each run's final estimate at its keyframes (colour = mapping) and of raw
    odometry at every step (grey, dashed)."""
    artists, seen = [], set()
    for run, errors in runs:
        if len(errors.t_odom_s):
            (line,) = ax.plot(errors.t_odom_s, errors.odom_error_m, color=ODOMETRY_COLOUR,
                              ls="--", lw=LINE_WIDTH * 0.8, alpha=LINE_ALPHA)
            _legend_once(ax, line, "odometry only", seen)
            artists.append(line)
        if len(errors.t_est_s):
            (line,) = ax.plot(errors.t_est_s, errors.est_error_m, marker=".", ms=3,
                              color=ESTIMATE_COLOURS.get(run.mapping, "tab:red"),
                              lw=LINE_WIDTH, alpha=LINE_ALPHA)
            _legend_once(ax, line, f"{run.mapping} estimate (keyframes)", seen)
            artists.append(line)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [m]")
    ax.grid(True, alpha=0.3)
    if artists:
        ax.legend(loc="upper left", fontsize="small")
    return artists


def _save(path: Path, title: str, draw, *args) -> Path:
    fig, ax = plt.subplots(figsize=FIGURE_SIZE_IN)
    try:
        draw(ax, *args)
        ax.set_title(title)
        fig.tight_layout()
        fig.savefig(path, dpi=FIGURE_DPI)
    finally:
        plt.close(fig)
    return path


def save_coverage_figure(path: Path, world: str, runs: list[CurveRun]) -> Path:
    n_seeds = len({r.seed for r in runs})
    return _save(path, f"{world}: coverage vs path length ({n_seeds} seed{'s' * (n_seeds != 1)})",
                 draw_coverage_on_axes, runs)


def save_ate_figure(path: Path, world: str, runs: list[tuple[CurveRun, PositionErrors]]) -> Path:
    return _save(path, f"{world}: position error over time", draw_position_errors_on_axes, runs)
