"""Raster floor plans nobody tuned on: generated plans drawn as map_server bitmaps with ragged
walls, tables, shelves and chair legs, to check the floors on data the project has not seen.

Each plan is ``gnt_slam.world.generator.generate_world`` (seed, rooms) rasterised at 5 cm; wall
cells beside the free space grow by a cell at random (a SLAM map's ragged walls), and furniture
is placed where it leaves the robot's reachable space whole (the free cells a body of 0.25 m
radius reaches from the start lose at most 3 %). Outside the building is grey (unknown), as in
a real map. Written as ``synth_<seed>.yaml`` + ``.png`` (map_server, ``start`` added), then run
them as any plan:

    python benchmarks/synth_plans.py --seeds 801-806 --out /tmp/plans
    gnt-slam benchmark --worlds /tmp/plans/synth_801.yaml,... --strategies gnt,frontier --seeds 0
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import ndimage

from gnt_slam.world.generator import generate_world

RESOLUTION_M = 0.05
BODY_RADIUS_M = 0.25  # furniture may not cut off space a body this wide reaches
KEEP_REACHABLE = 0.97  # ... beyond this share
FREE, OCCUPIED, UNKNOWN = 254, 0, 205  # map_server trinary pixels


def _reachable(occupied: np.ndarray, start_rc: tuple[int, int]) -> np.ndarray:
    """Free cells a body of BODY_RADIUS_M can reach from the start (its centre's cells)."""
    body = ndimage.distance_transform_edt(~occupied) * RESOLUTION_M > BODY_RADIUS_M
    labels, _ = ndimage.label(body)
    return labels == labels[start_rc] if labels[start_rc] else np.zeros_like(body)


def synth_plan(seed: int, n_rooms: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(occupied (H, W), building (H, W): inside the walls, origin_xy, start_xy)."""
    rng = np.random.default_rng(1000 + seed)
    world = generate_world(seed, n_rooms=n_rooms, loops=max(1, n_rooms // 5),
                           min_room_m=2.0, max_room_m=6.0)
    walls, origin = world.occupancy_raster(RESOLUTION_M)
    free = ~walls
    start = world.start[:2]
    start_rc = tuple(((start - origin) / RESOLUTION_M).astype(int)[::-1])
    beside = ndimage.binary_dilation(walls) & free
    occupied = walls | (beside & (rng.random(walls.shape) < 0.35))  # ragged walls
    n_reach = _reachable(occupied, start_rc).sum()
    clearance_m = ndimage.distance_transform_edt(~occupied) * RESOLUTION_M
    h, w = occupied.shape
    y_m, x_m = (np.mgrid[0:h, 0:w] + 0.5) * RESOLUTION_M
    x_m, y_m = x_m + origin[0], y_m + origin[1]
    for _ in range(int(free.sum() * RESOLUTION_M**2 / 1.5)):
        r, c = rng.integers(0, h), rng.integers(0, w)
        px, py = x_m[r, c], y_m[r, c]
        if clearance_m[r, c] < 0.75 or np.hypot(px - start[0], py - start[1]) < 1.5:
            continue
        if rng.random() < 0.55:  # a table or a shelf
            hx, hy = rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.5)
            if rng.random() < 0.5:
                hx, hy = hy, hx
            piece = (np.abs(x_m - px) <= hx) & (np.abs(y_m - py) <= hy)
        else:  # a chair's four legs
            piece = np.zeros_like(occupied)
            for dx in (-0.2, 0.2):
                for dy in (-0.2, 0.2):
                    piece |= np.hypot(x_m - px - dx, y_m - py - dy) <= 0.04
        trial = occupied | piece
        if _reachable(trial, start_rc).sum() >= KEEP_REACHABLE * n_reach:
            occupied = trial
    return occupied, ndimage.binary_dilation(free, iterations=6), origin, start


def write_plan(path: Path, occupied: np.ndarray, building: np.ndarray, origin: np.ndarray,
               start: np.ndarray) -> None:
    image = np.where(occupied, OCCUPIED, FREE).astype(np.uint8)
    image[occupied & ~building] = UNKNOWN
    Image.fromarray(np.flipud(image)).save(path.with_suffix(".png"))  # row 0 at the top
    path.with_suffix(".yaml").write_text(
        f"image: {path.stem}.png\nresolution: {RESOLUTION_M}\n"
        f"origin: [{origin[0]:.3f}, {origin[1]:.3f}, 0.0]\nnegate: 0\n"
        f"occupied_thresh: 0.65\nfree_thresh: 0.196\n"
        f"start: [{start[0]:.3f}, {start[1]:.3f}, 0.0]\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="801-806", help="plan seeds, A-B or a comma list")
    ap.add_argument("--out", type=Path, default=Path("synth_plans"))
    args = ap.parse_args()
    if "-" in args.seeds:
        a, b = (int(x) for x in args.seeds.split("-"))
        seeds = list(range(a, b + 1))
    else:
        seeds = [int(x) for x in args.seeds.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    for k, seed in enumerate(seeds):
        n_rooms = 9 + 3 * (k % 6)  # 9 to 24 rooms
        occupied, building, origin, start = synth_plan(seed, n_rooms)
        path = args.out / f"synth_{seed}.yaml"
        write_plan(path, occupied, building, origin, start)
        h, w = occupied.shape
        print(f"{path}: {w * RESOLUTION_M:.1f} x {h * RESOLUTION_M:.1f} m, {n_rooms} rooms")


if __name__ == "__main__":
    main()
