"""Median time per control step of the gap sensor and tracker on a 20,000-point map.

    .venv/bin/python benchmarks/bench_gaps.py

The map is a seeded random floor plan of wall segments sampled every 2.5 cm with 1 cm noise;
the robot moves 0.1 m per step through it, and the map's kd-tree is built once (as between
keyframes in a mission). Prints a table of median and 90th-percentile milliseconds."""

from __future__ import annotations

import time

import numpy as np

from gnt_slam.config import GapConfig
from gnt_slam.gaps.tracker import GapTracker
from gnt_slam.gaps.visibility import GapDetector
from gnt_slam.slam.point_map import PointMap

N_POINTS, N_STEPS, SEED = 20_000, 200, 0


def make_map(rng: np.random.Generator) -> PointMap:
    """Axis-aligned walls in a 20 m x 20 m square, sampled densely until N_POINTS."""
    walls = [((0, 0), (20, 0)), ((20, 0), (20, 20)), ((20, 20), (0, 20)), ((0, 20), (0, 0))]
    for _ in range(40):
        x, y = rng.uniform(1, 19, 2)
        length = rng.uniform(1, 5)
        end = (min(x + length, 20), y) if rng.random() < 0.5 else (x, min(y + length, 20))
        walls.append(((x, y), end))
    seg = np.array([[*a, *b] for a, b in walls], dtype=float)
    lengths = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    which = rng.choice(len(seg), N_POINTS, p=lengths / lengths.sum())
    t = rng.random(N_POINTS)[:, None]
    pts = seg[which, :2] + t * (seg[which, 2:] - seg[which, :2])
    return PointMap(pts + rng.normal(0.0, 0.01, pts.shape))


def main() -> None:
    rng = np.random.default_rng(SEED)
    point_map = make_map(rng)
    _ = point_map.kdtree
    cfg = GapConfig()
    detector, tracker = GapDetector(cfg, 0.2), GapTracker(cfg)
    t_det, t_trk, n_det, n_gaps = [], [], [], []
    for step in range(N_STEPS):
        T = np.array([2.0 + 0.08 * step, 2.0 + 0.07 * step, 0.8])
        t0 = time.perf_counter()
        dets = detector.detect(T, point_map)
        t1 = time.perf_counter()
        tracker.update(step, T, point_map, dets)
        t2 = time.perf_counter()
        t_det.append(1e3 * (t1 - t0))
        t_trk.append(1e3 * (t2 - t1))
        n_det.append(len(dets))
        n_gaps.append(len(tracker.tracks))
    total = np.add(t_det, t_trk)
    print(f"gap sensor + tracker, {len(point_map)} map points, {N_STEPS} steps")
    print(f"detections/step median {np.median(n_det):.0f}, tracks/step {np.median(n_gaps):.0f}")
    print(f"{'stage':<12}{'median ms':>12}{'p90 ms':>10}")
    for name, t in (("detect", t_det), ("track", t_trk), ("total", total)):
        print(f"{name:<12}{np.median(t):>12.2f}{np.percentile(t, 90):>10.2f}")


if __name__ == "__main__":
    main()
