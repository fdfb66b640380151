"""Coverage: convex room from its centre is 1, walls block sight, incremental == batch."""

import numpy as np
import pytest

from gnt_slam.config import LaserConfig
from gnt_slam.eval.coverage import CoverageTracker, coverage_from_trajectory
from gnt_slam.world import load_world, world_from_dict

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


def test_incremental_equals_batch_on_a_trajectory():
    world = load_world("paper_corridor")
    laser = LaserConfig()
    xs = np.linspace(1.0, 11.0, 25)
    poses = np.column_stack([xs, np.full_like(xs, 0.8), np.linspace(0, 1.5, 25)])
    tracker = CoverageTracker(world, laser)
    incremental = [tracker.update(T) for T in poses]
    batch = coverage_from_trajectory(world, laser, poses)
    np.testing.assert_array_equal(incremental, batch)
    assert np.all(np.diff(incremental) >= 0.0)
    assert 0.2 < incremental[-1] < 0.9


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
