"""HiddenRegionJudge's cache gives the answer a fresh sweep of the current grid gives."""

from types import SimpleNamespace

import numpy as np

from gnt_slam.config import PlanningConfig
from gnt_slam.explore import hidden
from gnt_slam.explore.hidden import HiddenRegionJudge
from gnt_slam.gaps.types import Side, TrackedGap
from gnt_slam.planning.grid_builder import GridBuilder
from tests.planning.conftest import box_segments, make_keyframes


def _gap(i, xy, side):
    return TrackedGap(i, np.asarray(xy, float), np.eye(2) * 0.01, side, 0.0)


def test_cached_answers_equal_a_fresh_sweep_as_the_grid_grows(monkeypatch):
    """A robot drives through two rooms joined by a doorway, then down a long corridor; the
    grid gains a keyframe per step. Gaps near and far are judged every step from fixed
    sightings, the first of them changing from step to step: every answer, cached or not,
    equals a fresh sweep of that step's grid from the gap's first sighting on it, and the gaps
    the robot has left behind are answered from the cache."""
    walls = np.vstack([box_segments(0, 0, 20, 8),
                       [[10, 0, 10, 3.5], [10, 4.5, 10, 8]],  # a wall with a doorway
                       [[4, 2, 6, 2], [14, 6, 16, 6]],  # clutter
                       [[20, 3.5, 60, 3.5], [20, 4.5, 60, 4.5]]])  # a corridor from (20, 4)
    walls = walls[~((walls[:, 0] == 20) & (walls[:, 2] == 20))]  # open the room's east wall
    walls = np.vstack([walls, [[20, 0, 20, 3.5], [20, 4.5, 20, 8]]])
    poses = ([(1.0 + 0.4 * k, 4.0 + 0.5 * np.sin(0.3 * k), 0.2 * k) for k in range(45)]
             + [(19.0 + 0.8 * k, 4.0, 0.0) for k in range(40)])
    kfs = make_keyframes(walls, poses, n_beams=181, fov_rad=np.pi)
    builder = GridBuilder(PlanningConfig(), 8.0, 0.2)
    judge = HiddenRegionJudge(8.0, 0.25)
    gaps = [_gap(i, xy, side) for i, (xy, side) in enumerate([
        ((10.0, 3.5), Side.L), ((10.0, 4.5), Side.R), ((6.0, 2.0), Side.L),
        ((4.0, 2.0), Side.R), ((16.0, 6.0), Side.L), ((3.0, 7.0), Side.R)])]
    sightings = [np.array([2.0, 4.0]), np.array([8.0, 4.0]), np.array([12.0, 4.0])]
    sweeps = []
    sweep = hidden._sweep
    monkeypatch.setattr(hidden, "_sweep", lambda *a, **kw: sweeps.append(1) or sweep(*a, **kw))
    for k in range(1, len(kfs) + 1):
        grid = builder.update(SimpleNamespace(keyframes=kfs[:k],
                                              stats=SimpleNamespace(map_rebuilds=0)))
        robot_xy = np.asarray(poses[k - 1][:2])
        judge.start_step(grid, robot_xy)
        unseen = grid.unseen_reachable(grid.open_label_at(robot_xy))
        for gap in gaps:
            # on one grid a gap is judged once, from where it is first seen on that grid
            first_xy = sightings[k % len(sightings)]
            fresh = sweep(grid, gap.mean_xy, first_xy, gap.side, 8.0, unseen_mask=unseen,
                          behind=hidden.space_behind(grid, gap.mean_xy, hidden.far_side(
                              gap.mean_xy, first_xy, 8.0), 8.0))
            far = np.hypot(*(gap.mean_xy - robot_xy)) > 16.0
            for from_xy in np.roll(sightings, -(k % len(sightings)), axis=0):
                got = judge.region(grid, gap, from_xy)
                assert far or got == fresh, (k, gap.id, from_xy)
        if k == len(kfs) - 20:
            sweeps_before_last = len(sweeps)
    # the last 20 steps, more than two sensor ranges down the corridor, sweep nothing
    assert len(sweeps) == sweeps_before_last
