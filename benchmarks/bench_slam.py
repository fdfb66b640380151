"""Median ms per keyframe of each SLAM stage on the real CARMEN log; prints a table.

Usage: .venv/bin/python benchmarks/bench_slam.py [LOG] [--max-scans N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from gnt_slam.config import GntSlamConfig
from gnt_slam.eval.log_slam import process_log

DEFAULT_LOG = Path(__file__).resolve().parents[1].parent / "shared/data/mit-csail.clf"
STAGES = ("icp", "isam2", "loop_search", "map_update")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("log", nargs="?", default=str(DEFAULT_LOG))
    ap.add_argument("--max-scans", type=int, default=None)
    args = ap.parse_args()
    t0 = time.perf_counter()
    run = process_log(Path(args.log), GntSlamConfig(), max_scans=args.max_scans, progress=False)
    wall_s = time.perf_counter() - t0
    stats = run["slam"].stats
    print(f"log: {args.log}  scans: {len(run['carmen'].scans)}  keyframes: {stats.keyframes}  "
          f"loops: {stats.loop_closures_accepted}/{stats.loop_closures_rejected} (acc/rej)  "
          f"wall: {wall_s:.1f} s")
    print(f"{'stage':<12} {'median ms':>10} {'p90 ms':>10} {'calls':>7}")
    for stage in STAGES:
        v = np.asarray(stats.timing_ms.get(stage, []))
        if len(v):
            print(f"{stage:<12} {np.median(v):>10.2f} {np.percentile(v, 90):>10.2f} {len(v):>7}")


if __name__ == "__main__":
    main()
