"""SlamMapper: ICP front end, GTSAM iSAM2 back end, loop closure, keyframe point map.

One keyframe step reads as its stages:
  1. predict the new pose from odometry since the last keyframe;
  2. register the scan by ICP onto a submap of the last few keyframes, and update the
     odometry noise scale from the increment (slam/odometry_noise.py); a result the checks
     reject is retried from a correlative search, else odometry alone carries the step;
  3. add the pose and its BetweenFactorPose2 to iSAM2 and update;
  4. place recognition + correlative verification + pairwise consistency (loop_closure.py);
  5. accepted closures enter as robust factors; a large correction runs a batch GNC
     re-optimisation and restarts iSAM2 from it (pose_graph.py); then all estimates are
     re-read and the map is rebuilt (else the new keyframe is appended).
"""

from __future__ import annotations

import logging

import numpy as np

from gnt_slam.chi2 import chi2_ppf
from gnt_slam.config import SlamConfig
from gnt_slam.geometry import between, compose, wrap_angle
from gnt_slam.scan import LaserScan
from gnt_slam.slam.base import EdgeKind, Keyframe
from gnt_slam.slam.consistency import Closure
from gnt_slam.slam.correlative import LikelihoodGrid, match, score_at
from gnt_slam.slam.icp import IcpResult, register_planar
from gnt_slam.slam.loop_closure import LoopCloser, csm_query_points
from gnt_slam.slam.map_builder import transform_many
from gnt_slam.slam.mappers import KeyframeMapperBase
from gnt_slam.slam.odometry_noise import OdometryNoiseEstimator
from gnt_slam.slam.pose_graph import PoseGraph

log = logging.getLogger(__name__)

# 3-dof chi-square gate of a front-end ICP result against the odometry prediction
_ODOM_GATE_PROBABILITY = 0.999


class SlamMapper(KeyframeMapperBase):
    """Pose-graph SLAM behind the Mapper protocol."""

    def __init__(self, config: SlamConfig, max_range_m: float):
        super().__init__(config, max_range_m)
        self.graph = PoseGraph()
        self.loops = LoopCloser(config.loop_closure, config.front_end.icp)
        self.odometry_noise = OdometryNoiseEstimator(config.odometry)
        self._odom_gate = chi2_ppf(_ODOM_GATE_PROBABILITY, 3)
        be = config.back_end
        self._robust = (be.robust_kernel, be.robust_k)
        self._travel_m: list[float] = []  # odometry path length at each keyframe
        self._needs_rebuild = False

    @property
    def loop_checks(self) -> list:
        """Every LoopCheck, for inspection and tests."""
        return self.loops.checks

    # --- stages 1-3 -----------------------------------------------------------------------
    def _estimate_keyframe(self, scan: LaserScan, points_robot_xy: np.ndarray,
                           T_odom_robot: np.ndarray) -> np.ndarray:
        j = len(self.keyframes)
        be = self.config.back_end
        if j == 0:
            self._travel_m.append(0.0)
            sigmas = [be.prior_sigma_xy_m, be.prior_sigma_xy_m, be.prior_sigma_theta_rad]
            self.graph.add_pose(0, T_odom_robot)
            self.graph.add_prior(0, T_odom_robot, np.array(sigmas))
            with self._timed("isam2"):
                self.graph.update()
            return T_odom_robot.copy()
        i = j - 1
        T_i_j_odom = self._odometry_increment(T_odom_robot)  # stage 1: predict
        self._travel_m.append(self._travel_m[-1] + float(np.hypot(*T_i_j_odom[:2])))
        with self._timed("icp"):  # stage 2: register
            result = self._register_to_submap(points_robot_xy, T_i_j_odom)
        if self._icp_good(result):
            self.odometry_noise.add(T_i_j_odom, result.T_target_source)
        cov_odom = self.odometry_noise.covariance(T_i_j_odom)
        T_map_i = self.keyframes[i].T_map_robot
        icp_ok = self._icp_good(result) and self._icp_agrees(result, T_i_j_odom, cov_odom)
        if not icp_ok and self.config.front_end.retry_window_sigmas > 0.0:
            with self._timed("icp_retry"):
                retry, decisive = self._register_correlative(points_robot_xy, T_i_j_odom,
                                                             cov_odom)
            if retry is not None and self._icp_good(retry) and (
                    decisive or self._icp_agrees(retry, T_i_j_odom, cov_odom)):
                result, icp_ok = retry, True
                self.stats.icp_retries += 1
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
        c = self.config.front_end.icp
        floor = np.diag([c.min_sigma_xy_m**2, c.min_sigma_xy_m**2, c.min_sigma_theta_rad**2])
        return np.linalg.inv(cov_icp + floor)

    def _front_end_submap(self) -> np.ndarray:
        """The ICP target: the last ``submap_keyframes`` keyframes in the frame of the last."""
        i = len(self.keyframes) - 1
        return self._submap(range(max(0, i - self.config.front_end.submap_keyframes + 1), i + 1),
                            i)

    def _register_to_submap(self, points_robot_xy: np.ndarray, T_i_j_guess: np.ndarray,
                            target_xy: np.ndarray | None = None) -> IcpResult:
        if target_xy is None:
            target_xy = self._front_end_submap()
        c = self.config.front_end.icp
        return register_planar(points_robot_xy, target_xy, T_i_j_guess,
                               [c.coarse_correspondence_m, c.max_correspondence_m],
                               c.max_iterations, normal_neighbours=c.normal_neighbours,
                               sigma_floor_m=c.sigma_floor_m,
                               covariance_inflation=c.covariance_inflation,
                               degeneracy_eigenvalue=c.degeneracy_eigenvalue,
                               degenerate_sigma_m=c.degenerate_sigma_m,
                               tukey_c_m=c.tukey_c_m)

    def _register_correlative(self, points_robot_xy: np.ndarray, T_i_j_odom: np.ndarray,
                              cov_odom: np.ndarray) -> tuple[IcpResult | None, bool]:
        """ICP from the best pose of a correlative search (Olson, ICRA 2009;
        slam/correlative.py) on the submap's likelihood grid, and whether the scan decides
        against the odometry: the best pose's score beats both the second peak (the loop
        verifier's test) and the odometry's own pose by ``csm_min_evidence_points``, and ICP
        from it is not degenerate.

        The search window runs from standing still to the odometry's prediction, widened by
        ``retry_window_sigmas`` of the odometry's standard deviations: wheels that slip (fr079:
        eight keyframes of 0.42 m forward while the scans say the robot stood) make the
        odometry the wrong one of the two, and the chi-square gate against it then rejects the
        right scan match. An exhaustive search is not caught by ICP's local minima, so a best
        pose the scan prefers to the odometry's is accepted however far it lies from the
        prediction (scan matching as the odometry source, as in Cartographer's local SLAM,
        Hess et al. 2016). In a corridor standing still and the odometry's step score alike
        (bham_cs_lg in the simulator: without the odometry test two keyframes "stood" where the
        robot drove 0.4 m), and a match that is only ambiguous, or degenerate, counts only when
        it agrees with the odometry. None when the scan or the submap has no point to match."""
        fe, lc = self.config.front_end, self.config.loop_closure
        target_xy = self._front_end_submap()
        if len(target_xy) == 0 or len(points_robot_xy) == 0:
            return None, False
        n_sd = fe.retry_window_sigmas * np.sqrt(np.diag(cov_odom))
        window_xy_m = float(np.hypot(*T_i_j_odom[:2]) + n_sd[:2].max())
        window_theta_rad = float(abs(T_i_j_odom[2]) + n_sd[2])
        grid = LikelihoodGrid.from_points(target_xy, lc.csm_resolution_m, lc.csm_sigma_m,
                                          lc.csm_coarse_cells, window_xy_m)
        query_xy = csm_query_points(points_robot_xy, lc)
        best = match(grid, query_xy, T_i_j_odom, window_xy_m, window_theta_rad,
                     lc.csm_theta_step_rad, max_blocks=lc.csm_max_blocks,
                     exclusion_m=lc.correspondence_m,
                     second_margin=lc.csm_min_evidence_points / len(query_xy))
        rival = max(best.second_score, score_at(grid, query_xy, T_i_j_odom))
        evidence = (best.score - rival) * len(query_xy)
        result = self._register_to_submap(points_robot_xy, best.T_target_source, target_xy)
        decisive = (best.score >= lc.csm_min_score and evidence >= lc.csm_min_evidence_points
                    and not result.degenerate)
        return result, decisive

    def _icp_good(self, result: IcpResult) -> bool:
        c = self.config.front_end.icp
        return result.fitness >= c.min_fitness and result.rmse_m <= c.max_rmse_m

    def _icp_agrees(self, result: IcpResult, T_i_j_odom: np.ndarray,
                    cov_odom: np.ndarray) -> bool:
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
        poses = np.array([k.T_map_robot for k in self.keyframes])
        with self._timed("loop_search"):
            drift_rate = (self.config.loop_closure.window_growth * self.odometry_noise.scale
                          * self.config.odometry.alpha3)  # [m/m], loop_closure.py step 2
            closures = self.loops.search(kf.index, kf.points_robot_xy, poses,
                                         np.asarray(self._travel_m), self._submap, drift_rate)
        if closures:
            with self._timed("isam2"):
                self._add_closures(closures)
            self._refresh_estimates()

    def _add_closures(self, closures: list[Closure], injected: bool = False) -> None:
        """Robust loop factors; a batch GNC re-optimisation if one of them moves the graph by
        more than ``batch_correction_m`` at the current estimate, else iSAM2 passes."""
        worst_m = 0.0
        for c in closures:
            worst_m = max(worst_m, float(np.hypot(*self.graph.residual(c.i, c.j, c.T_i_j)[:2])))
            self.add_loop_constraint(c.i, c.j, c.T_i_j, self._edge_information(c.covariance),
                                     injected=injected)
        if worst_m > self.config.back_end.batch_correction_m:
            self.graph.batch_reoptimise(self.config.back_end.outlier_probability)
        else:
            self.graph.update(extra_iterations=2)

    def add_loop_constraint(self, i: int, j: int, T_i_j: np.ndarray,
                            information: np.ndarray, injected: bool = False) -> None:
        """Add a loop factor X(i) -> X(j) with the robust noise model (also the injection point
        of deliberately false closures in the tests); counted as accepted, or as injected."""
        self.graph.add_between(i, j, T_i_j, information, robust=self._robust)
        self._add_edge(i, j, T_i_j, information, EdgeKind.LOOP)
        if injected:
            self.stats.loop_closures_injected += 1
        else:
            self.stats.loop_closures_accepted += 1

    def inject_closure(self, i: int, j: int, T_i_j: np.ndarray, covariance: np.ndarray) -> None:
        """A closure from outside the loop closer (fault injection: a confidently wrong front
        end), handled exactly like a verified one (robust factor, batch GNC after a large
        correction, map rebuilt); counted in ``loop_closures_injected``."""
        with self._timed("isam2"):
            self._add_closures([Closure(i, j, np.asarray(T_i_j, float), covariance, 1.0)],
                               injected=True)
        self._refresh_estimates()
        self._rebuild_map()

    def loop_weight(self, i: int, j: int) -> float | None:
        """The back end's robust weight of loop X(i) -> X(j) now (None: dropped as an outlier)."""
        return self.graph.loop_weight(i, j)

    def optimise_and_rebuild(self) -> None:
        """Batch GNC over the graph with the pending factors (a deliberately added closure is
        judged like any other), re-read every estimate and rebuild the map."""
        with self._timed("isam2"):
            self.graph.batch_reoptimise(self.config.back_end.outlier_probability)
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
