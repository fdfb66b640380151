"""The segment raycaster pairs each wall segment only with the beams in the angle it subtends:
the ranges must equal those of every beam against every segment, to the bit."""

import numpy as np
import pytest

from gnt_slam.sim.raycast import _candidate_pairs, nearby_segments, raycast
from gnt_slam.world import load_world


def _all_pairs(origin_xy, angles_rad, segments_xy, max_range_m):
    """Every beam against every nearby segment (the intersection formula of the module)."""
    ranges = np.full(angles_rad.shape, float(max_range_m))
    segments = nearby_segments(origin_xy, segments_xy, max_range_m)
    if len(segments) == 0:
        return ranges
    a, e = segments[:, :2] - origin_xy, segments[:, 2:] - segments[:, :2]
    cx, cy = np.cos(angles_rad)[:, None], np.sin(angles_rad)[:, None]
    denom = cx * e[:, 1] - cy * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]) / denom
        u = (a[:, 0] * cy - a[:, 1] * cx) / denom
    hit = (np.abs(denom) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
    return np.minimum(np.where(hit, t, np.inf).min(axis=1), max_range_m)


@pytest.mark.parametrize("name", ["office", "maze", "generated:3"])
def test_ranges_equal_every_beam_against_every_segment(name):
    """Random origins, and origins at segment end points and on segments (where the angle a
    segment subtends is ill-conditioned); random bearings and bearings aimed exactly at end
    points (where a beam grazes a segment's end)."""
    world = load_world(name)
    segments = world.segments_xy
    rng = np.random.default_rng(7)
    lo, hi = np.array(world.bounds[:2]), np.array(world.bounds[2:])
    for k in range(60):
        origin = lo + rng.random(2) * (hi - lo)
        if k % 3:
            s = segments[rng.integers(len(segments))]
            origin = s[:2] + rng.choice([0.0, 1.0, rng.random()]) * (s[2:] - s[:2])
            origin = origin + rng.normal(0.0, 1e-4 if k % 3 == 1 else 1e-2, 2)
        ends = segments[rng.integers(len(segments), size=40), :2]
        angles = np.concatenate([rng.uniform(-4.0, 4.0, 200),
                                 np.arctan2(ends[:, 1] - origin[1], ends[:, 0] - origin[0])])
        np.testing.assert_array_equal(raycast(origin, angles, segments, 8.0),
                                      _all_pairs(origin, angles, segments, 8.0))


def test_a_far_segment_is_paired_with_the_few_beams_it_subtends():
    """A 1 m wall 5 m ahead subtends about 11.4 degrees: of 360 beams a degree apart, the
    dozen within it (and not the 360 of the brute force) are paired with it; one across the
    bearing -pi / pi too."""
    angles = np.deg2rad(np.arange(-180.0, 180.0, 1.0))
    start, end = np.array([[5.0, -0.5], [-5.0, 0.5]]), np.array([[5.0, 0.5], [-5.0, -0.5]])
    beam, seg = _candidate_pairs(angles, start, end)
    for m, centre_deg in ((0, 0.0), (1, 180.0)):
        got = np.sort(np.mod(np.rad2deg(angles[beam[seg == m]]) - centre_deg + 180.0, 360.0)
                      - 180.0)
        np.testing.assert_allclose(got, np.arange(-5.0, 6.0))
