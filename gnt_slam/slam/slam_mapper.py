"""SlamMapper: ICP front end, GTSAM iSAM2 back end, loop closure, keyframe point map.

One keyframe step reads as its stages:
  1. predict the new pose from odometry since the last keyframe;
  2. register the scan by ICP onto a submap of the last few keyframes (fallback: odometry);
  3. add the pose and its BetweenFactorPose2 to iSAM2 and update;
  4. search older keyframes near the estimate, verify by ICP, add robust loop factors;
  5. after an accepted closure re-read all estimates and rebuild the map (else append).
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.stats import chi2

from gnt_slam.config import SlamConfig
from gnt_slam.geometry import between, compose, wrap_angle
from gnt_slam.scan import LaserScan
from gnt_slam.slam.base import EdgeKind, Keyframe
from gnt_slam.slam.icp import IcpResult, register_planar
from gnt_slam.slam.loop_closure import (
    LoopVerdict,
    LoopVerifier,
    candidate_indices,
    relative_covariance,
)
from gnt_slam.slam.map_builder import transform_many
from gnt_slam.slam.mappers import KeyframeMapperBase, odometry_covariance
from gnt_slam.slam.pose_graph import PoseGraph

log = logging.getLogger(__name__)


class SlamMapper(KeyframeMapperBase):
    """Pose-graph SLAM behind the Mapper protocol."""

    def __init__(self, config: SlamConfig, max_range_m: float):
        super().__init__(config, max_range_m)
        self.graph = PoseGraph()
        self.verifier = LoopVerifier(config)
        self.loop_checks: list = []  # every LoopCheck, for inspection and tests
        self._last_loop_kf = -(10**9)
        # 3-dof chi-square gate of the ICP result against the odometry prediction
        self._odom_gate = float(chi2.ppf(config.loop_gate_probability, df=3))
        self._robust = (config.loop_robust_kernel, config.loop_robust_k)
        self._needs_rebuild = False

    # --- stages 1-3 -----------------------------------------------------------------------
    def _estimate_keyframe(self, scan: LaserScan, points_robot_xy: np.ndarray,
                           T_odom_robot: np.ndarray) -> np.ndarray:
        j = len(self.keyframes)
        cfg = self.config
        if j == 0:
            sigmas = [cfg.prior_sigma_xy_m, cfg.prior_sigma_xy_m, cfg.prior_sigma_theta_rad]
            self.graph.add_pose(0, T_odom_robot)
            self.graph.add_prior(0, T_odom_robot, np.array(sigmas))
            with self._timed("isam2"):
                self.graph.update()
            return T_odom_robot.copy()
        i = j - 1
        T_i_j_odom = self._odometry_increment(T_odom_robot)  # stage 1: predict
        cov_odom = odometry_covariance(T_i_j_odom, cfg)
        with self._timed("icp"):  # stage 2: register
            result = self._register_to_submap(points_robot_xy, T_i_j_odom)
        T_map_i = self.keyframes[i].T_map_robot
        icp_ok = self._icp_ok(result, T_i_j_odom, cov_odom)
        # stage 3: back end. Odometry and ICP are independent measurements of the same increment:
        # both enter as factors and iSAM2 fuses them (along a corridor ICP's covariance is large
        # and odometry decides; across it and in rotation ICP dominates).
        self.graph.add_pose(j, compose(T_map_i, result.T_target_source if icp_ok else T_i_j_odom))
        info_odom = np.linalg.inv(cov_odom)
        self.graph.add_between(i, j, T_i_j_odom, info_odom)
        self._add_edge(i, j, T_i_j_odom, info_odom, EdgeKind.ODOMETRY)
        if icp_ok:
            info_icp = self._edge_information(result.covariance)
            self.graph.add_between(i, j, result.T_target_source, info_icp)
            self._add_edge(i, j, result.T_target_source, info_icp, EdgeKind.ICP)
        else:
            self.stats.icp_fallbacks += 1
        with self._timed("isam2"):
            self.graph.update()
        return self.graph.estimate(j)

    def _edge_information(self, cov_icp: np.ndarray) -> np.ndarray:
        """(Sigma_icp + Sigma_min)^-1: a configured floor for errors ICP cannot see."""
        c = self.config
        floor = np.diag([c.icp_min_sigma_xy_m**2, c.icp_min_sigma_xy_m**2,
                         c.icp_min_sigma_theta_rad**2])
        return np.linalg.inv(cov_icp + floor)

    def _register_to_submap(self, points_robot_xy: np.ndarray,
                            T_i_j_guess: np.ndarray) -> IcpResult:
        i = len(self.keyframes) - 1
        target_xy = self._submap(range(max(0, i - self.config.submap_keyframes + 1), i + 1), i)
        stages_m = [self.config.icp_coarse_correspondence_m, self.config.icp_max_correspondence_m]
        return self._icp(points_robot_xy, target_xy, T_i_j_guess, stages_m)

    def _icp(self, source_xy, target_xy, T_guess, max_corr_m) -> IcpResult:
        cfg = self.config
        return register_planar(source_xy, target_xy, T_guess, max_corr_m, cfg.icp_max_iterations,
                               normal_neighbours=cfg.icp_normal_neighbours,
                               sigma_floor_m=cfg.icp_sigma_floor_m,
                               covariance_inflation=cfg.icp_covariance_inflation,
                               degeneracy_eigenvalue=cfg.icp_degeneracy_eigenvalue,
                               degenerate_sigma_m=cfg.icp_degenerate_sigma_m)

    def _icp_ok(self, result: IcpResult, T_i_j_odom: np.ndarray, cov_odom: np.ndarray) -> bool:
        if result.fitness < self.config.icp_min_fitness:
            return False
        if result.rmse_m > self.config.icp_max_rmse_m:
            return False
        d = between(T_i_j_odom, result.T_target_source)
        d[2] = wrap_angle(d[2])
        S = cov_odom + result.covariance
        return float(d @ np.linalg.solve(S, d)) <= self._odom_gate  # d^T S^-1 d

    def _submap(self, indices, frame: int) -> np.ndarray:
        """Points of the given keyframes in the frame of keyframe ``frame``."""
        indices = [k for k in indices if 0 <= k < len(self.keyframes)]
        T_map_frame = self.keyframes[frame].T_map_robot
        poses = np.array([between(T_map_frame, self.keyframes[k].T_map_robot) for k in indices])
        pts = [self.keyframes[k].points_robot_xy for k in indices]
        owner = np.repeat(np.arange(len(indices)), [len(p) for p in pts])
        return transform_many(poses, np.concatenate(pts), owner)

    # --- stages 4-5 -----------------------------------------------------------------------
    def _after_keyframe(self, kf: Keyframe) -> None:
        j = kf.index
        if j - self._last_loop_kf <= self.config.loop_cooldown_keyframes:
            return
        with self._timed("loop_search"):
            accepted = self._search_loops(kf)
        if accepted:
            self._last_loop_kf = j
            with self._timed("isam2"):
                self.graph.update(extra_iterations=2)
            self._refresh_estimates()

    def _search_loops(self, kf: Keyframe) -> int:
        j = kf.index
        cov_j = self.graph.marginal_covariance(j)
        poses = np.array([k.T_map_robot for k in self.keyframes])
        accepted = 0
        for i in candidate_indices(poses, j, cov_j, self.config):
            i = int(i)
            w = self.config.loop_submap_half_width
            target_xy = self._submap(range(i - w, i + w + 1), i)
            T_i_j_guess = between(self.keyframes[i].T_map_robot, kf.T_map_robot)
            cov_rel = relative_covariance(self.keyframes[i].T_map_robot, kf.T_map_robot,
                                          self.graph.marginal_covariance(i), cov_j)
            check = self.verifier.verify(i, j, kf.points_robot_xy, target_xy, T_i_j_guess,
                                         cov_rel)
            self.loop_checks.append(check)
            if check.verdict is not LoopVerdict.ACCEPTED:
                self.stats.loop_closures_rejected += 1
                continue
            self.add_loop_constraint(i, j, check.result.T_target_source,
                                     self._edge_information(check.result.covariance))
            accepted += 1
            break  # one verified closure per keyframe is enough to pull the graph
        return accepted

    def add_loop_constraint(self, i: int, j: int, T_i_j: np.ndarray,
                            information: np.ndarray) -> None:
        """Add a loop factor X(i) -> X(j) with the robust noise model (also the injection point
        of deliberately false closures in the tests); counted as accepted."""
        self.graph.add_between(i, j, T_i_j, information, robust=self._robust)
        self._add_edge(i, j, T_i_j, information, EdgeKind.LOOP)
        self.stats.loop_closures_accepted += 1

    def optimise_and_rebuild(self) -> None:
        """Run iSAM2 on pending factors, re-read every estimate and rebuild the map."""
        with self._timed("isam2"):
            self.graph.update(extra_iterations=2)
        self._refresh_estimates()
        self._rebuild_map()

    def _refresh_estimates(self) -> None:
        for kf, T in zip(self.keyframes, self.graph.estimates(), strict=True):
            kf.T_map_robot = T
        self._needs_rebuild = True

    def _update_map(self, kf: Keyframe) -> None:
        super()._update_map(kf)  # append the new keyframe
        if self._needs_rebuild:
            self._rebuild_map()

    def _rebuild_map(self) -> None:
        self._map.rebuild(np.array([k.T_map_robot for k in self.keyframes]))
        self.stats.map_rebuilds += 1
        self._needs_rebuild = False
