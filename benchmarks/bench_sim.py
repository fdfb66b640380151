"""Simulator speed: median ms per laser scan (181/361/721 beams) and per coverage update,
on every built-in world. Prints a table; asserts nothing (speed is not a test).

    .venv/bin/python benchmarks/bench_sim.py [--repeats N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gnt_slam.config import LaserConfig
from gnt_slam.eval.coverage import CoverageTracker
from gnt_slam.sim.laser import Laser
from gnt_slam.world import load_world
from gnt_slam.world.registry import builtin_world_paths

BEAMS = (181, 361, 721)


def free_poses(world, n, rng):
    """n random free poses (0.3 m clearance) by rejection sampling."""
    xmin, ymin, xmax, ymax = world.bounds
    poses = []
    while len(poses) < n:
        xy = rng.uniform([xmin, ymin], [xmax, ymax], size=(4 * n, 2))
        ok = xy[world.is_free(xy, 0.3)]
        poses.extend(np.column_stack([ok, rng.uniform(-np.pi, np.pi, len(ok))]))
    return np.array(poses[:n])


def median_ms(fn, poses):
    times = []
    for T in poses:
        t0 = time.perf_counter()
        fn(T)
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    header = "world            segments " + " ".join(f"{b:>4d}-beam" for b in BEAMS)
    print(header + "  coverage-update  (median ms)")
    for path in builtin_world_paths():
        world = load_world(path)
        poses = free_poses(world, args.repeats, rng)
        cols = []
        for n_beams in BEAMS:
            laser = Laser(world, LaserConfig(n_beams=n_beams), np.random.default_rng(1))
            cols.append(median_ms(laser.scan, poses))
        tracker = CoverageTracker(world, LaserConfig())
        cov_ms = median_ms(tracker.update, poses[: min(60, len(poses))])
        print(f"{world.name:16s} {len(world.segments_xy):8d} "
              + " ".join(f"{c:9.3f}" for c in cols) + f"  {cov_ms:15.3f}")


if __name__ == "__main__":
    main()
