"""Known-answer scenes for the map-based gap sensor (rho(theta), sides, faux gaps)."""

import numpy as np
import pytest

from gnt_slam.config import GapConfig
from gnt_slam.gaps.types import Side
from gnt_slam.gaps.visibility import GapDetector, visibility
from gnt_slam.slam.point_map import PointMap

ROBOT_RADIUS_M = 0.2


def _ahead(detections, T, max_angle_rad=np.pi / 2):
    """Detections within +-max_angle of the heading (the rear is the map's unseen extent)."""
    rel = np.array([np.cos(d.bearing_rad - T[2]) for d in detections])
    return [d for d, c in zip(detections, rel, strict=True) if c > np.cos(max_angle_rad)]


def test_rho_is_min_range_per_bin_and_rmax_where_empty():
    points = np.array([[2.0, 0.01], [3.0, 0.02], [0.0, 1.5], [0.0, -9.0], [0.05, 0.0]])
    vis = visibility(np.zeros(3), points, np.radians(1.0), 8.0, 0.2)
    assert len(vis.rho_m) == 360
    assert vis.rho_m[0] == pytest.approx(np.hypot(2.0, 0.01))
    assert vis.point_index[0] == 0
    assert vis.rho_m[90] == pytest.approx(1.5)
    assert vis.rho_m[270] == 8.0  # beyond r_max: empty
    assert np.count_nonzero(vis.rho_m < 8.0) == 2  # the point inside the robot body is ignored


def test_rho_bearings_are_relative_to_heading():
    points = np.array([[0.0, 2.0]])
    vis = visibility(np.array([0.0, 0.0, np.pi / 2]), points, np.radians(1.0), 8.0, 0.2)
    assert vis.rho_m[0] == pytest.approx(2.0)


def test_single_bin_hole_is_filled_not_a_pair_of_gaps():
    angles = np.radians(np.r_[0:40, 41:80] + 0.5)  # one empty bin at 40 deg
    points = 3.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    cfg = GapConfig(hole_fill_bins=1)
    vis = visibility(np.zeros(3), points, cfg.theta_d_rad, cfg.r_max_m, 0.2, cfg.hole_fill_bins)
    assert vis.rho_m[40] == pytest.approx(3.0)
    dets = GapDetector(cfg, ROBOT_RADIUS_M).detect(np.zeros(3), PointMap(points))
    assert len(dets) == 2  # only the two ends of the arc
    assert {d.side for d in dets} == {Side.L, Side.R}


def test_l_corridor_corner_gap_has_side_l(scenes):
    segs = scenes.l_corridor()
    poses = [(x, 0.0, 0.0) for x in np.arange(0.0, 2.01, 0.4)]
    point_map = scenes.scan_map(segs, poses, noise_m=0.01, seed=1)
    T = np.array([2.0, 0.0, 0.0])
    dets = _ahead(GapDetector(GapConfig(), ROBOT_RADIUS_M).detect(T, point_map), T)
    assert len(dets) == 1
    (corner,) = dets
    # map points are discs of point_radius_m, so the tangent is the corner to within two radii
    assert np.linalg.norm(corner.tangent_xy - [4.0, 1.0]) < 2 * GapConfig().point_radius_m
    assert corner.side == Side.L  # the side corridor opens to the left of the corner
    assert corner.passable
    assert corner.depth_m > 1.0
    assert corner.far_xy[0] > 4.0  # the far side is inside the side corridor


def test_straight_corridor_shorter_than_rmax_has_no_gap_ahead(scenes):
    segs = scenes.straight_corridor(6.0)
    poses = [(x, 0.0, 0.0) for x in np.arange(0.0, 1.01, 0.2)]
    point_map = scenes.scan_map(segs, poses, noise_m=0.01, seed=2)
    T = np.array([1.0, 0.0, 0.0])
    assert _ahead(GapDetector(GapConfig(), ROBOT_RADIUS_M).detect(T, point_map), T) == []


def test_straight_corridor_longer_than_rmax_has_faux_gaps_at_visible_wall_ends(scenes):
    segs = scenes.straight_corridor(20.0)
    poses = [(x, 0.0, 0.0) for x in np.arange(0.0, 1.01, 0.2)]
    point_map = scenes.scan_map(segs, poses, noise_m=0.01, seed=3)
    T = np.array([1.0, 0.0, 0.0])
    dets = _ahead(GapDetector(GapConfig(), ROBOT_RADIUS_M).detect(T, point_map), T)
    assert len(dets) == 2
    by_side = {d.side: d for d in dets}
    assert set(by_side) == {Side.L, Side.R}
    assert by_side[Side.L].tangent_xy[1] == pytest.approx(1.0, abs=0.05)  # north wall end
    assert by_side[Side.R].tangent_xy[1] == pytest.approx(-1.0, abs=0.05)
    for d in dets:
        # where the seen wall ends (or thins out to single far beams): far ahead, and the far
        # side lies further along the same wall or in unseen space
        assert 6.0 < np.linalg.norm(d.tangent_xy - T[:2]) < 8.0
        assert d.far_xy[0] > d.tangent_xy[0]


def test_rear_of_a_180_degree_map_is_unseen_space_with_edge_gaps(scenes):
    segs = scenes.straight_corridor(6.0)
    point_map = scenes.scan_map(segs, [(1.0, 0.0, 0.0)])
    dets = GapDetector(GapConfig(), ROBOT_RADIUS_M).detect(np.array([1.0, 0.0, 0.0]), point_map)
    assert len(dets) == 2  # one at each edge of the field of view, none in the empty rear
    assert all(abs(abs(d.bearing_rad) - np.pi / 2) < np.radians(5) for d in dets)


def test_narrow_slot_is_unpassable():
    # a wall y = 2 with a 0.3 m slot at x in [0, 0.3]; behind it a far wall y = 5
    xs = np.r_[np.arange(-3.0, 0.0, 0.02), np.arange(0.3, 3.0, 0.02)]
    wall = np.column_stack([xs, np.full_like(xs, 2.0)])
    far_x = np.arange(-0.2, 0.6, 0.02)
    far = np.column_stack([far_x, np.full_like(far_x, 5.0)])
    point_map = PointMap(np.vstack([wall, far]))
    T = np.array([0.15, 0.0, np.pi / 2])
    dets = GapDetector(GapConfig(), ROBOT_RADIUS_M).detect(T, point_map)
    slot = [d for d in dets if abs(d.tangent_xy[1] - 2.0) < 0.05 and abs(d.tangent_xy[0]) < 0.5]
    assert len(slot) == 2
    assert not any(d.passable for d in slot)


def test_t_junction_gap_set_is_exact_and_in_anticlockwise_order(scenes):
    """From (2, 0) facing east, with a map scanned from x = 0..2 (180 degree laser): the west
    jamb of the north opening (4, 1) hides the side corridor on its left (L), its far side on
    the side corridor's east wall x = 5.5; the map's rear edge ends both walls at x = 0 (north
    R, south L); the corridor is longer than the range, so each wall thins out into faux gaps
    that mirror each other across y = 0 (the scene is symmetric but for the opening). Nothing
    else: the east jamb (5.5, 1) is a convex corner seen from inside, no discontinuity."""
    segs = scenes.t_junction()
    poses = [(x, 0.0, 0.0) for x in np.arange(0.0, 2.01, 0.4)]
    point_map = scenes.scan_map(segs, poses)
    T = np.array([2.0, 0.0, 0.0])
    dets = GapDetector(GapConfig(), ROBOT_RADIUS_M).detect(T, point_map)
    rel = [(d.bearing_rad - T[2]) % (2 * np.pi) for d in dets]
    assert rel == sorted(rel)
    tol_m = 2 * GapConfig().point_radius_m
    corner = [d for d in dets if np.hypot(*(d.tangent_xy - [4.0, 1.0])) < tol_m]
    rear = {d.side: d for d in dets if abs(d.tangent_xy[0]) < tol_m}
    faux = [d for d in dets if d.tangent_xy[0] > 6.0]
    assert len(corner) == 1 and len(rear) == 2 and len(corner) + len(rear) + len(faux) == len(dets)
    assert corner[0].side == Side.L and corner[0].far_xy[0] == pytest.approx(5.5, abs=tol_m)
    assert rear[Side.R].tangent_xy[1] == pytest.approx(1.0, abs=tol_m)
    assert rear[Side.L].tangent_xy[1] == pytest.approx(-1.0, abs=tol_m)
    north = sorted((d.tangent_xy[0], d.side) for d in faux if d.tangent_xy[1] > 0)
    south = sorted((d.tangent_xy[0], d.side) for d in faux if d.tangent_xy[1] < 0)
    assert north and all(side == Side.L for _, side in north)
    assert all(side == Side.R for _, side in south)
    np.testing.assert_allclose([x for x, _ in north], [x for x, _ in south], atol=tol_m)
    for d in faux:  # within range, the far side further along the same wall
        assert abs(abs(d.tangent_xy[1]) - 1.0) < tol_m and d.far_xy[0] > d.tangent_xy[0]
        assert np.hypot(*(d.tangent_xy - T[:2])) < GapConfig().r_max_m
