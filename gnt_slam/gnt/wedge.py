"""Sample points of the space a gap hides, for map-aware primitives.

Side convention (as :class:`gnt_slam.gaps.types.Side`): seen from the robot looking at the
tangent point, ``L`` means the occluded region lies to the left of it, i.e. at larger
anticlockwise bearing; ``R`` at smaller bearing. The hidden space is the wedge with its apex at
the tangent point, between the line of sight continued beyond the tangent point and that ray
turned by ``span_rad`` towards the occluded side (anticlockwise for L, clockwise for R),
clipped to ``r_max_m`` from the robot: what the gap sensor would cover if the occluder were not
there. The mission computes ``seen_fraction = grid.known_mask(points).mean()``.
"""

from __future__ import annotations

import math

import numpy as np

from gnt_slam.gaps.types import Side


class WedgeError(ValueError):
    """Bad arguments for an occluded wedge."""


def occluded_wedge_points(
    tangent_xy: np.ndarray,
    robot_xy: np.ndarray,
    side: Side | str,
    r_max_m: float,
    spacing_m: float,
    span_rad: float = math.pi / 2,
) -> np.ndarray:
    """(N, 2) points, roughly ``spacing_m`` apart, covering the occluded wedge (map frame).

    Empty (0, 2) when the tangent point is at or beyond ``r_max_m`` (nothing behind it lies
    within the sensor horizon) or coincides with the robot."""
    if spacing_m <= 0.0 or r_max_m <= 0.0 or not 0.0 < span_rad <= math.pi:
        raise WedgeError(f"need spacing_m > 0, r_max_m > 0, 0 < span_rad <= pi; got "
                         f"{spacing_m}, {r_max_m}, {span_rad}")
    tangent_xy = np.asarray(tangent_xy, dtype=float).reshape(2)
    robot_xy = np.asarray(robot_xy, dtype=float).reshape(2)
    sight = tangent_xy - robot_xy
    dist_m = float(np.hypot(*sight))
    if dist_m < 1e-9 or dist_m >= r_max_m:
        return np.empty((0, 2))
    turn = 1.0 if Side(side) is Side.L else -1.0  # L: anticlockwise from the line of sight
    heading = math.atan2(sight[1], sight[0])
    # apex-centred rings r_k, each with about arc_length / spacing samples (uniform density)
    radii = np.arange(1, math.floor(r_max_m / spacing_m) + 1) * spacing_m
    counts = np.maximum(1, np.ceil(radii * span_rad / spacing_m)).astype(int) + 1
    ring = np.repeat(np.arange(radii.size), counts)
    first = np.cumsum(counts) - counts
    frac = (np.arange(ring.size) - first[ring]) / (counts[ring] - 1)
    angle = heading + turn * span_rad * frac
    points = tangent_xy + radii[ring, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    keep = np.hypot(*(points - robot_xy).T) <= r_max_m
    return points[keep]
