"""HiddenRegionJudge's cache gives the answer a fresh sweep of the current grid gives."""

from types import SimpleNamespace

import numpy as np

from gnt_slam.config import PlanningConfig
from gnt_slam.explore import hidden, hidden_judge
from gnt_slam.explore.hidden_judge import HiddenRegionJudge
from gnt_slam.gaps.types import Side, TrackedGap
from gnt_slam.planning.grid_builder import GridBuilder
from tests.planning.conftest import box_segments, make_keyframes


def _gap(i, xy, side):
    return TrackedGap(i, np.asarray(xy, float), np.eye(2) * 0.01, side, 0.0)


_SWEEP_SAMPLES = hidden.sweep_samples


def _fresh(grid, gap, from_xy, unseen):
    """A fresh sweep of the grid (not counted by the tests' sweep counter)."""
    behind = hidden.space_behind(grid, gap.mean_xy, hidden.far_side(gap.mean_xy, from_xy, 8.0),
                                 8.0)
    samples = _SWEEP_SAMPLES(grid, gap.mean_xy, from_xy, gap.side, 8.0)
    return hidden.weigh_samples(grid, samples, unseen, behind)


def _count_sweeps(monkeypatch) -> list:
    sweeps = []
    monkeypatch.setattr(hidden_judge, "sweep_samples",
                        lambda *a, **kw: sweeps.append(1) or _SWEEP_SAMPLES(*a, **kw))
    return sweeps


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
    sweeps = _count_sweeps(monkeypatch)
    for k in range(1, len(kfs) + 1):
        grid = builder.update(SimpleNamespace(keyframes=kfs[:k],
                                              stats=SimpleNamespace(map_rebuilds=0)))
        robot_xy = np.asarray(poses[k - 1][:2])
        judge.start_step(grid, robot_xy)
        unseen = grid.unseen_reachable(grid.open_label_at(robot_xy))
        for gap in gaps:
            # on one grid a gap is judged once, from where it is first seen on that grid
            first_xy = sightings[k % len(sightings)]
            fresh = _fresh(grid, gap, first_xy, unseen)
            far = np.hypot(*(gap.mean_xy - robot_xy)) > 16.0
            for from_xy in np.roll(sightings, -(k % len(sightings)), axis=0):
                got = judge.region(grid, gap, from_xy)
                assert far or got == fresh, (k, gap.id, from_xy)
        if k == len(kfs) - 20:
            sweeps_before_last = len(sweeps)
    # the last 20 steps, more than two sensor ranges down the corridor, sweep nothing
    assert len(sweeps) == sweeps_before_last


def test_a_change_away_from_what_a_leaf_hides_keeps_its_answer(monkeypatch):
    """A seen room with a doorway onto an unseen room; a leaf at the doorway's jamb judged from
    the robot's place. A wall drawn in the seen room behind the robot, inside the leaf's
    16 x 16 m window but away from its sweep, its shadow rays and the unseen room, keeps the
    cached answer (the window was the footprint before); a cell of the unseen room seen keeps
    nothing. Either way the answer is a fresh sweep's."""
    state = np.full((100, 100), -1, dtype=np.int8)
    state[20:60, 20:80] = 100
    state[21:59, 21:50] = 0  # the seen room, x 2.1-5, y 2.1-5.9
    state[21:59, 51:79] = -1  # the unseen room, x 5.1-7.9
    state[35:45, 50] = -1  # its doorway in the wall x = 5.0-5.1, y 3.5-4.5
    from gnt_slam.planning.occupancy import OccupancyGrid

    def grid(version, *edits, grown_cells=0):
        """The grid of ``version``; ``grown_cells``: grown by as many cells on every side."""
        s = state.copy()
        for rows, cols, value in edits:
            s[rows, cols] = value
        s = np.pad(s, grown_cells, constant_values=-1)
        return OccupancyGrid(s, np.full(2, -0.1 * grown_cells), 0.1, 0.3, version=version)

    robot_xy = np.array([4.0, 4.0])
    gap = _gap(7, (5.05, 4.55), Side.L)  # the upper jamb seen from the room
    judge = HiddenRegionJudge(8.0, 0.25)
    sweeps = _count_sweeps(monkeypatch)

    def judged(g):
        judge.start_step(g, robot_xy)
        got = judge.region(g, gap, robot_xy)
        assert got == _fresh(g, gap, robot_xy, g.unseen_reachable(g.open_label_at(robot_xy)))
        space = judge.space(g, gap, robot_xy)  # and the space behind, in this grid's cells
        fresh = hidden.space_behind(g, gap.mean_xy, hidden.far_side(gap.mean_xy, robot_xy, 8.0),
                                    8.0)
        assert (space.lo_in(g) == fresh.lo_in(g)).all() and (space.mask == fresh.mask).all()
        return got

    first = judged(grid(1))
    assert first.unseen_m2 > 1.0 and len(sweeps) == 1
    judged(grid(2, (25, 23, 100)))  # a post drawn at (2.3, 2.5), behind the robot
    assert len(sweeps) == 1  # the answer kept
    patch = (np.s_[40:43], np.s_[52:55], 0)
    judged(grid(3, patch))  # a patch of the unseen room seen
    assert len(sweeps) == 2
    # a patch of the unseen room seen away from the sweep (its lower corner): the space behind
    # the gap is found again, the sweep's samples are weighed against it, none swept again
    corner = (np.s_[22:25], np.s_[70:73], 0)
    judged(grid(4, patch, corner))
    assert len(sweeps) == 2
    # ... and so after the grid grew (its cells renumbered) and another patch there was seen
    seen = (patch, corner, (np.s_[22:25], np.s_[60:63], 0))
    judged(grid(5, *seen, grown_cells=16))
    # grown alone: the sweep's samples kept (map-frame points), weighed on the new cells
    judged(grid(6, *seen, grown_cells=24))
    assert len(sweeps) == 2
