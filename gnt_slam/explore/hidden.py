"""What a gap hides, judged from the robot's own occupancy grid (never the true world).

The hidden region of a gap is the wedge with its apex at the tangent point, from the line of
sight carried on past it to that line turned by ``span_rad`` towards the occluded side (as
:func:`gnt_slam.gnt.wedge.occluded_wedge_points`). It is swept by rays from the tangent point
that run ``r_max`` (what the robot would see from there) and stop at their first wall cell, so
space behind other walls, never observable through this gap, does not count. Two numbers come
out of one sweep:

- ``seen_fraction``: the share of the swept samples the map has observed (map-aware
  primitives: at ``seen_fraction_primitive`` the leaf is primitive);
- ``unseen_m2``: the unknown area the sweep covers that the robot can reach (the unknown cells
  of its open component, OccupancyGrid.open_labels: passability), each sample weighted by the
  area of its polar cell ``r dtheta dr`` -- the expected gain of chasing the gap (next-best-view
  utility, Gonzalez-Banos & Latombe, IJRR 2002) and the test of a faux gap: a jagged wall,
  clutter or a doubled wall hides almost nothing, whatever its depth jump looks like.

Sampling at half the grid resolution never skips a wall cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gnt_slam.gaps.types import Side, TrackedGap
from gnt_slam.planning.grid_changes import CellChanges, Footprint

N_RAYS = 24
SPAN_RAD = math.pi / 2


@dataclass(frozen=True)
class HiddenRegion:
    seen_fraction: float  # observed share of the swept region (1 when nothing is hidden)
    unseen_m2: float  # unknown area in the swept region [m^2]


NOTHING_HIDDEN = HiddenRegion(1.0, 0.0)


def hidden_region(
    grid,
    tangent_xy: np.ndarray,
    robot_xy: np.ndarray,
    side: Side,
    r_max_m: float,
    span_rad: float = SPAN_RAD,
    n_rays: int = N_RAYS,
    unseen_mask: np.ndarray | None = None,
) -> HiddenRegion:
    """The region a gap seen from ``robot_xy`` hides (module docstring). With ``unseen_mask``
    (the grid's unknown cells the robot can reach, OccupancyGrid.unseen_reachable) only those
    count as unseen area."""
    return _sweep(grid, tangent_xy, robot_xy, side, r_max_m, span_rad, n_rays, unseen_mask)[0]


def _sweep(grid, tangent_xy, robot_xy, side, r_max_m, span_rad=SPAN_RAD, n_rays=N_RAYS,
           unseen_mask=None) -> tuple[HiddenRegion, np.ndarray]:
    """:func:`hidden_region` and its footprint: the cells [row, col] it read, each ray up to
    and including its first wall sample (what lies beyond cannot change the answer)."""
    sight = np.asarray(tangent_xy, float) - np.asarray(robot_xy, float)[:2]
    if float(np.hypot(*sight)) < 1e-6:
        return NOTHING_HIDDEN, np.zeros((0, 2), dtype=np.int64)
    turn = 1.0 if side == Side.L else -1.0
    angles = math.atan2(sight[1], sight[0]) + turn * span_rad * np.linspace(0.0, 1.0, n_rays)
    step_m = 0.5 * grid.resolution_m
    radii = np.arange(2.0 * grid.resolution_m, r_max_m, step_m)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    points = np.asarray(tangent_xy, float) + radii[None, :, None] * dirs[:, None, :]
    cells = grid.world_to_cell(points.reshape(-1, 2))
    inside = grid.in_bounds(cells)
    state = np.full(len(cells), -1, dtype=np.int8)  # outside the grid: unknown
    state[inside] = grid.state[cells[inside, 0], cells[inside, 1]]
    state = state.reshape(points.shape[:2])
    reachable = np.ones(len(cells), dtype=bool)  # beyond the grid: unknown, open as far as known
    if unseen_mask is not None:
        reachable[inside] = unseen_mask[cells[inside, 0], cells[inside, 1]]
    reachable = reachable.reshape(points.shape[:2])
    known = state != -1
    wall = state == 100
    walls_before = np.cumsum(wall, axis=1)
    region = walls_before == 0  # each ray up to its first wall sample
    footprint = cells[(walls_before - wall == 0).ravel()]  # ... and that sample
    if not region.any():
        return NOTHING_HIDDEN, footprint
    d_theta = span_rad / max(n_rays - 1, 1)
    area_m2 = radii[None, :] * d_theta * step_m * np.ones_like(state, dtype=float)
    unseen_m2 = float(area_m2[region & ~known & reachable].sum())
    return HiddenRegion(float(known[region].mean()), unseen_m2), footprint


class HiddenRegionJudge:
    """Hidden regions of the tracked gaps, cached per gap: a leaf the robot no longer sees is
    judged from its last sighting, and its answer can only change where the grid changed.
    Between full rebuilds (loop closures) the grid changes only within sensor reach of the
    robot's new keyframes, so a cached answer for a gap farther than two sensor ranges from the
    robot stays valid: the per-step cost follows the gaps near the robot, not every leaf of
    the tree. Nearer, the answer for the same sweep (a leaf judged from its last sighting:
    the same tangent point and viewpoint) stays valid while none of the cells it read (its
    footprint) changed in a later grid (``planning.grid_changes``): exactly the answer a
    recomputation would give, at the cost of a look-up."""

    def __init__(self, r_max_m: float, min_hidden_area_m2: float):
        self.r_max_m = r_max_m
        self.min_hidden_area_m2 = min_hidden_area_m2
        self._epoch = None
        self._cache: dict[tuple, tuple[int, HiddenRegion, Footprint, tuple]] = {}
        self._robot_xy = np.zeros(2)
        self._changes = CellChanges()

    def start_step(self, grid, robot_xy: np.ndarray) -> None:
        """Call once a step with the current grid and robot position."""
        epoch = getattr(grid, "epoch", None)
        if epoch != self._epoch:
            self._epoch, self._cache = epoch, {}
        self._robot_xy = np.asarray(robot_xy, dtype=float)[:2]
        self._unseen = grid.unseen_reachable(grid.open_label_at(self._robot_xy))
        # the layers a sweep reads, and what it reads outside the grid: unknown, reachable
        self._changes.observe(grid.version, grid.origin_xy, grid.resolution_m,
                              (grid.state, self._unseen), (-1, True))

    def region(self, grid, gap: TrackedGap, from_xy: np.ndarray) -> HiddenRegion:
        # a few centimetres of filter motion or robot travel do not change what a gap hides:
        # the key is quantised (half a grid cell for the gap, a quarter metre for the robot)
        q_gap, q_robot = 0.5 * grid.resolution_m, 0.25
        key = (gap.id, *np.round(gap.mean_xy / q_gap), *np.round(from_xy[:2] / q_robot))
        hit = self._cache.get(key)
        inputs = (*gap.mean_xy, *from_xy[:2])
        if hit is not None:
            version, region, footprint, hit_inputs = hit
            far = float(np.hypot(*(gap.mean_xy - self._robot_xy))) > 2.0 * self.r_max_m
            if version == grid.version or far:
                return region
            # the same sweep (a leaf judged from its last sighting) over unchanged cells
            if hit_inputs == inputs and not self._changed(grid, version, footprint):
                return region
        region, cells = _sweep(grid, gap.mean_xy, from_xy, gap.side, self.r_max_m,
                               unseen_mask=self._unseen)
        self._cache[key] = (grid.version, region, self._changes.footprint(cells), inputs)
        return region

    def _changed(self, grid, version: int, footprint: Footprint) -> bool:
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
