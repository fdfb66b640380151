"""The success paths of `gnt-slam slam` and `gnt-slam benchmark` through the CLI entry point:
a synthetic CARMEN log whose true trajectory is known, and a one-run benchmark; the output
files are read back and their values checked against independent recomputations."""

from __future__ import annotations

import csv
import json

import numpy as np
import open3d as o3d
import pytest
import yaml

from gnt_slam.cli import main
from gnt_slam.config import GntSlamConfig
from gnt_slam.geometry import wrap_angle
from gnt_slam.sim import Simulator
from gnt_slam.world import load_world

N_SCANS = 120
DRIVE_XY = [(5.0, 0.8), (9.0, 0.8), (9.0, 1.0)]  # east along the paper corridor's first leg


def write_synthetic_carmen(path, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """FLASER lines from the simulator driving east in paper_corridor: the true pose in the
    'x y theta' fields, the noisy odometry in 'odom_x odom_y odom_theta'; returns the stamps
    and the true poses."""
    config = GntSlamConfig()
    sim = Simulator(load_world("paper_corridor"), config.sim, seed=seed)
    obs, goal = sim.reset(), 0
    lines = [f"PARAM robot_front_laser_max {config.sim.laser.max_range_m}"]
    stamps, true_poses = [], []
    for k in range(N_SCANS):
        t_s = 100.0 + k * config.sim.dt_s
        ranges = " ".join(f"{r:.3f}" for r in obs.scan.ranges_m)
        x, y, th = obs.T_world_robot
        ox, oy, oth = obs.T_odom_robot
        lines.append(f"FLASER {len(obs.scan.ranges_m)} {ranges} {x:.6f} {y:.6f} {th:.6f} "
                     f"{ox:.6f} {oy:.6f} {oth:.6f} {t_s:.6f} sim {t_s:.6f}")
        stamps.append(t_s)
        true_poses.append(obs.T_world_robot.copy())
        if np.hypot(*(obs.T_world_robot[:2] - DRIVE_XY[goal])) < 0.3:
            goal = min(goal + 1, len(DRIVE_XY) - 1)
        err = wrap_angle(np.arctan2(DRIVE_XY[goal][1] - y, DRIVE_XY[goal][0] - x) - th)
        obs = sim.step(0.4 if abs(err) < 0.3 else 0.05, 2.0 * float(err))
    path.write_text("\n".join(lines) + "\n")
    return np.array(stamps), np.array(true_poses)


def test_slam_on_a_synthetic_log_writes_its_folder_and_tracks_the_truth(tmp_path, capsys):
    log = tmp_path / "sim.clf"
    stamps, true_poses = write_synthetic_carmen(log)
    out = tmp_path / "slam"
    assert main(["slam", "--log", str(log), "--out", str(out)]) == 0
    assert f"{N_SCANS} scans" in capsys.readouterr().out
    for name in ("metrics.json", "trajectory_est.tum", "trajectory_odom.tum", "pose_graph.g2o",
                 "map.ply", "map.pgm", "map.yaml", "config.yaml", "figures/map.png"):
        assert (out / name).is_file(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scans"] == N_SCANS and metrics["keyframes"] >= 5
    est, odom = np.loadtxt(out / "trajectory_est.tum"), np.loadtxt(out / "trajectory_odom.tum")
    np.testing.assert_allclose(est[:, 0], stamps, atol=1e-6)

    def ate_m(rows: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum((rows[:, 1:3] - true_poses[:, :2]) ** 2, axis=1))))

    assert ate_m(odom) > 0.0 and ate_m(est) < 0.1  # both start at the true start
    # the map's points lie on the true walls (y = 0 and y = 1.6 along this leg, the jambs)
    points = np.asarray(o3d.io.read_point_cloud(str(out / "map.ply")).points)
    assert len(points) > 100 and np.allclose(points[:, 2], 0.0)
    clearance = load_world("paper_corridor").clearance(points[:, :2])
    assert np.quantile(clearance, 0.95) < 0.1
    meta = yaml.safe_load((out / "map.yaml").read_text())
    assert meta["image"] == "map.pgm" and meta["resolution"] > 0


@pytest.mark.slow
def test_benchmark_of_one_run_writes_results_that_match_its_run_folder(tmp_path, capsys):
    out = tmp_path / "bench"
    code = main(["benchmark", "--worlds", "paper_corridor", "--strategies", "frontier",
                 "--seeds", "0", "--max-steps", "40", "--workers", "1", "--out", str(out)])
    assert code == 0 and f"summary: {out / 'summary.md'}" in capsys.readouterr().out
    with (out / "results.csv").open() as f:
        (row,) = list(csv.DictReader(f))
    assert (row["world"], row["strategy"], row["mapping"]) == ("paper_corridor", "frontier",
                                                               "slam")
    (metrics_path,) = (out / "runs").glob("*/*/*/*/metrics.json")
    metrics = json.loads(metrics_path.read_text())
    assert metrics["steps"] == int(row["steps"]) == 40 and row["terminated"] == "max_steps"
    assert float(row["coverage"]) == pytest.approx(metrics["coverage"])
    assert float(row["ate_rmse_m"]) == pytest.approx(metrics["ate_rmse_m"])
    assert 0.05 < metrics["coverage"] < 1.0 and np.isfinite(metrics["ate_rmse_m"])
    assert "## paper_corridor" in (out / "summary.md").read_text()
    assert json.loads((out / "benchmark.json").read_text())["executed"] == 1
