"""SLAM on a real CARMEN log: the library function behind ``gnt-slam slam --log FILE --out DIR``.

Writes, atomically (a temporary sibling folder renamed into place):
trajectory_est.tum / trajectory_odom.tum (one row per laser scan, stamped with the log's
ipc_timestamp), pose_graph.g2o, map.ply, map.pgm + map.yaml, metrics.json, config.yaml and
figures/map.png (odometry map and SLAM map side by side, plus the pose graph); with a
relations file also relations.json (the Kümmerle et al. 2009 metric of the SLAM trajectory and of
odometry alone, gnt_slam/eval/relations.py) and figures/relations.png (error along the log).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from gnt_slam.config import GntSlamConfig, load_config, save_config
from gnt_slam.eval.relations import RelationErrors, read_relations, relation_errors
from gnt_slam.io.carmen import LaserLayout, read_carmen
from gnt_slam.io.g2o import write_g2o
from gnt_slam.io.map_server import write_map_server
from gnt_slam.io.ply import write_ply
from gnt_slam.io.run_folder import atomic_folder, write_json
from gnt_slam.io.tum import write_tum
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.slam.mappers import KeyframeMapperBase, OdometryMapper
from gnt_slam.slam.slam_mapper import SlamMapper
from gnt_slam.viz.slam import save_map_comparison, save_relation_errors

log = logging.getLogger(__name__)


def per_scan_poses(mapper: KeyframeMapperBase, odom_poses: np.ndarray,
                   kf_of_scan: np.ndarray) -> np.ndarray:
    """Final pose of every scan: its latest keyframe's estimate composed with the odometry
    increment since that keyframe, T_map_s = T_map_k (T_odom_k^-1 T_odom_s) (vectorised)."""
    kf_map = np.array([k.T_map_robot for k in mapper.keyframes])[kf_of_scan]
    kf_odom = np.array([k.T_odom_robot for k in mapper.keyframes])[kf_of_scan]
    c, s = np.cos(kf_odom[:, 2]), np.sin(kf_odom[:, 2])
    dx, dy = odom_poses[:, 0] - kf_odom[:, 0], odom_poses[:, 1] - kf_odom[:, 1]
    inc = np.column_stack([c * dx + s * dy, -s * dx + c * dy, odom_poses[:, 2] - kf_odom[:, 2]])
    c, s = np.cos(kf_map[:, 2]), np.sin(kf_map[:, 2])
    x = kf_map[:, 0] + c * inc[:, 0] - s * inc[:, 1]
    y = kf_map[:, 1] + s * inc[:, 0] + c * inc[:, 1]
    theta = np.arctan2(np.sin(kf_map[:, 2] + inc[:, 2]), np.cos(kf_map[:, 2] + inc[:, 2]))
    return np.column_stack([x, y, theta])


def process_log(log_path: Path, config: GntSlamConfig, max_scans: int | None = None,
                progress: bool = True, layout: LaserLayout | None = None) -> dict:
    """Run the SLAM and the odometry-only mapper over a log; returns the run's products."""
    carmen = read_carmen(log_path, layout, max_scans=max_scans)
    max_range_m = carmen.scans[0].scan.max_range_m
    slam_cfg = config.slam
    slam = SlamMapper(slam_cfg, max_range_m)
    odom = OdometryMapper(slam_cfg, max_range_m)
    kf_of_scan = np.zeros(len(carmen.scans), dtype=int)
    for n, item in enumerate(tqdm(carmen.scans, desc=f"slam {Path(log_path).name}",
                                  unit="scan", disable=not progress)):
        slam.update(item.scan, item.T_odom_robot)
        odom.update(item.scan, item.T_odom_robot)
        kf_of_scan[n] = len(slam.keyframes) - 1
    odom_poses = carmen.odometry_poses
    return {
        "carmen": carmen, "slam": slam, "odom": odom, "stamps_s": carmen.stamps_s,
        "odom_poses": odom_poses, "est_poses": per_scan_poses(slam, odom_poses, kf_of_scan),
    }


def _write_outputs(folder: Path, run: dict, config: GntSlamConfig, metrics: dict) -> None:
    slam, odom = run["slam"], run["odom"]
    write_tum(folder / "trajectory_est.tum", run["stamps_s"], run["est_poses"])
    write_tum(folder / "trajectory_odom.tum", run["stamps_s"], run["odom_poses"])
    write_g2o(folder / "pose_graph.g2o", slam.keyframes, slam.edges)
    write_ply(folder / "map.ply", slam.point_map.points_xy)
    grid = OccupancyGrid.from_keyframes(slam.keyframes, config.planning,
                                        min(slam.max_range_m, config.slam.real_log.grid_range_m),
                                        config.sim.robot.radius_m)
    write_map_server(folder / "map", *grid.to_map_server())
    save_config(config, folder / "config.yaml")
    (folder / "figures").mkdir()
    kf_poses = np.array([k.T_map_robot for k in slam.keyframes])
    save_map_comparison(folder / "figures" / "map.png", odom.point_map.points_xy,
                        run["odom_poses"], slam.point_map.points_xy, kf_poses, slam.edges)
    write_json(folder / "metrics.json", metrics)


def relation_report(run: dict, relations_path: Path) -> tuple[dict, RelationErrors]:
    """relations.json content for the SLAM and the odometry trajectories of a run."""
    relations = read_relations(relations_path)
    slam = relation_errors(run["stamps_s"], run["est_poses"], relations)
    odom = relation_errors(run["stamps_s"], run["odom_poses"], relations)
    return {"relations": str(relations_path), "slam": slam.summary(),
            "odometry": odom.summary()}, slam


def run_log_slam(log_path, out_dir, config_path=None, max_scans=None, progress=True,
                 relations_path=None) -> dict:
    """SLAM over a CARMEN log and write the output folder; returns metrics.json's content."""
    t0 = time.perf_counter()
    config = load_config(config_path)
    run = process_log(Path(log_path), config, max_scans=max_scans, progress=progress)
    slam = run["slam"]
    process_s = time.perf_counter() - t0
    timing = {k: {"mean": round(float(np.mean(v)), 3), "p95": round(float(np.percentile(v, 95)), 3)}
              for k, v in slam.stats.timing_ms.items() if v}
    metrics = {
        "log": str(log_path),
        "scans": len(run["carmen"].scans),
        "keyframes": len(slam.keyframes),
        "loop_closures_accepted": slam.stats.loop_closures_accepted,
        "loop_closures_rejected": slam.stats.loop_closures_rejected,
        "icp_fallbacks": slam.stats.icp_fallbacks,
        "map_rebuilds": slam.stats.map_rebuilds,
        "map_points": len(slam.point_map),
        "odometry_noise_scale": round(float(slam.odometry_noise.scale), 3),
        "timing_ms": timing,
        "process_time_s": round(process_s, 2),
        "log_duration_s": round(float(np.ptp(run["stamps_s"])), 2),
    }
    report = None
    if relations_path is not None:
        report, errors = relation_report(run, Path(relations_path))
        metrics["relation_trans_mean_m"] = round(report["slam"]["trans_mean_m"], 4)
    with atomic_folder(out_dir) as folder:
        metrics["wall_time_s"] = 0.0
        _write_outputs(folder, run, config, metrics)
        if report is not None:
            write_json(folder / "relations.json", report)
            save_relation_errors(folder / "figures" / "relations.png", errors)
        metrics["wall_time_s"] = round(time.perf_counter() - t0, 2)
        write_json(folder / "metrics.json", metrics)
    log.info("log SLAM done in %.1f s", metrics["wall_time_s"])
    return metrics
