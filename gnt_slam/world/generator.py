"""Seeded random floor plans: rooms on a grid, thin walls, doors along a spanning tree (+ loops).

A plan picks ``n_rooms`` cells of a grid of random column widths and row heights by random
growth (so the building is one connected polyomino), joins them by doors along a random spanning
tree of their adjacency (always connected) and opens ``loops`` extra doors (cycles). Narrow
columns or rows (< 2 m) make corridor-like rooms. Walls are thin rectangles with door gaps, so
the result is an ordinary polygon-world document validated by the same loader as YAML files.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import box

from gnt_slam.errors import WorldError
from gnt_slam.world.loader import world_from_dict
from gnt_slam.world.model import World

WALL_THICKNESS_M = 0.15
DOOR_WIDTH_M = 1.0
DOOR_MARGIN_M = 0.25  # door edge to room corner


def _ring(polygon) -> list[list[float]]:
    return [[round(float(x), 4), round(float(y), 4)] for x, y in polygon.exterior.coords]


def wall_with_doors(a, b, doors, thickness_m=WALL_THICKNESS_M) -> list:
    """Rectangles of an axis-aligned wall from a to b, minus door intervals along it.

    The wall is extended by half a thickness at both ends so that walls meeting at a corner
    leave no pinhole.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    horizontal = abs(b[1] - a[1]) < 1e-9
    axis = 0 if horizontal else 1
    lo, hi = sorted((a[axis], b[axis]))
    cuts = [lo - thickness_m / 2] + [v for d in sorted(doors) for v in d] + [hi + thickness_m / 2]
    half = thickness_m / 2
    pieces = []
    for s, e in zip(cuts[::2], cuts[1::2], strict=True):
        if e - s <= 1e-9:
            continue
        if horizontal:
            pieces.append(box(s, a[1] - half, e, a[1] + half))
        else:
            pieces.append(box(a[0] - half, s, a[0] + half, e))
    return pieces


def grid_plan(
    col_widths, row_heights, cells, doors, rng, start_cell=None,
    door_width_m: float | None = DOOR_WIDTH_M,
) -> dict:
    """World document for rooms on a grid.

    cells: set of (row, col) rooms; doors: set of frozenset({cell_a, cell_b}) of adjacent rooms;
    door_width_m=None removes the whole wall between door-joined cells (maze corridors).
    """
    xs = np.concatenate([[0.0], np.cumsum(col_widths)])
    ys = np.concatenate([[0.0], np.cumsum(row_heights)])
    rects = [box(xs[c], ys[r], xs[c + 1], ys[r + 1]) for r, c in cells]
    building = shapely.union_all(rects)
    obstacles = [_ring(shapely.Polygon(h)) for h in building.interiors]
    for r, c in sorted(cells):
        for dr, dc in ((0, 1), (1, 0)):  # each shared wall once: to the right and above
            other = (r + dr, c + dc)
            if other not in cells:
                continue
            if dc:  # vertical wall at x = xs[c + 1]
                a, b = (xs[c + 1], ys[r]), (xs[c + 1], ys[r + 1])
            else:  # horizontal wall at y = ys[r + 1]
                a, b = (xs[c], ys[r + 1]), (xs[c + 1], ys[r + 1])
            gaps = []
            if frozenset({(r, c), other}) in doors and door_width_m is None:
                continue  # fully open: no wall between the two cells
            if frozenset({(r, c), other}) in doors:
                axis = 1 if dc else 0
                lo, hi = sorted((a[axis], b[axis]))
                s = rng.uniform(lo + DOOR_MARGIN_M, hi - DOOR_MARGIN_M - door_width_m)
                gaps.append((s, s + door_width_m))
            obstacles.extend(_ring(p) for p in wall_with_doors(a, b, gaps))
    r0, c0 = start_cell if start_cell is not None else min(cells)
    start = [float(0.5 * (xs[c0] + xs[c0 + 1])), float(0.5 * (ys[r0] + ys[r0 + 1])), 0.0]
    return {"boundary": _ring(building), "obstacles": obstacles, "start": start}


def grow_cells(n_rooms: int, n_rows: int, n_cols: int, rng) -> set:
    """A connected set of n_rooms grid cells grown at random from the bottom-left cell."""
    cells = {(0, 0)}
    while len(cells) < n_rooms:
        frontier = sorted({
            (r + dr, c + dc) for r, c in cells for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
            if 0 <= r + dr < n_rows and 0 <= c + dc < n_cols and (r + dr, c + dc) not in cells
        })
        cells.add(frontier[rng.integers(len(frontier))])
    return cells


def spanning_doors(cells: set, loops: int, rng) -> set:
    """Doors along a random spanning tree of the room adjacency (randomised DFS) + loops."""
    adjacency = sorted(
        frozenset({a, (a[0] + d[0], a[1] + d[1])}) for a in cells for d in ((0, 1), (1, 0))
        if (a[0] + d[0], a[1] + d[1]) in cells
    )
    start = min(cells)
    seen, stack, doors = {start}, [start], set()
    while stack:
        r, c = stack[-1]
        options = [(r + dr, c + dc) for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
                   if (r + dr, c + dc) in cells and (r + dr, c + dc) not in seen]
        if not options:
            stack.pop()
            continue
        nxt = options[rng.integers(len(options))]
        doors.add(frozenset({(r, c), nxt}))
        seen.add(nxt)
        stack.append(nxt)
    spare = [e for e in adjacency if e not in doors]
    for k in rng.permutation(len(spare))[:loops]:
        doors.add(spare[k])
    return doors


def generate_world(
    seed: int, n_rooms: int = 6, loops: int = 1, min_room_m: float = 1.6, max_room_m: float = 5.0
) -> World:
    """A random connected floor plan with a free start (deterministic in ``seed``)."""
    min_wall_m = DOOR_WIDTH_M + 2 * DOOR_MARGIN_M
    if n_rooms < 1 or loops < 0 or not min_wall_m <= min_room_m <= max_room_m:
        raise WorldError(
            f"generate_world: need n_rooms >= 1, loops >= 0 and "
            f"{min_wall_m} <= min_room_m <= max_room_m (got {n_rooms}, {loops}, {min_room_m})"
        )
    rng = np.random.default_rng(seed)
    n_cols = int(np.ceil(np.sqrt(n_rooms))) + 1
    n_rows = int(np.ceil(n_rooms / (n_cols - 1))) + 1
    col_widths = rng.uniform(min_room_m, max_room_m, n_cols)
    row_heights = rng.uniform(min_room_m, max_room_m, n_rows)
    cells = grow_cells(n_rooms, n_rows, n_cols, rng)
    doors = spanning_doors(cells, loops, rng)
    doc = grid_plan(col_widths, row_heights, cells, doors, rng)
    doc["description"] = f"generated: seed {seed}, {n_rooms} rooms, {loops} extra doors"
    return world_from_dict(doc, None, name=f"generated_{seed}")
