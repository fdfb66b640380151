"""The hidden regions of the tracked gaps, judged once and kept while the grid allows
(``explore.hidden`` says what a gap hides; this module, when it must be judged again)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gnt_slam.explore.hidden import (
    HiddenRegion,
    SpaceBehind,
    SweptSamples,
    far_side,
    space_behind_and_seeds,
    sweep_samples,
    weigh_samples,
)
from gnt_slam.gaps.types import TrackedGap
from gnt_slam.planning.grid_changes import BlockFootprint, CellChanges
from gnt_slam.planning.grid_layers import dilate8


@dataclass
class _Judged:
    """A cached answer, the inputs of its sweep, and what it depends on."""

    version: int  # the grid it holds for
    region: HiddenRegion
    inputs: tuple  # tangent point and viewpoint of the sweep
    samples: SweptSamples | None
    swept: BlockFootprint  # the cells the sweep read
    behind: SpaceBehind
    around: BlockFootprint  # the cells the space behind depends on


class HiddenRegionJudge:
    """Hidden regions of the tracked gaps, cached per gap: a leaf the robot no longer sees is
    judged from its last sighting, and its answer can only change where the grid changed.
    Between full rebuilds (loop closures) the grid changes only within sensor reach of the
    robot's new keyframes, so a cached answer for a gap farther than two sensor ranges from the
    robot stays valid: the per-step cost follows the gaps near the robot, not every leaf of
    the tree. Nearer, the answer for the same sweep (a leaf judged from its last sighting:
    the same tangent point and viewpoint) stays valid while no cell it depends on changed in
    a later grid (its footprints, kept as 8 x 8 lattice blocks, ``planning.grid_changes``):
    exactly the answer a recomputation would give, at the cost of a look-up. The footprint
    is in two parts, the cells the sweep read (``read`` of ``hidden.sweep_samples``) and those
    the space behind the gap depends on (:meth:`_around`): the space behind is a component of the
    unknown, whose edge moves wherever the robot looks, so when only the second part changed
    the space behind is found again and the sweep's unknown samples weighed against it,
    without a new sweep. (The footprint was the whole window, the tangent point +- r_max,
    until cluttered plans showed its cost: on g4s_y2 a new grid re-judged some twenty hidden
    leaves, each because some cell of its 16 x 16 m window had changed.) On one grid a gap is
    judged once, from where it was first seen on that grid, and again only when its tangent
    point moved more than the key's quarter metre (not whenever it crosses a quantisation
    boundary): what a gap hides changes with the map."""

    def __init__(self, r_max_m: float, min_hidden_area_m2: float, shadow: bool = True):
        self.r_max_m = r_max_m
        self.min_hidden_area_m2 = min_hidden_area_m2
        self.shadow = shadow  # only the occluder's shadow counts (in_shadow)
        self._epoch = None
        self._cache: dict[tuple, _Judged] = {}
        self._robot_xy = np.zeros(2)
        self._changes = CellChanges()
        # per gap: the grid version it was last judged on, its tangent point then, the answer
        self._latest: dict[int, tuple[int, np.ndarray, _Judged]] = {}

    def start_step(self, grid, robot_xy: np.ndarray) -> None:
        """Call once a step with the current grid and robot position."""
        epoch = getattr(grid, "epoch", None)
        if epoch != self._epoch:
            self._epoch, self._cache, self._latest = epoch, {}, {}
        self._robot_xy = np.asarray(robot_xy, dtype=float)[:2]
        self._unseen = grid.unseen_reachable(grid.open_label_at(self._robot_xy))
        # the layers a sweep reads, and what they read outside the grid: unknown, open
        self._changes.observe(grid.version, grid.origin_xy, grid.resolution_m,
                              (grid.state, grid.open, self._unseen), (-1, True, True))

    def region(self, grid, gap: TrackedGap, from_xy: np.ndarray) -> HiddenRegion:
        return self._judged(grid, gap, from_xy).region

    def gain_m2(self, grid, gap: TrackedGap, from_xy: np.ndarray, whole_space: bool = False
                ) -> float:
        """A leaf's worth for the chase: the unseen area its occluder's shadow hides, or with
        ``whole_space`` (``gnt.chase.leaf_gain_behind``) the whole unknown space behind its gap
        within sensor range, a frontier's measure (``explore.frontier_targets``), so that both
        kinds of target are weighed by one measure."""
        judged = self._judged(grid, gap, from_xy)
        if not whole_space:
            return judged.region.unseen_m2
        return max(judged.region.unseen_m2,
                   float(judged.behind.mask.sum()) * grid.resolution_m ** 2)

    def space(self, grid, gap: TrackedGap, from_xy: np.ndarray) -> SpaceBehind:
        """The unknown space behind the gap (:func:`space_behind`) its region was judged on."""
        return self._judged(grid, gap, from_xy).behind

    def _judged(self, grid, gap: TrackedGap, from_xy: np.ndarray) -> _Judged:
        # a few centimetres of filter motion or robot travel do not change what a gap hides:
        # the key is quantised (half a grid cell for the gap, a quarter metre for the robot)
        q_gap, q_robot = 0.5 * grid.resolution_m, 0.25
        latest = self._latest.get(gap.id)
        if (latest is not None and latest[0] == grid.version
                and float(np.hypot(*(gap.mean_xy - latest[1]))) <= q_robot):
            # judged on this grid already: what the gap hides changes with the map (the
            # robot's few decimetres between two keyframes move the shadow's edge, not
            # what lies in it)
            return latest[2]
        key = (gap.id, *np.round(gap.mean_xy / q_gap), *np.round(from_xy[:2] / q_robot))
        hit = self._cache.get(key)
        inputs = (*gap.mean_xy, *from_xy[:2])
        judged = None
        if hit is not None:
            far = float(np.hypot(*(gap.mean_xy - self._robot_xy))) > 2.0 * self.r_max_m
            if hit.version == grid.version or far:
                judged = hit
            elif hit.inputs == inputs and not self._changed(grid, hit.version, hit.swept):
                # the same sweep (a leaf judged from its last sighting) over unchanged cells
                judged = hit
                if self._changed(grid, hit.version, hit.around):
                    # ... but the unknown behind the gap changed: weigh the same samples
                    behind, seed_box_rc = self._space_behind(grid, gap, from_xy)
                    region = weigh_samples(grid, hit.samples, self._unseen, behind)
                    judged = _Judged(grid.version, region, inputs, hit.samples, hit.swept,
                                     behind, self._around(grid, behind, seed_box_rc))
                # the answer a recomputation on this grid gives, and kept as one
                judged.version = grid.version
        if judged is None:
            behind, seed_box_rc = self._space_behind(grid, gap, from_xy)
            read: list[tuple[np.ndarray, np.ndarray]] = []
            samples = sweep_samples(grid, gap.mean_xy, from_xy, gap.side, self.r_max_m,
                                    shadow=self.shadow, read=read)
            region = weigh_samples(grid, samples, self._unseen, behind)
            judged = _Judged(grid.version, region, inputs, samples, self._changes.blocks(read),
                             behind, self._around(grid, behind, seed_box_rc))
        self._cache[key] = judged
        self._latest[gap.id] = (grid.version, gap.mean_xy.copy(), judged)
        return judged

    def _space_behind(self, grid, gap: TrackedGap, from_xy: np.ndarray):
        far_xy = far_side(gap.mean_xy, from_xy, self.r_max_m)
        return space_behind_and_seeds(grid, gap.mean_xy, far_xy, self.r_max_m)

    def _around(self, grid, behind: SpaceBehind, seed_box_rc: np.ndarray) -> BlockFootprint:
        """The cells the space behind the gap depends on, as lattice blocks: the space itself
        and the cells round it (a change inside splits it, one beside it joins it to another
        component), and the box its seeds were searched in (a new free cell there seeds
        another component). No change elsewhere in the window changes it."""
        box = np.ones(tuple(seed_box_rc[1] - seed_box_rc[0]), dtype=bool)
        return self._changes.blocks(windows=[(behind.lo_in(grid), dilate8(behind.mask)),
                                             (seed_box_rc[0], box)])

    def _changed(self, grid, version: int, footprint: BlockFootprint) -> bool:
        """A grid after ``version`` changed a cell of the footprint (True if unsure: the grid
        is not the one ``start_step`` saw)."""
        if self._changes.version != grid.version:
            return True
        return self._changes.changed_since(version, footprint)

    def seen_fraction(self, grid, gap: TrackedGap, from_xy: np.ndarray) -> float:
        """The tree's primitive test: the map has seen the region, or it hides less unseen
        area than ``min_hidden_area_m2`` (a faux gap: nothing worth a chase is behind it)."""
        region = self.region(grid, gap, from_xy)
        if region.unseen_m2 < self.min_hidden_area_m2:
            return 1.0
        return region.seen_fraction
