"""TUM trajectory files: one pose per line, ``t x y z qx qy qz qw`` (z = 0, yaw-only quaternion).

Readable by evo (``evo_ape tum gt.tum est.tum``).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from gnt_slam.errors import FileFormatError
from gnt_slam.geometry import wrap_angle


def poses_to_tum_rows(t_s: np.ndarray, poses_xy_theta: np.ndarray) -> np.ndarray:
    """(N,) stamps and (N, 3) planar poses to (N, 8) TUM rows; q = (0, 0, sin(th/2), cos(th/2))."""
    poses = np.asarray(poses_xy_theta, dtype=float).reshape(-1, 3)
    t_s = np.asarray(t_s, dtype=float).reshape(-1)
    if len(t_s) != len(poses):
        raise ValueError(f"{len(t_s)} stamps for {len(poses)} poses")
    half = 0.5 * poses[:, 2]
    zeros = np.zeros(len(poses))
    return np.column_stack([t_s, poses[:, 0], poses[:, 1], zeros, zeros, zeros,
                            np.sin(half), np.cos(half)])


def write_tum(path: str | Path, t_s: np.ndarray, poses_xy_theta: np.ndarray) -> None:
    rows = poses_to_tum_rows(t_s, poses_xy_theta)
    np.savetxt(Path(path), rows, fmt=["%.6f"] + ["%.6f"] * 7)


def read_tum(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(t_s (N,), poses (N, 3)) from a TUM file; yaw = 2 atan2(qz, qw) (planar trajectories)."""
    path = Path(path)
    try:
        with warnings.catch_warnings():  # an empty file is an empty trajectory, said below
            warnings.simplefilter("ignore", UserWarning)
            rows = np.loadtxt(path, comments="#", ndmin=2)
    except (OSError, ValueError) as err:
        raise FileFormatError(f"cannot read TUM trajectory ({err})", path) from None
    if rows.size == 0:
        return np.zeros(0), np.zeros((0, 3))
    if rows.shape[1] != 8:
        raise FileFormatError(f"TUM rows need 8 columns, found {rows.shape[1]}", path)
    bad = np.flatnonzero(~np.isfinite(rows).all(axis=1))
    if len(bad):
        raise FileFormatError(f"non-finite value in data row {bad[0] + 1}", path)
    yaw = wrap_angle(2.0 * np.arctan2(rows[:, 6], rows[:, 7]))
    return rows[:, 0].copy(), np.column_stack([rows[:, 1], rows[:, 2], yaw])
