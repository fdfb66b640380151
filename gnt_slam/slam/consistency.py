"""Pairwise consistency of loop closures: accept closures that agree with each other.

Mangelson, Dominic, Eustice, Vasudevan, "Pairwise consistency maximization for robust
multi-robot map merging", ICRA 2018 (after Olson's single-cluster graph partitioning): two
closures a = (i1, j1) and b = (i2, j2) are consistent when the cycle they make with the two
local chains i1 -> i2 and j1 -> j2 returns to where it started,

    A = T_i1_j1 (T_j1^-1 T_j2),   B = (T_i1^-1 T_i2) T_i2_j2,   e = Log(A^-1 B) ~ N(0, S)
    S = Ad(T_j2_j1) Sigma_a Ad^T + Sigma_b + (L1 + L2) diag(q_xy, q_xy, q_theta),

with L1, L2 the travelled lengths of the chains. Only the local chains read the pose estimate,
and a short chain is accurate however far the whole trajectory has drifted; so the test does
not trust the drifted estimate the way a gate around the current pose would. A verified closure
is accepted once it is consistent (e^T S^-1 e <= chi2.ppf(p, 3)) with another verified closure
of a different current keyframe within ``consistency_max_gap`` keyframes; until then it waits.

The test assumes the two closures' errors independent (S adds their covariances), so the partner
must come from other data (|j1 - j2| >= ``consistency_min_separation``). Two closures computed
from nearly the same points agree whether they are right or wrong (an aliased room matched
twice): not two witnesses. That is harmless for a closure that moves the estimate little, but a
large correction (the drifted estimate put the robot farther from where the match says than the
chain between the two keyframes can have drifted) is accepted only with a partner from
independent data, whose query map, placed by the local chain, shares at most
``consistency_max_shared`` of its points with this one's (a robot that left a room and came back
into it matches the same scene twice). Large means beyond the drift the chain explains -- the
chain's share of the drift window, two odometry sigmas per metre of chain (``loop_closure``) --
and beyond the ICP basin (``correspondence_m``: a correction within it is the same place, an
alias lies at least a structure's period away); and always beyond ``window_base_m``. (With the
base alone, on the built-in maze, seed 2, two closures from the same corridor view, 18.8 m of
chain after the start, moved the estimate by 1.97 m where the chain explains 1.51 m: the maze's
2 m period, accepted as two witnesses; the trajectory's error went from 0.22 to 2.1 m.)
Extraordinary corrections need independent witnesses, as RRR accepts a cluster of closures only
when it agrees with other clusters (Latif, Cadena and Neira, "Robust loop closing over time for
pose graph SLAM", IJRR 2013).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from gnt_slam.chi2 import chi2_ppf
from gnt_slam.config import LoopClosureConfig
from gnt_slam.geometry import between, compose, wrap_angle
from gnt_slam.slam.icp import overlap_fraction


@dataclass(frozen=True)
class Closure:
    """A verified loop closure: T_i_j with its covariance (body frame of j)."""

    i: int
    j: int
    T_i_j: np.ndarray
    covariance: np.ndarray
    score: float
    query_xy: np.ndarray | None = None  # the query local map (frame of j), for independence
    correction_m: float = 0.0  # how far the match moves j from its estimate relative to i
    explained_m: float = np.inf  # how far the chain i .. j can have drifted (the window's share)

    @cached_property
    def query_tree(self) -> cKDTree:
        return cKDTree(self.query_xy)


def adjoint(T_a_b: np.ndarray) -> np.ndarray:
    """SE(2) adjoint in GTSAM's Pose2 tangent order (x, y, theta): Exp(Ad_T xi) = T Exp(xi) T^-1."""
    c, s = np.cos(T_a_b[2]), np.sin(T_a_b[2])
    return np.array([[c, -s, T_a_b[1]], [s, c, -T_a_b[0]], [0.0, 0.0, 1.0]])


def cycle_mahalanobis2(a: Closure, b: Closure, poses_map: np.ndarray, travel_m: np.ndarray,
                       config: LoopClosureConfig) -> float:
    """e^T S^-1 e of the cycle a - chain(j1, j2) - b - chain(i2, i1) (module docstring)."""
    T_j1_j2 = between(poses_map[a.j], poses_map[b.j])
    A = compose(a.T_i_j, T_j1_j2)
    B = compose(between(poses_map[a.i], poses_map[b.i]), b.T_i_j)
    e = between(A, B)
    e[2] = wrap_angle(e[2])
    length_m = abs(travel_m[a.j] - travel_m[b.j]) + abs(travel_m[a.i] - travel_m[b.i])
    Ad = adjoint(between(T_j1_j2, np.zeros(3)))  # T_j2_j1
    q = np.array([config.chain_sigma_xy_m2_per_m, config.chain_sigma_xy_m2_per_m,
                  config.chain_sigma_theta_rad2_per_m])
    S = Ad @ a.covariance @ Ad.T + b.covariance + np.diag(q * length_m)
    return float(e @ np.linalg.solve(S, e))


class ConsistencyFilter:
    """Verified closures wait here until another one agrees with them."""

    def __init__(self, config: LoopClosureConfig):
        self.config = config
        self.gate = chi2_ppf(config.consistency_probability, 3)
        self.pending: list[Closure] = []
        self.accepted: list[Closure] = []

    def offer(self, closure: Closure, poses_map: np.ndarray, travel_m: np.ndarray
              ) -> list[Closure]:
        """Add a verified closure; return the closures accepted now (possibly none)."""
        gap = self.config.consistency_max_gap
        self.pending = [c for c in self.pending if closure.j - c.j <= gap]
        recent = [c for c in self.accepted if closure.j - c.j <= gap]
        others = [c for c in self.pending + recent if self._independent(c, closure, poses_map)]
        agree = [c for c in others
                 if cycle_mahalanobis2(c, closure, poses_map, travel_m, self.config) <= self.gate]
        if not agree:
            self.pending.append(closure)
            return []
        new = [c for c in agree if any(c is p for p in self.pending)] + [closure]
        self.pending = [p for p in self.pending if not any(p is c for c in new)]
        self.accepted += new
        return new

    def _independent(self, a: Closure, b: Closure, poses_map: np.ndarray) -> bool:
        """Other query keyframes; for a large correction, query maps sharing few points
        (module docstring)."""
        cfg = self.config
        if abs(a.j - b.j) < cfg.consistency_min_separation:
            return False
        large = any(c.correction_m > min(cfg.window_base_m,
                                         max(cfg.correspondence_m, c.explained_m))
                    for c in (a, b))
        if not large or a.query_xy is None or b.query_xy is None:
            return True
        shared = overlap_fraction(b.query_xy, a.query_xy, between(poses_map[a.j], poses_map[b.j]),
                                  cfg.overlap_radius_m, a.query_tree)
        return shared <= cfg.consistency_max_shared
