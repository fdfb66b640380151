"""SLAM on a real log: the library function behind ``gnt-slam slam --log FILE | --bag PATH
--out DIR``. CARMEN logs (gnt_slam/io/carmen.py) and ROS bags (gnt_slam/io/rosbag.py) are read
into the same LaserLog, and everything from there on is shared.

Writes, atomically (a temporary sibling folder renamed into place):
trajectory_est.tum / trajectory_odom.tum (one row per laser scan, stamped with the log's
ipc_timestamp or the scan's header stamp), pose_graph.g2o, map.ply, map.pgm + map.yaml,
metrics.json, config.yaml and figures/map.png (odometry map and SLAM map side by side, plus the
pose graph); with a relations file also relations.json (the Kümmerle et al. 2009 metric of the
SLAM trajectory and of odometry alone, gnt_slam/eval/relations.py) and figures/relations.png
(error along the log).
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
from gnt_slam.io.laser_log import LaserLog
from gnt_slam.io.map_server import write_map_server
from gnt_slam.io.ply import write_ply
from gnt_slam.io.rosbag import BagTopics, read_bag
from gnt_slam.io.run_folder import atomic_folder, write_json
from gnt_slam.io.tum import write_tum
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.slam.mappers import KeyframeMapperBase, OdometryMapper
from gnt_slam.slam.slam_mapper import SlamMapper
from gnt_slam.viz.live import LiveView, NullView, live_closed, make_live_view
from gnt_slam.viz.slam import save_map_comparison, save_relation_errors

log = logging.getLogger(__name__)


def _compose_many(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Row-wise SE(2) composition A_i B_i of (n, 3) poses."""
    c, s = np.cos(A[:, 2]), np.sin(A[:, 2])
    return np.column_stack([A[:, 0] + c * B[:, 0] - s * B[:, 1],
                            A[:, 1] + s * B[:, 0] + c * B[:, 1],
                            np.arctan2(np.sin(A[:, 2] + B[:, 2]), np.cos(A[:, 2] + B[:, 2]))])


def _between_many(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Row-wise A_i^-1 B_i of (n, 3) poses."""
    c, s = np.cos(A[:, 2]), np.sin(A[:, 2])
    dx, dy = B[:, 0] - A[:, 0], B[:, 1] - A[:, 1]
    dth = np.arctan2(np.sin(B[:, 2] - A[:, 2]), np.cos(B[:, 2] - A[:, 2]))
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, dth])


def per_scan_poses(mapper: KeyframeMapperBase, odom_poses: np.ndarray,
                   kf_of_scan: np.ndarray, stamps_s: np.ndarray | None = None) -> np.ndarray:
    """Final pose of every scan from its keyframe k's estimate and the odometry since then, with
    the correction that the SLAM made to the odometry increment k -> k+1 spread over the scans
    between them in proportion to time (error of odometry assumed to accrue uniformly):

        D_k = (T_odom_k^-1 T_odom_k+1)^-1 (T_map_k^-1 T_map_k+1),
        T_map_s = T_map_k (T_odom_k^-1 T_odom_s) (a_s D_k),  a_s = (t_s - t_k) / (t_k+1 - t_k),

    to first order in D_k (a_s D_k scales its (x, y, theta)); a_s = 1 gives T_map_k+1 exactly.
    Scans after the last keyframe (or without stamps) keep a_s = 0 (vectorised)."""
    kf_map = np.array([k.T_map_robot for k in mapper.keyframes])
    kf_odom = np.array([k.T_odom_robot for k in mapper.keyframes])
    poses = _compose_many(kf_map[kf_of_scan],
                          _between_many(kf_odom[kf_of_scan], odom_poses))
    if stamps_s is None or len(kf_map) < 2:
        return poses
    n_kf = len(kf_map)
    first_scan = np.searchsorted(kf_of_scan, np.arange(n_kf))  # scan that made keyframe k
    k = kf_of_scan
    has_next = (k < n_kf - 1) & (first_scan[np.minimum(k + 1, n_kf - 1)] < len(k))
    D = _between_many(_between_many(kf_odom[:-1], kf_odom[1:]),
                      _between_many(kf_map[:-1], kf_map[1:]))  # (n_kf - 1, 3)
    t_k = stamps_s[first_scan[k]]
    t_next = stamps_s[np.minimum(first_scan[np.minimum(k + 1, n_kf - 1)], len(k) - 1)]
    alpha = np.where(has_next & (t_next > t_k),
                     (stamps_s - t_k) / np.where(t_next > t_k, t_next - t_k, 1.0), 0.0)
    alpha = np.clip(alpha, 0.0, 1.0)
    corr = D[np.minimum(k, n_kf - 2)] * alpha[:, None]
    return _compose_many(poses, corr)


def read_log(path: Path, max_scans: int | None = None, bag_topics: BagTopics | None = None,
             layout: LaserLayout | None = None) -> LaserLog:
    """A ROS bag when ``bag_topics`` is given, else a CARMEN log, as the shared LaserLog."""
    if bag_topics is not None:
        return read_bag(path, bag_topics, max_scans=max_scans)
    return read_carmen(path, layout, max_scans=max_scans)


def process_log(source: Path | LaserLog, config: GntSlamConfig, max_scans: int | None = None,
                progress: bool = True, layout: LaserLayout | None = None,
                live: LiveView | None = None) -> dict:
    """Run the SLAM and the odometry-only mapper over a log (a CARMEN file, or a LaserLog read
    from any format); returns the run's products."""
    laser_log = (source if isinstance(source, LaserLog)
                 else read_carmen(source, layout, max_scans=max_scans))
    live = live or NullView()
    max_range_m = laser_log.scans[0].scan.max_range_m
    slam_cfg = config.slam
    slam = SlamMapper(slam_cfg, max_range_m)
    odom = OdometryMapper(slam_cfg, max_range_m)
    kf_of_scan = np.zeros(len(laser_log.scans), dtype=int)
    for n, item in enumerate(tqdm(laser_log.scans, desc=f"slam {laser_log.path.name}",
                                  unit="scan", disable=not progress)):
        slam.update(item.scan, item.T_odom_robot)
        odom.update(item.scan, item.T_odom_robot)
        kf_of_scan[n] = len(slam.keyframes) - 1
        live.log_slam_scan(n, item, slam)
    odom_poses = laser_log.odometry_poses
    return {
        "log": laser_log, "slam": slam, "odom": odom, "stamps_s": laser_log.stamps_s,
        "odom_poses": odom_poses, "est_poses": per_scan_poses(slam, odom_poses, kf_of_scan,
                                    laser_log.stamps_s),
    }


def occupancy_of(run: dict, config: GntSlamConfig) -> OccupancyGrid:
    """The occupancy grid ray-traced from the SLAM keyframes of a run."""
    slam = run["slam"]
    return OccupancyGrid.from_keyframes(slam.keyframes, config.planning,
                                        min(slam.max_range_m, config.slam.real_log.grid_range_m),
                                        config.sim.robot.radius_m,
                                        range_sigma_m=config.sim.laser.range_noise_std_m)


def _write_outputs(folder: Path, run: dict, config: GntSlamConfig, metrics: dict,
                   grid: OccupancyGrid) -> None:
    slam, odom = run["slam"], run["odom"]
    write_tum(folder / "trajectory_est.tum", run["stamps_s"], run["est_poses"])
    write_tum(folder / "trajectory_odom.tum", run["stamps_s"], run["odom_poses"])
    write_g2o(folder / "pose_graph.g2o", slam.keyframes, slam.edges)
    write_ply(folder / "map.ply", slam.point_map.points_xy)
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
                 relations_path=None, bag_topics: BagTopics | None = None,
                 rrd_path: Path | None = None, viewer: bool = False) -> dict:
    """SLAM over a CARMEN log (or a ROS bag, with ``bag_topics``) and write the output folder;
    with ``rrd_path`` / ``viewer`` also a rerun recording. Returns metrics.json's content."""
    t0 = time.perf_counter()
    config = load_config(config_path)
    laser_log = read_log(Path(log_path), max_scans, bag_topics)
    live = make_live_view(rrd_path, viewer, config.rerun, name=Path(log_path).name)
    with live_closed(live):
        run = process_log(laser_log, config, progress=progress, live=live)
        grid = occupancy_of(run, config)
        live.log_slam_result(len(laser_log.scans) - 1, run["stamps_s"], run["est_poses"],
                             run["odom_poses"], run["slam"], grid)
    slam = run["slam"]
    process_s = time.perf_counter() - t0
    timing = {k: {"mean": round(float(np.mean(v)), 3), "p95": round(float(np.percentile(v, 95)), 3)}
              for k, v in slam.stats.timing_ms.items() if v}
    metrics = {
        "log": str(log_path),
        "scans": len(laser_log.scans),
        "keyframes": len(slam.keyframes),
        "loop_closures_accepted": slam.stats.loop_closures_accepted,
        "loop_closures_rejected": slam.stats.loop_closures_rejected,
        "icp_fallbacks": slam.stats.icp_fallbacks,
        "icp_retries": slam.stats.icp_retries,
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
        _write_outputs(folder, run, config, metrics, grid)
        if report is not None:
            write_json(folder / "relations.json", report)
            save_relation_errors(folder / "figures" / "relations.png", errors)
        metrics["wall_time_s"] = round(time.perf_counter() - t0, 2)
        write_json(folder / "metrics.json", metrics)
    log.info("log SLAM done in %.1f s", metrics["wall_time_s"])
    return metrics
