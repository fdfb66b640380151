"""Coverage: convex room from its centre is 1, walls block sight, an L-shaped room against the
exact area of its visibility polygons."""

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from gnt_slam.config import LaserConfig
from gnt_slam.eval.coverage import (
    DEFAULT_RESOLUTION_M,
    CoverageTracker,
    coverage_from_trajectory,
)
from gnt_slam.world import load_world, world_from_dict

L_ROOM = {"boundary": [[0, 0], [6, 0], [6, 2], [2, 2], [2, 6], [0, 6], [0, 0]],
          "start": [4.0, 1.0, 0.0]}  # two 2 m wide arms meeting at the reflex corner (2, 2)
ROOM = {"boundary": [[0, 0], [6, 0], [6, 5], [0, 5], [0, 0]], "start": [3.0, 2.5, 0.0]}


def test_convex_room_seen_from_centre_is_fully_covered():
    world = world_from_dict(ROOM)
    full = CoverageTracker(world, LaserConfig(fov_rad=2 * np.pi, n_beams=360))
    assert full.update(world.start) == 1.0
    half = CoverageTracker(world, LaserConfig())  # 180 deg: facing +x sees half the room
    assert half.update(world.start) == pytest.approx(0.5, abs=0.02)
    assert half.update(np.array([3.0, 2.5, np.pi])) == 1.0


def test_short_range_covers_a_disc():
    world = world_from_dict(ROOM)
    cov = CoverageTracker(world, LaserConfig(fov_rad=2 * np.pi, max_range_m=1.0))
    area = cov.update(world.start) * cov.n_reachable * cov.resolution_m**2
    assert area == pytest.approx(np.pi, rel=0.03)


def test_wall_blocks_line_of_sight_and_unreachable_space_is_excluded():
    doc = {**ROOM, "obstacles": [[[3.9, -1], [4.1, -1], [4.1, 6], [3.9, 6], [3.9, -1]]],
           "start": [1.5, 2.5, 0.0]}
    world = world_from_dict(doc)  # the wall cuts the room: the right part is unreachable
    cov = CoverageTracker(world, LaserConfig(fov_rad=2 * np.pi))
    assert cov.n_reachable * cov.resolution_m**2 == pytest.approx(3.9 * 5, rel=0.05)
    assert cov.update(world.start) == 1.0


def l_room_visible_polygon(x_m: float, y_m: float) -> Polygon:
    """The exact visibility polygon of L_ROOM from (x, y) in its horizontal arm (x > 2, y < 2),
    by hand: the whole arm (convex) plus the triangle of the vertical arm left of the line from
    the pose through the reflex corner (2, 2), which meets the left wall x = 0 at y0."""
    y0_m = 2.0 + 2.0 * (2.0 - y_m) / (x_m - 2.0)
    assert y0_m <= 6.0
    return Polygon([(0, 0), (6, 0), (6, 2), (2, 2), (0, y0_m)])


def field_of_view_half_plane(x_m: float, y_m: float, theta_rad: float) -> Polygon:
    """The points in front of the pose (a 180 degree field of view), as a big rectangle."""
    xy = np.array([x_m, y_m])
    ahead = 20.0 * np.array([np.cos(theta_rad), np.sin(theta_rad)])
    left = np.array([-ahead[1], ahead[0]])
    return Polygon([xy - left, xy + left, xy + left + ahead, xy - left + ahead])


def test_coverage_of_an_l_shaped_room_is_the_exact_visible_area():
    """Coverage after each pose of a trajectory equals the area of the union of the exact
    visibility polygons (cut to the range disc and the field of view) over the area of the
    room, by shapely: an independent computation (no rays, no raster). The reflex corner hides
    part of the room, the 4 m range and the 180 degree field of view bite."""
    world = world_from_dict(L_ROOM)
    room = Polygon(L_ROOM["boundary"])
    assert room.area == pytest.approx(20.0)
    # the raster's free cells are those no wall touches: the room shrunk by one cell (0.05 m)
    free = room.buffer(-DEFAULT_RESOLUTION_M, join_style="mitre")
    laser = LaserConfig(fov_rad=np.pi, max_range_m=4.0)
    poses = np.array([[5.0, 1.0, np.pi], [4.0, 1.0, 0.0], [3.0, 0.5, np.pi / 2]])
    tracker = CoverageTracker(world, laser)
    incremental = [tracker.update(T) for T in poses]
    seen, expected = Polygon(), []
    for x, y, theta in poses:
        disc = Point(x, y).buffer(laser.max_range_m, quad_segs=256)
        visible = l_room_visible_polygon(x, y) & disc & field_of_view_half_plane(x, y, theta)
        seen = seen | (visible & free)
        expected.append(seen.area / free.area)
    assert 0.3 < expected[0] < expected[1] < expected[2] < 1.0  # each pose adds area
    # cell centres against exact areas: the cells cut by the polygons' edges differ
    np.testing.assert_allclose(incremental, expected, atol=0.002)
    np.testing.assert_allclose(coverage_from_trajectory(world, laser, poses), expected,
                               atol=0.002)


def test_raster_world_uses_its_own_resolution():
    world = load_world("apartment")
    cov = CoverageTracker(world, LaserConfig())
    assert cov.resolution_m == world.raster.resolution_m
    assert 0.0 < cov.update(world.start) < 1.0


def test_a_world_too_big_for_the_memory_budget_is_refused_before_allocating():
    from gnt_slam.errors import WorldError

    huge = {"boundary": [[0, 0], [2000, 0], [2000, 2000], [0, 2000], [0, 0]],
            "start": [1.0, 1.0, 0.0]}
    world = world_from_dict(huge)
    with pytest.raises(WorldError, match=r"2000 x 2000 m.*budget of 4,096 MiB"):
        CoverageTracker(world, LaserConfig(), memory_budget_mib=4096)


def test_raster_coverage_matches_the_polygon_of_the_same_cells():
    """The same free cells as a raster world (grid raycaster) and as polygons (segment
    raycaster): the coverage after a short trajectory agrees within half a percent."""
    from gnt_slam.sim.raycast import SegmentRaycaster

    world = load_world("apartment")
    poses = [world.start + [0.3 * k, 0.0, 0.4 * k] for k in range(8)]
    poses = [T for T in poses if world.is_free(T[None, :2], 0.2)[0]]
    grid = CoverageTracker(world, LaserConfig())
    segments = CoverageTracker(world, LaserConfig(), raycaster=SegmentRaycaster(world.segments_xy))
    for T in poses:
        a, b = grid.update(T), segments.update(T)
    assert len(poses) >= 3 and a > 0.05
    assert a == pytest.approx(b, abs=0.005)
