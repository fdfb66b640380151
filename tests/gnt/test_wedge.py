"""The occluded wedge behind a gap's tangent point, and the L/R convention."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gnt_slam.gaps.types import Side
from gnt_slam.gnt import occluded_wedge_points
from gnt_slam.gnt.wedge import WedgeError


def bearings_from(robot_xy, points_xy):
    d = points_xy - robot_xy
    return np.arctan2(d[:, 1], d[:, 0])


def test_left_wedge_lies_at_larger_bearing_beyond_the_tangent_point():
    robot, tangent = np.zeros(2), np.array([2.0, 0.0])
    pts = occluded_wedge_points(tangent, robot, Side.L, 6.0, 0.1)
    assert pts.shape[1] == 2 and len(pts) > 100
    assert np.all(pts[:, 1] >= -1e-9)  # left of the line of sight (anticlockwise)
    assert np.all(pts[:, 0] >= 2.0 - 1e-9)  # behind the tangent point
    assert np.all(np.hypot(*pts.T) <= 6.0 + 1e-9)
    assert np.all(bearings_from(robot, pts) >= -1e-9)
    # the quarter disc of radius 4 around the tangent point, clipped to r_max from the robot
    area = (len(pts) * 0.1**2)
    assert 0.5 * math.pi * 4**2 / 4 < area < 1.5 * math.pi * 4**2 / 4


def test_right_wedge_mirrors_the_left_one():
    robot, tangent = np.array([1.0, 1.0]), np.array([1.0, 3.0])
    left = occluded_wedge_points(tangent, robot, "L", 5.0, 0.2)
    right = occluded_wedge_points(tangent, robot, "R", 5.0, 0.2)
    mirrored = right.copy()
    mirrored[:, 0] = 2.0 - mirrored[:, 0]  # reflect across the line of sight x = 1
    np.testing.assert_allclose(np.sort(left, axis=0), np.sort(mirrored, axis=0), atol=1e-9)
    assert np.all(right[:, 0] >= 1.0 - 1e-9)  # looking along +y, right is +x


@settings(max_examples=50, deadline=None)
@given(
    tangent=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    side=st.sampled_from(["L", "R"]),
    r_max=st.floats(1.0, 8.0),
)
def test_wedge_points_respect_side_and_horizon(tangent, side, r_max):
    robot, tangent = np.array([0.5, -0.5]), np.array(tangent)
    pts = occluded_wedge_points(tangent, robot, side, r_max, 0.25)
    dist = np.hypot(*(tangent - robot))
    if dist >= r_max or dist < 1e-6:
        assert pts.shape == (0, 2)
        return
    sight = (tangent - robot) / dist
    rel = pts - tangent
    cross = sight[0] * rel[:, 1] - sight[1] * rel[:, 0]
    assert np.all((cross if side == "L" else -cross) >= -1e-9)
    assert np.all(rel @ sight >= -1e-9)
    assert np.all(np.hypot(*(pts - robot).T) <= r_max + 1e-9)


def test_gap_at_the_horizon_hides_nothing_within_it():
    assert occluded_wedge_points([8.0, 0.0], [0.0, 0.0], "L", 8.0, 0.1).shape == (0, 2)


@pytest.mark.parametrize("kwargs", [{"spacing_m": 0.0}, {"r_max_m": -1.0}, {"span_rad": 4.0}])
def test_bad_arguments_raise(kwargs):
    args = {"tangent_xy": [1.0, 0.0], "robot_xy": [0.0, 0.0], "side": "L", "r_max_m": 5.0,
            "spacing_m": 0.1} | kwargs
    with pytest.raises(WedgeError):
        occluded_wedge_points(**args)
