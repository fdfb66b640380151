"""End to end through the CLI: `gnt-slam explore` on a small world writes a complete run folder."""

import json
from pathlib import Path

import gtsam
import numpy as np
import open3d as o3d
import pytest
import shapely
import yaml

from gnt_slam.cli import main
from gnt_slam.explore import mission as mission_module
from gnt_slam.explore.run import run_explore
from gnt_slam.io.tum import read_tum

METRIC_TYPES = {
    "world": str, "strategy": str, "mapping": str, "seed": int, "terminated": str,
    "steps": int, "sim_time_s": float, "wall_time_s": float, "path_length_m": float,
    "coverage": float, "coverage_curve": list, "collisions": int, "ate_rmse_m": float,
    "ate_rmse_odom_m": float, "loop_closures": int, "keyframes": int, "gnt_nodes": int,
    "gap_events": dict, "timing_ms": dict,
}
WORLDS = Path(__file__).resolve().parents[2] / "worlds"
FILES = [
    "config.yaml", "metrics.json", "trajectory_gt.tum", "trajectory_est.tum",
    "trajectory_odom.tum", "pose_graph.g2o", "map.ply", "map.pgm", "map.yaml",
    "gnt_events.jsonl", "gnt_final.json", "figures/final.png", "figures/coverage.png",
    "exploration.gif",
]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "pc"
    code = main([
        "explore", "--world", "paper_corridor", "--strategy", "gnt", "--mapping", "slam",
        "--seed", "1", "--max-steps", "150", "--out", str(out), "--gif",
    ])
    assert code == 0
    return out


def test_every_file_is_present(run_dir):
    missing = [f for f in FILES if not (run_dir / f).is_file()]
    assert not missing
    assert not list(run_dir.parent.glob(".pc.tmp-*")), "temporary folder left behind"


def test_metrics_keys_and_types(run_dir):
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key, kind in METRIC_TYPES.items():
        assert isinstance(metrics[key], kind), key
    assert metrics["terminated"] in ("complete", "max_steps", "stuck")
    assert metrics["steps"] <= 150 and metrics["seed"] == 1
    stages = {"sim", "eval", "slam", "gaps", "gnt", "planning", "record", "step"}
    assert set(metrics["timing_ms"]) == stages
    for stats in metrics["timing_ms"].values():
        assert set(stats) == {"mean", "median", "p95"}
        assert 0.0 <= stats["median"] <= stats["p95"]
    step = metrics["timing_ms"]["step"]
    parts = sum(metrics["timing_ms"][s]["mean"] for s in stages - {"step"})
    assert step["mean"] == pytest.approx(parts, rel=0.01, abs=0.01)  # stages sum to the step
    assert metrics["step_time_ms"] == step
    assert metrics["real_time_factor"] == pytest.approx(
        metrics["sim_time_s"] / metrics["wall_time_s"], rel=0.02)
    assert metrics["peak_rss_mib"] > 50.0
    assert metrics["path_length_to_95_m"] is None or metrics["path_length_to_95_m"] > 0
    assert 0.0 < metrics["coverage"] <= 1.0


def test_files_parse(run_dir):
    t_gt, poses_gt = read_tum(run_dir / "trajectory_gt.tum")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert len(t_gt) == metrics["steps"] and np.all(np.diff(t_gt) > 0)
    rows = np.loadtxt(run_dir / "trajectory_est.tum")
    assert rows.shape == (metrics["keyframes"], 8)
    assert np.allclose(rows[:, 3], 0.0)  # z = 0
    assert np.allclose(np.linalg.norm(rows[:, 4:], axis=1), 1.0)  # unit quaternions
    graph, initial = gtsam.readG2o(str(run_dir / "pose_graph.g2o"), False)
    assert initial.size() == metrics["keyframes"]
    assert graph.size() >= metrics["keyframes"] - 1
    cloud = o3d.io.read_point_cloud(str(run_dir / "map.ply"))
    assert len(cloud.points) > 100
    meta = yaml.safe_load((run_dir / "map.yaml").read_text())
    assert meta["image"] == "map.pgm" and meta["resolution"] > 0
    events = [json.loads(line) for line in (run_dir / "gnt_events.jsonl").read_text().splitlines()]
    assert events and all("step" in e and "kind" in e for e in events)
    tree = json.loads((run_dir / "gnt_final.json").read_text())
    assert "nodes" in tree and any(n["id"] == "root" for n in tree["nodes"])
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert config["seed"] == 1 and config["explore"]["max_steps"] == 150


def visibility_fan_xy(walls, x_m: float, y_m: float, theta_rad: float, fov_rad: float,
                      max_range_m: float, n_rays: int = 1441) -> np.ndarray:
    """The polygon the laser sees from a pose, by GEOS (shapely), not by gnt_slam's raycaster:
    each ray is a segment of max range; its range is the distance to its nearest intersection
    with the walls. A fan of less than a full circle has the pose as a vertex."""
    bearings = theta_rad + np.linspace(-fov_rad / 2, fov_rad / 2, n_rays)
    ends = np.column_stack([x_m + max_range_m * np.cos(bearings),
                            y_m + max_range_m * np.sin(bearings)])
    rays = shapely.linestrings(np.stack([np.tile([x_m, y_m], (n_rays, 1)), ends], axis=1))
    hits = shapely.intersection(rays, walls)
    ranges = np.where(shapely.is_empty(hits), max_range_m,
                      shapely.distance(shapely.Point(x_m, y_m), hits))
    fan = np.column_stack([x_m + ranges * np.cos(bearings), y_m + ranges * np.sin(bearings)])
    return np.vstack([[x_m, y_m], fan])


def test_coverage_matches_an_independent_polygon_computation(run_dir):
    """metrics.json's coverage against the area of the union of the laser's visibility
    polygons from the recorded true poses (GEOS rays, exact areas; the world read from its
    YAML by hand), over the free area; free cells are those no wall touches: the free polygon
    shrunk by one 0.05 m cell."""
    metrics = json.loads((run_dir / "metrics.json").read_text())
    laser = yaml.safe_load((run_dir / "config.yaml").read_text())["sim"]["laser"]
    doc = yaml.safe_load((WORLDS / "paper_corridor.yaml").read_text())
    room = shapely.Polygon(doc["boundary"])
    free = room.buffer(-0.05, join_style="mitre")
    assert not doc["obstacles"] and free.geom_type == "Polygon"  # one reachable component
    rows = np.loadtxt(run_dir / "trajectory_gt.tum")  # t x y z qx qy qz qw
    yaw = 2.0 * np.arctan2(rows[:, 6], rows[:, 7])
    fans = [shapely.Polygon(visibility_fan_xy(room.boundary, x, y, th, laser["fov_rad"],
                                              laser["max_range_m"]))
            for x, y, th in zip(rows[:, 1], rows[:, 2], yaw, strict=True)]
    seen = shapely.union_all([f.buffer(0) for f in fans]) & free
    expected = seen.area / free.area
    assert 0.2 < expected < 1.0
    assert metrics["coverage"] == pytest.approx(expected, abs=0.005)


def test_ate_matches_a_recomputation_from_the_tum_files(run_dir):
    """ATE (SLAM and odometry) recomputed with plain numpy from the written TUM files: each
    keyframe stamp of trajectory_est.tum matched to the same stamp of trajectory_gt.tum and
    trajectory_odom.tum. Finite, non-zero (odometry is noisy) and equal to metrics.json."""
    metrics = json.loads((run_dir / "metrics.json").read_text())
    gt, odom, est = (np.loadtxt(run_dir / f"trajectory_{n}.tum") for n in ("gt", "odom", "est"))
    idx = np.array([np.argmin(np.abs(gt[:, 0] - t)) for t in est[:, 0]])
    assert np.allclose(gt[idx, 0], est[:, 0], atol=1e-6)  # keyframes are steps
    assert np.allclose(odom[:, 0], gt[:, 0])

    def rmse(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum((a[:, 1:3] - b[:, 1:3]) ** 2, axis=1))))

    ate_slam, ate_odom = rmse(est, gt[idx]), rmse(odom[idx], gt[idx])
    assert 0.0 < ate_slam < 0.5 and 0.0 < ate_odom < 2.0
    assert metrics["ate_rmse_m"] == pytest.approx(ate_slam, abs=2e-4)
    assert metrics["ate_rmse_odom_m"] == pytest.approx(ate_odom, abs=2e-4)


def test_bad_world_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("boundary: [[0, 0], [4, 0], [4, 4]]\n")  # open ring
    code = main(["explore", "--world", str(bad), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "bad.yaml" in err[0]
    assert not (tmp_path / "run").exists()


def test_bad_config_is_one_line_and_exit_2(tmp_path, capsys):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("sim:\n  laser:\n    max_range_m: -1\n")
    code = main(["explore", "--world", "paper_corridor", "--config", str(cfg)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "cfg.yaml" in err[0] and "max_range_m" in err[0]


def test_interrupted_run_still_writes_its_folder(tmp_path, monkeypatch):
    real_step = mission_module.Mission.step

    def step(self):
        if self.state.step == 40:
            raise KeyboardInterrupt
        return real_step(self)

    monkeypatch.setattr(mission_module.Mission, "step", step)
    metrics = run_explore("paper_corridor", out_dir=tmp_path / "run", max_steps=100)
    assert metrics["terminated"] == "interrupted" and metrics["steps"] == 40
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert saved["terminated"] == "interrupted"


@pytest.mark.slow
def test_same_seed_gives_the_same_run(tmp_path):
    """Pinned to one core (gnt_slam/determinism.py), two CLI runs with one seed are identical
    to the last digit: the SLAM estimate, hence every decision, repeats."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "GNT_SLAM_ALL_CORES"}
    for name in ("a", "b"):
        cmd = [sys.executable, "-m", "gnt_slam.cli", "explore", "--world", "paper_corridor",
               "--seed", "3", "--max-steps", "200", "--out", str(tmp_path / name)]
        subprocess.run(cmd, check=True, env=env, capture_output=True)
    for f in ("trajectory_gt.tum", "trajectory_est.tum", "pose_graph.g2o"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f


def test_path_budget_and_return_home(tmp_path):
    """--max-path-m stops the run by its own odometry ("budget"); --return-home then drives
    back to the start, counted apart from the exploration path."""
    metrics = run_explore(world="rooms", strategy="frontier", seed=0, out_dir=tmp_path / "r",
                          max_steps=800, max_path_m=6.0, return_home=True)
    assert metrics["terminated"] == "budget"
    explore_m = metrics["path_length_m"] - metrics["return_home_path_m"]
    assert 5.0 < explore_m < 7.5  # odometry and the true path differ by a few per cent
    assert metrics["returned_home"] and metrics["return_home_path_m"] > 1.0
    _, gt = read_tum(tmp_path / "r" / "trajectory_gt.tum")
    end_xy, start_xy = gt[-1, :2], gt[0, :2]
    assert np.hypot(*(end_xy - start_xy)) < 0.6  # back at the start (goal tolerance + SLAM)


def test_the_step_cap_scales_with_the_building_unless_set():
    """No cap set: the larger of min_steps and steps_per_m2 x the free area (a 51 x 58 m plan
    gets more steps than a small flat); a cap set by the user is kept as it is."""
    from gnt_slam.config import ExploreConfig
    from gnt_slam.explore.run import step_cap

    auto = ExploreConfig()
    assert step_cap(auto, 100.0) == auto.min_steps
    assert step_cap(auto, 1138.0) == int(np.ceil(auto.steps_per_m2 * 1138.0)) > auto.min_steps
    assert step_cap(ExploreConfig(max_steps=150), 1138.0) == 150
