"""Thin wrapper over GTSAM iSAM2 for a planar pose graph: the only module that touches gtsam.

Variables are ``Pose2`` keyed ``X(i)`` (``gtsam.symbol_shorthand.X``). Factors: a prior on the
first pose, ``BetweenFactorPose2`` for ICP / odometry constraints (Gaussian with the given
information matrix) and for loop closures (the same, wrapped in a robust M-estimator).

GTSAM's Pose2 tangent order is (x, y, theta), the same order as the rest of gnt_slam, and a
BetweenFactorPose2 error is Logmap(measured^-1 * (X_i^-1 X_j)), the body frame of j, which is the
frame the ICP covariance is computed in.

After a large correction iSAM2's incremental relinearisation is a poor way to move hundreds of
poses by metres, and a wrong closure must not be averaged in. ``batch_reoptimise`` therefore
solves the whole graph in batch, in the spirit of graduated non-convexity (Yang, Antonante,
Tzoumas, Carlone, RA-L 2020): Levenberg-Marquardt with the loop factors Gaussian first (a
robust kernel at a residual of metres has no pull at all, so this is what brings a long loop
in), then Levenberg-Marquardt with the robust (Cauchy) loop factors from that solution, where a
wrong closure is outvoted by the chain and the other closures; loop factors whose Gaussian
residual still fails the chi-square gate are dropped, and iSAM2 is restarted from the batch
solution with the surviving factors. (gtsam.GncLMOptimizer with TLS was tried first: on the
real logs it rejected correct closures whose chain carried a few large odometry residuals.)
"""

from __future__ import annotations

import logging

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X

from gnt_slam.chi2 import chi2_ppf

log = logging.getLogger(__name__)


def _pose2(T: np.ndarray) -> gtsam.Pose2:
    return gtsam.Pose2(float(T[0]), float(T[1]), float(T[2]))


def _array(p: gtsam.Pose2) -> np.ndarray:
    return np.array([p.x(), p.y(), p.theta()])


def _levenberg_marquardt(factors: list, values: gtsam.Values) -> gtsam.Values:
    graph = gtsam.NonlinearFactorGraph()
    for f in factors:
        graph.add(f)
    return gtsam.LevenbergMarquardtOptimizer(graph, values,
                                             gtsam.LevenbergMarquardtParams()).optimize()


def robust_kernel(kind: str, k: float):
    """The M-estimator of loop closures: Cauchy or Huber with threshold ``k`` (whitened)."""
    if kind == "cauchy":
        return gtsam.noiseModel.mEstimator.Cauchy.Create(k)
    if kind == "huber":
        return gtsam.noiseModel.mEstimator.Huber.Create(k)
    raise ValueError(f"unknown robust kernel {kind!r}")


class PoseGraph:
    """Incremental pose graph: add variables and factors, then ``update()`` runs iSAM2."""

    def __init__(self, relinearize_threshold: float = 0.01, relinearize_skip: int = 1):
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(relinearize_threshold)
        params.relinearizeSkip = relinearize_skip
        params.setFactorization("QR")  # QR copes with the dynamic range of long ICP chains
        self._isam = gtsam.ISAM2(params)
        self._new_factors = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._params = params
        self._all_factors = gtsam.NonlinearFactorGraph()  # kept for export (g2o) and tests
        self._records: list[tuple] = []  # (factor, gaussian twin or None if not a loop)
        self._estimate = gtsam.Values()
        self._n = 0
        self.dropped_loops: list[tuple[int, int]] = []  # (i, j) of loops GNC rejected

    def __len__(self) -> int:
        return self._n

    def add_pose(self, i: int, T_map_robot_guess: np.ndarray) -> None:
        """New variable X(i) with its initial guess."""
        self._new_values.insert(X(i), _pose2(T_map_robot_guess))
        self._n += 1

    def add_prior(self, i: int, T_map_robot: np.ndarray, sigmas: np.ndarray) -> None:
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, dtype=float))
        self._add(gtsam.PriorFactorPose2(X(i), _pose2(T_map_robot), noise))

    def add_between(
        self,
        i: int,
        j: int,
        T_i_j: np.ndarray,
        information: np.ndarray,
        robust: tuple[str, float] | None = None,
    ) -> None:
        """BetweenFactorPose2 X(i) -> X(j); ``robust = (kernel, k)`` for loop closures."""
        gaussian = gtsam.noiseModel.Gaussian.Information(np.asarray(information, dtype=float))
        noise = gaussian
        twin = None
        if robust is not None:
            noise = gtsam.noiseModel.Robust.Create(robust_kernel(*robust), gaussian)
            twin = gtsam.BetweenFactorPose2(X(i), X(j), _pose2(T_i_j), gaussian)
        self._add(gtsam.BetweenFactorPose2(X(i), X(j), _pose2(T_i_j), noise), twin)

    def _add(self, factor, gaussian_twin=None) -> None:
        self._new_factors.add(factor)
        self._all_factors.add(factor)
        self._records.append((factor, gaussian_twin))

    def residual(self, i: int, j: int, T_i_j: np.ndarray) -> np.ndarray:
        """Log(T_i_j^-1 (X_i^-1 X_j)) at the current estimate (x, y, theta)."""
        est = self._estimate.atPose2(X(i)).between(self._estimate.atPose2(X(j)))
        return np.asarray(gtsam.Pose2.Logmap(_pose2(T_i_j).between(est)))

    def batch_reoptimise(self, outlier_probability: float = 0.999) -> int:
        """Batch re-optimisation of every factor, then restart iSAM2 from it; returns the number
        of loop factors dropped as outliers (module docstring)."""
        self._isam.update(self._new_factors, self._new_values)  # fold pending factors in
        self._new_factors, self._new_values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        values = self._isam.calculateEstimate()
        # 1. convex-ish start: loops Gaussian, so a large correction is pulled in at all
        values = _levenberg_marquardt([twin or f for f, twin in self._records], values)
        # 2. robust refinement from there: a wrong loop now stands out against the others
        values = _levenberg_marquardt([f for f, _ in self._records], values)
        # 3. drop loops whose Gaussian residual fails the chi-square gate, re-solve
        gate = chi2_ppf(outlier_probability, 3)
        keep = []
        for factor, twin in self._records:
            if twin is not None and 2.0 * twin.error(values) > gate:  # r^2 = 2 * error
                keys = factor.keys()
                self.dropped_loops.append((int(gtsam.Symbol(keys[0]).index()),
                                           int(gtsam.Symbol(keys[1]).index())))
            else:
                keep.append((factor, twin))
        dropped = len(self._records) - len(keep)
        if dropped:
            values = _levenberg_marquardt([f for f, _ in keep], values)
        self._records = keep
        self._all_factors = gtsam.NonlinearFactorGraph()
        for factor, _ in keep:
            self._all_factors.add(factor)
        self._isam = gtsam.ISAM2(self._params)
        self._isam.update(self._all_factors, values)
        self._estimate = self._isam.calculateEstimate()
        log.info("batch: %d factors, %d loop factors dropped", len(keep), dropped)
        return dropped

    def loop_weight(self, i: int, j: int) -> float | None:
        """Robust (M-estimator) weight in [0, 1] of the loop factor X(i) -> X(j) at the current
        estimate, w(r) of the whitened residual r (Cauchy: 1 / (1 + r^2 / k^2)); None when the
        graph holds no such loop factor (never added, or dropped by batch_reoptimise)."""
        for factor, twin in self._records:
            keys = factor.keys()
            if twin is None or (gtsam.Symbol(keys[0]).index(), gtsam.Symbol(keys[1]).index()) \
                    != (i, j):
                continue
            r = float(np.sqrt(2.0 * twin.error(self._estimate)))  # r^2 = 2 * error
            return float(factor.noiseModel().robust().weight(r))
        return None

    def update(self, extra_iterations: int = 0) -> None:
        """One iSAM2 update with the pending factors/values (plus optional extra passes, used
        after a loop closure so the large correction converges)."""
        self._isam.update(self._new_factors, self._new_values)
        for _ in range(extra_iterations):
            self._isam.update()
        self._new_factors = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._estimate = self._isam.calculateEstimate()

    def estimate(self, i: int) -> np.ndarray:
        return _array(self._estimate.atPose2(X(i)))

    def estimates(self) -> np.ndarray:
        """(n, 3) current estimates of X(0..n-1)."""
        return np.array([_array(self._estimate.atPose2(X(i))) for i in range(self._n)])

    def marginal_covariance(self, i: int) -> np.ndarray:
        """3x3 marginal covariance of X(i) (body frame, order x, y, theta)."""
        return np.asarray(self._isam.marginalCovariance(X(i)))

    def factor_graph(self) -> gtsam.NonlinearFactorGraph:
        return self._all_factors

    def values(self) -> gtsam.Values:
        return self._estimate

