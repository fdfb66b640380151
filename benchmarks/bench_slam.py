"""Per-stage SLAM timing (mean and p95 ms per keyframe) on a real CARMEN log, the wall time
against the log's own duration, and the relation error when a relations file is given.

Usage: .venv/bin/python benchmarks/bench_slam.py [LOG] [--relations FILE] [--max-scans N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from gnt_slam.determinism import pin_to_one_core

pin_to_one_core()  # before GTSAM and open3d load, so the run repeats bit for bit (as the CLI)

from gnt_slam.config import GntSlamConfig  # noqa: E402
from gnt_slam.eval.log_slam import process_log  # noqa: E402

DEFAULT_LOG = Path(__file__).resolve().parents[1].parent / "shared/data/mit-csail.clf"
STAGES = ("icp", "icp_retry", "isam2", "loop_search", "map_update")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("log", nargs="?", default=str(DEFAULT_LOG))
    ap.add_argument("--relations", default=None)
    ap.add_argument("--max-scans", type=int, default=None)
    args = ap.parse_args()
    t0 = time.perf_counter()
    run = process_log(Path(args.log), GntSlamConfig(), max_scans=args.max_scans, progress=False)
    wall_s = time.perf_counter() - t0
    stats = run["slam"].stats
    duration_s = float(np.ptp(run["stamps_s"]))
    print(f"log: {args.log}  scans: {len(run['log'].scans)}  keyframes: {stats.keyframes}  "
          f"loops: {stats.loop_closures_accepted}  wall: {wall_s:.1f} s  "
          f"log duration: {duration_s:.0f} s  speed: {duration_s / wall_s:.1f}x real time")
    print(f"{'stage':<12} {'mean ms':>9} {'p95 ms':>9} {'max ms':>9} {'calls':>7}")
    for stage in STAGES:
        v = np.asarray(stats.timing_ms.get(stage, []))
        if len(v):
            print(f"{stage:<12} {v.mean():>9.2f} {np.percentile(v, 95):>9.2f} {v.max():>9.1f} "
                  f"{len(v):>7}")
    if args.relations:
        from gnt_slam.eval.relations import read_relations, relation_errors

        s = relation_errors(run["stamps_s"], run["est_poses"],
                            read_relations(args.relations)).summary()
        print(f"relations: {s['matched']} matched, trans {s['trans_mean_m']:.3f} "
              f"+- {s['trans_std_m']:.3f} m, rot {s['rot_mean_deg']:.2f} deg; short "
              f"{s['short_span']['trans_mean_m']:.3f} m, long "
              f"{s['long_span'].get('trans_mean_m', float('nan')):.3f} m")


if __name__ == "__main__":
    main()
