"""Where a robot chasing a gap drives: a viewpoint just past the gap's tangent point, on the
occluded side, from which the hidden region comes into view."""

from __future__ import annotations

import math

import numpy as np

from gnt_slam.gaps.types import Side, TrackedGap


def gap_viewpoint(
    gap: TrackedGap, robot_xy: np.ndarray, along_m: float, aside_m: float
) -> np.ndarray:
    """A point past the tangent point, on the occluded side.

    u is the unit ray robot -> tangent point; n is u turned towards the occluded side
    (anticlockwise for L, clockwise for R: the hidden region lies behind the near surface).
    The viewpoint g + along u + aside n is round the corner (or through the doorway), where
    the hidden region comes into view.
    """
    ray = gap.mean_xy - robot_xy[:2]
    dist = float(np.hypot(*ray))
    if dist > 1e-6:
        u = ray / dist
    else:
        u = np.array([math.cos(gap.bearing_rad), math.sin(gap.bearing_rad)])
    sign = 1.0 if gap.side == Side.L else -1.0
    n = sign * np.array([-u[1], u[0]])
    return gap.mean_xy + along_m * u + aside_m * n
