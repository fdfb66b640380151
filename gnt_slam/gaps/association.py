"""Data association of gap detections with predicted gaps (paper IV-C).

Every (track, detection) pair of the same side gets the squared Mahalanobis distance of the
innovation, d^2 = y^T S^-1 y with y = z - g_pred and S = P_pred + R (H = I). Two chi-square
gates with 2 degrees of freedom are derived from probabilities (scipy.stats.chi2.ppf):

* the nearest-neighbour gate g: a one-to-one assignment (Hungarian, scipy's
  linear_sum_assignment on d^2) whose pairs all lie inside g updates the filters;
* the looser gate gamma fills the association matrix A[t, d] = d^2 < gamma. A track with
  several detections in A is a split candidate, a detection with several tracks a merge
  candidate (resolved with persistence in :mod:`gnt_slam.gaps.tracker`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from gnt_slam.chi2 import chi2_ppf

_INFEASIBLE = 1e12  # cost of a pair outside the gate in the assignment problem


@dataclass(frozen=True)
class Gates:
    nn: float  # chi2.ppf(gate_probability, 2)
    loose: float  # chi2.ppf(loose_gate_probability, 2): gamma of the association matrix

    @classmethod
    def from_probabilities(cls, gate_probability: float, loose_probability: float) -> Gates:
        return cls(chi2_ppf(gate_probability, 2), chi2_ppf(loose_probability, 2))


def mahalanobis_sq(
    means_xy: np.ndarray, S: np.ndarray, detections_xy: np.ndarray
) -> np.ndarray:
    """(T, D) squared Mahalanobis distances: d^2[t, d] = y^T S_t^-1 y, y = z_d - g_t."""
    if len(means_xy) == 0 or len(detections_xy) == 0:
        return np.zeros((len(means_xy), len(detections_xy)))
    y = detections_xy[None, :, :] - means_xy[:, None, :]  # (T, D, 2) innovations
    S_inv = np.linalg.inv(S)  # (T, 2, 2)
    return np.einsum("tdi,tij,tdj->td", y, S_inv, y)


def side_compatible(track_sides: list, detection_sides: list) -> np.ndarray:
    """(T, D) True where a track and a detection have the same side (L with L, R with R)."""
    t = np.array([str(s) for s in track_sides], dtype=object)
    d = np.array([str(s) for s in detection_sides], dtype=object)
    return t[:, None] == d[None, :]


def nearest_neighbour_pairs(d2: np.ndarray, gate: float) -> list[tuple[int, int]]:
    """One-to-one assignment minimising the summed d^2, keeping only pairs inside the gate."""
    if d2.size == 0:
        return []
    cost = np.where(d2 < gate, d2, _INFEASIBLE)
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if d2[r, c] < gate]
