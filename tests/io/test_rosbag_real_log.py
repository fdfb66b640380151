"""The real mit-csail log (Kümmerle et al. 2009, CC-BY) as ROS bags: the first PREFIX_SCANS
scans written as ROS 2 (sqlite3, mcap) and ROS 1 bags, no return as +inf, then `gnt-slam slam
--bag` must give the same result from all three formats (the same float32 data), and meet the
relation-error floor of the log (issue 11) as `gnt-slam slam --log` does on the same scans,
measured on the relations inside that span. The bag's float32 ranges and angles are not the
log's decimals, and the SLAM's result hinges on which closures it finds: at this commit the
CARMEN prefix gives 0.059 m and the bags 0.033 m (an earlier commit 0.078 m for both). So a bag
is held to the floor, not to the CARMEN figure.

The log's odometry is its pose at each scan (FLASER), so a faithful bag has an odometry message
at each scan's stamp: nav_msgs/Odometry in the ROS 2 bags, the same poses as tf only in the ROS 1
bag. (Interpolation between odometry messages is checked exactly on synthetic arcs in
test_rosbag.py; on this prefix the SLAM is too sensitive for a shifted-odometry comparison:
odometry stamped 5 ms before each scan, 17 mm at the log's largest odometry step, moves the
error from 0.078 m to 0.055 m, and to 0.166 m with the bag's float32 ranges.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gnt_slam.io.carmen import read_carmen
from gnt_slam.io.rosbag_writer import BagFormat, write_bag

DATA = Path(__file__).resolve().parents[2].parent / "shared/data"
LOG, RELATIONS = DATA / "mit-csail.clf", DATA / "mit-csail.relations"
pytestmark = [pytest.mark.slow,  # four SLAM runs of 500 scans: ~18 s on one core
              pytest.mark.skipif(not (LOG.exists() and RELATIONS.exists()),
                                 reason=f"real log or relations not found under {DATA}")]
PREFIX_SCANS = 500  # 106 s of the log, 274 relations inside it
FLOOR_M = 0.10  # issue 11's floor on the whole log: better than published scan matching


def _slam(tmp: Path, name: str, *source: str) -> dict:
    """`gnt-slam slam` in a subprocess pinned to one core (gnt_slam/determinism.py): unpinned,
    the SLAM's last bits vary from run to run, and on this log they move the result."""
    out = tmp / name
    env = {k: v for k, v in os.environ.items() if k != "GNT_SLAM_ALL_CORES"}
    cmd = [sys.executable, "-m", "gnt_slam.cli", "slam", *source, "--relations", str(RELATIONS),
           "--out", str(out)]
    subprocess.run(cmd, check=True, env=env, capture_output=True)
    return json.loads((out / "relations.json").read_text())["slam"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bags")
    log = read_carmen(LOG, max_scans=PREFIX_SCANS)
    scans = [s.scan for s in log.scans]
    at_scans = list(zip(log.stamps_s, log.odometry_poses, strict=True))
    results = {"carmen": _slam(tmp, "carmen", "--log", str(LOG), "--max-scans",
                               str(PREFIX_SCANS))}
    bags = {BagFormat.SQLITE3: write_bag(tmp / "ros2_sqlite3", scans, at_scans),
            BagFormat.MCAP: write_bag(tmp / "ros2_mcap", scans, at_scans, BagFormat.MCAP),
            BagFormat.ROS1: write_bag(tmp / "ros1.bag", scans, at_scans, BagFormat.ROS1,
                                      as_tf=True)}
    for fmt, bag in bags.items():
        results[fmt.value] = _slam(tmp, f"out_{fmt.value}", "--bag", str(bag))
    return results


def test_every_bag_format_gives_the_same_run(runs):
    sqlite3, mcap, ros1 = (runs[f.value] for f in (BagFormat.SQLITE3, BagFormat.MCAP,
                                                   BagFormat.ROS1))
    assert sqlite3 == mcap == ros1


@pytest.mark.parametrize("source", ["carmen", BagFormat.SQLITE3.value])
def test_log_and_bag_meet_the_relation_error_floor(runs, source):
    result = runs[source]
    assert result["matched"] == runs["carmen"]["matched"] > 200
    assert result["trans_mean_m"] <= FLOOR_M
