"""Drawing a ground-truth world on a matplotlib Axes (Agg), and a PNG wrapper."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely

from gnt_slam.world.model import World

FREE_COLOUR = "#e8f1fa"
WALL_COLOUR = "black"
START_COLOUR = "tab:red"
WALL_WIDTH = 1.2
ARROW_LENGTH_M = 0.8


def draw_world(ax, world: World, show_start: bool = True) -> list:
    """Free space filled, wall segments drawn, start pose as an arrow; returns the artists."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    artists = []
    for poly in shapely.get_parts(world.free_region):
        rings = [poly.exterior, *poly.interiors]
        verts = np.vstack([np.asarray(r.coords) for r in rings])
        codes = np.concatenate([
            [MplPath.MOVETO] + [MplPath.LINETO] * (len(r.coords) - 2) + [MplPath.CLOSEPOLY]
            for r in rings
        ])
        artists.append(ax.add_patch(PathPatch(MplPath(verts, codes), fc=FREE_COLOUR, lw=0)))
    segs = world.segments_xy.reshape(-1, 2, 2)
    artists.append(ax.add_collection(LineCollection(segs, colors=WALL_COLOUR, lw=WALL_WIDTH)))
    if show_start:
        x, y, th = world.start
        artists.append(ax.arrow(x, y, ARROW_LENGTH_M * np.cos(th), ARROW_LENGTH_M * np.sin(th),
                                width=0.08, color=START_COLOUR, length_includes_head=True))
    xmin, ymin, xmax, ymax = world.bounds
    ax.set_xlim(xmin - 0.5, xmax + 0.5)
    ax.set_ylim(ymin - 0.5, ymax + 0.5)
    ax.set_aspect("equal")
    return artists


def save_world_png(world: World, path: Path, dpi: int = 110) -> Path:
    from matplotlib.figure import Figure

    width_m, height_m = world.size_m
    scale = 9.0 / max(width_m, height_m)
    fig = Figure(figsize=(max(3.0, width_m * scale) + 0.6, max(3.0, height_m * scale) + 0.8))
    ax = fig.add_subplot()
    draw_world(ax, world)
    ax.set_title(f"{world.name}: {width_m:.1f} x {height_m:.1f} m")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return Path(path)
