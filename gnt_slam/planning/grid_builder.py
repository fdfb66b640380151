"""GridBuilder: the planning grid kept up to date as keyframes arrive and loop closures move
them -- hit / pass counts of the keyframe scans, the cells the robot's centre drove through and
the bumper's contacts, turned into an :class:`OccupancyGrid` snapshot per update.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy import ndimage

from gnt_slam.config import PlanningConfig
from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS, GridLayers
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.planning.raytrace import (
    accumulate_counts,
    keyframe_bounds,
    lattice_extent,
    mark_driven,
    surface_join,
)
from gnt_slam.slam.base import Keyframe

log = logging.getLogger(__name__)


class GridBuilder:
    """Keeps hit/pass counts and adds only new keyframes; rebuilds when the mapper rebuilt its
    map (loop closure moved the poses). The counts grow in chunks as the map extent grows."""

    def __init__(self, planning_config: PlanningConfig, max_range_m: float, robot_radius_m: float,
                 range_sigma_m: float = 0.0):
        self.config = planning_config
        self.max_range_m = max_range_m
        self.join = surface_join(planning_config, range_sigma_m)
        self.inflation_m = robot_radius_m + planning_config.inflation_margin_m
        self.lethal_m = robot_radius_m + planning_config.narrow_passage_margin_m
        self.robot_radius_m = robot_radius_m
        self.n_integrated = 0
        self.full_rebuilds = 0
        self._map_rebuilds = -1
        self._version = 0
        self._hits = np.zeros((0, 0), dtype=np.int32)
        self._passes = np.zeros((0, 0), dtype=np.int32)
        self._driven = np.zeros((0, 0), dtype=bool)  # under the robot's centre (mark_driven)
        self._origin_xy = np.zeros(2)
        self._grid: OccupancyGrid | None = None
        self.contacts_xy: list[np.ndarray] = []  # bumper layer: where the robot touched a wall
        self._contacts_changed = False
        self._integrated_T: list[np.ndarray] = []  # the pose each keyframe was integrated at
        self._moved = False
        self.moved_reintegrated = 0  # keyframes re-integrated after loop closures
        self._backlog = False  # moved keyframes wait for re-integration
        self._big_correction = False  # a closure moved most keyframes: epoch when caught up
        # cell states and clearance, kept up to date in the windows whose counts changed
        self._layers = GridLayers(planning_config, self.inflation_m)
        self._dirty: list[tuple[np.ndarray, np.ndarray]] = []  # changed boxes [lo_xy, hi_xy]
        self._contact: tuple | None = None  # (shape, origin, n contacts, mask) last drawn

    @property
    def grid(self) -> OccupancyGrid | None:
        return self._grid

    def update(self, mapper) -> OccupancyGrid:
        """The grid for the mapper's current keyframes (the cached one if nothing changed).
        When the mapper rebuilt its map (a loop closure moved poses), only the keyframes that
        moved are re-integrated: their old contribution is taken away and the new one added
        (the counts are sums over keyframes), so the cost follows the correction, not the
        history."""
        keyframes = mapper.keyframes
        rebuilds = mapper.stats.map_rebuilds
        if len(keyframes) < self.n_integrated:
            self._reset()
            self.full_rebuilds += 1
        elif (rebuilds != self._map_rebuilds or self._backlog) and self.n_integrated:
            self._reintegrate_moved(keyframes[:self.n_integrated],
                                    rebuilt=rebuilds != self._map_rebuilds)
        self._map_rebuilds = rebuilds
        new = keyframes[self.n_integrated:]
        if self._grid is not None and not new and not self._contacts_changed and not self._moved:
            return self._grid
        if new:
            self._integrate(new)
        self._moved = False
        self._version += 1
        state, clearance_m = self._layers.update(self._hits, self._passes, self._origin_xy,
                                                 self._dirty, self._driven)
        self._dirty = []
        self._grid = OccupancyGrid(state, self._origin_xy, self.config.grid_resolution_m,
                                   self.inflation_m, version=self._version,
                                   lethal_m=self.lethal_m, contact=self._contact_mask(state.shape),
                                   clearance_m=clearance_m, driven=self._driven.copy())
        self._grid.epoch = self.full_rebuilds  # changes when many keyframes were re-integrated
        return self._grid

    def _reintegrate_moved(self, keyframes: Sequence[Keyframe], rebuilt: bool = True) -> None:
        """Keyframes whose pose changed by more than half a cell at max range: out with the
        pose they were integrated at, in with the current one. At most
        ``max_reintegrated_per_update`` of them per update, the largest shifts first; the
        others stay in the backlog for the next updates (a keyframe moved again meanwhile is
        re-integrated once, at its latest pose)."""
        old_T = np.array(self._integrated_T)
        new_T = np.array([kf.T_map_robot for kf in keyframes])
        shift_m = np.hypot(*(new_T[:, :2] - old_T[:, :2]).T) + self.max_range_m * np.abs(
            np.angle(np.exp(1j * (new_T[:, 2] - old_T[:, 2]))))
        moved = np.flatnonzero(shift_m > 0.5 * self.config.grid_resolution_m)
        if rebuilt and moved.size > 0.5 * len(keyframes):
            self._big_correction = True  # most of the map moved: hidden-region caches go too
        budget = self.config.max_reintegrated_per_update or len(keyframes)
        self._backlog = moved.size > budget
        if self._backlog:
            moved = np.sort(moved[np.argsort(-shift_m[moved], kind="stable")[:budget]])
        if not self._backlog and self._big_correction:  # the grid has caught up with it
            self.full_rebuilds += 1
            self._big_correction = False
        if moved.size == 0:
            return
        self._moved = True
        self.moved_reintegrated += int(moved.size)
        was = [replace(keyframes[i], T_map_robot=old_T[i]) for i in moved]
        now = [keyframes[i] for i in moved]
        now_bounds = keyframe_bounds(now, self.max_range_m)
        self._ensure_extent(*now_bounds)
        self._dirty += [keyframe_bounds(was, self.max_range_m), now_bounds]
        res, step = self.config.grid_resolution_m, self.config.ray_step_cells
        accumulate_counts(self._hits, self._passes, self._origin_xy, res, was, self.max_range_m,
                          step, sign=-1, join=self.join)
        accumulate_counts(self._hits, self._passes, self._origin_xy, res, now, self.max_range_m,
                          step, join=self.join)
        np.maximum(self._hits, 0, out=self._hits)  # a cell edge rounded differently
        np.maximum(self._passes, 0, out=self._passes)
        for i in moved:
            self._integrated_T[i] = keyframes[i].T_map_robot.copy()
        self._redraw_driven(shift_m > 0.5 * res, moved)

    def _redraw_driven(self, shifted: np.ndarray, moved: np.ndarray) -> None:
        """The driven path joins each keyframe to the next as integrated: drawn again whole
        (a few samples per keyframe) after re-integration, without the steps between a
        keyframe still waiting in the backlog and one that is not (their ends lie in two
        different corrections); the cells that changed join the windows to update."""
        waiting = shifted.copy()
        waiting[moved] = False
        before = self._driven.copy()
        self._driven[:] = False
        mark_driven(self._driven, self._origin_xy, self.config.grid_resolution_m,
                    np.array(self._integrated_T)[:, :2], self.config.driven_max_gap_m,
                    breaks=waiting[1:] != waiting[:-1])
        changed_rc = np.argwhere(before != self._driven)
        if len(changed_rc):
            res = self.config.grid_resolution_m
            lo_xy = self._origin_xy + changed_rc.min(axis=0)[::-1] * res
            self._dirty.append((lo_xy, self._origin_xy + (changed_rc.max(axis=0)[::-1] + 1) * res))

    def add_contact(self, T_map_robot: np.ndarray, forward: bool) -> None:
        """The bumper: the robot was blocked while driving (forward or backward). The place it
        touched, which the laser map missed or drew a few centimetres too far, one robot
        radius ahead in a +-45 degree arc, becomes a contact cell in every later grid: costly
        to plan through (a bumper layer, as a costmap has), but not a wall, so a doorway the
        robot grazed on its way in does not shut it in."""
        heading = T_map_robot[2] + (0.0 if forward else np.pi)
        arc = heading + np.radians(np.linspace(-45.0, 45.0, 7))
        reach_m = self.robot_radius_m + 0.5 * self.config.grid_resolution_m
        pts = T_map_robot[:2] + reach_m * np.column_stack([np.cos(arc), np.sin(arc)])
        self.contacts_xy.extend(pts)
        self._contacts_changed = True

    def _contact_mask(self, shape: tuple[int, int]) -> np.ndarray | None:
        self._contacts_changed = False
        if not self.contacts_xy:
            return None
        key = (shape, tuple(self._origin_xy), len(self.contacts_xy))
        if self._contact is None or self._contact[0] != key:  # drawn again when it changed
            self._contact = (key, self._draw_contacts(shape))
        return self._contact[1]

    def _draw_contacts(self, shape: tuple[int, int]) -> np.ndarray:
        res = self.config.grid_resolution_m
        ij = np.floor((np.array(self.contacts_xy) - self._origin_xy) / res).astype(int)
        h, w = shape
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
        mask = np.zeros(shape, dtype=bool)
        mask[ij[ok, 1], ij[ok, 0]] = True
        return ndimage.binary_dilation(mask, structure=EIGHT_NEIGHBOURS)

    def _reset(self) -> None:
        self.n_integrated = 0
        self._integrated_T = []
        self._dirty = []
        self._layers = GridLayers(self.config, self.inflation_m)
        self._backlog = self._big_correction = False
        self._hits = np.zeros((0, 0), dtype=np.int32)
        self._passes = np.zeros((0, 0), dtype=np.int32)
        self._driven = np.zeros((0, 0), dtype=bool)

    def _integrate(self, keyframes: Sequence[Keyframe]) -> None:
        bounds = keyframe_bounds(keyframes, self.max_range_m)
        self._ensure_extent(*bounds)
        self._dirty.append(bounds)
        accumulate_counts(self._hits, self._passes, self._origin_xy,
                          self.config.grid_resolution_m, keyframes, self.max_range_m,
                          self.config.ray_step_cells, join=self.join)
        # the driven path: from the last keyframe integrated (as it was integrated) through
        # the new ones
        poses_xy = [T[:2] for T in self._integrated_T[-1:]]
        poses_xy += [kf.T_map_robot[:2] for kf in keyframes]
        drawn = mark_driven(self._driven, self._origin_xy, self.config.grid_resolution_m,
                            np.array(poses_xy), self.config.driven_max_gap_m)
        if drawn is not None:  # the step from the last keyframe reaches behind the new box
            self._dirty.append(drawn)
        self.n_integrated += len(keyframes)
        self._integrated_T.extend(kf.T_map_robot.copy() for kf in keyframes)

    def _ensure_extent(self, lo_xy: np.ndarray, hi_xy: np.ndarray) -> None:
        """Grow the count arrays (on the chunk lattice) to cover [lo_xy, hi_xy] as well."""
        res = self.config.grid_resolution_m
        h, w = self._hits.shape
        old_hi = self._origin_xy + np.array([w, h]) * res
        if h and w and (lo_xy >= self._origin_xy).all() and (hi_xy <= old_hi).all():
            return
        if h and w:
            lo_xy, hi_xy = np.minimum(lo_xy, self._origin_xy), np.maximum(hi_xy, old_hi)
        origin_xy, shape = lattice_extent(lo_xy, hi_xy, res, self.config.grid_chunk_cells)
        off_col, off_row = np.rint((self._origin_xy - origin_xy) / res).astype(int)
        hits = np.zeros(shape, dtype=np.int32)
        passes = np.zeros(shape, dtype=np.int32)
        driven = np.zeros(shape, dtype=bool)
        if h and w:
            window = np.s_[off_row:off_row + h, off_col:off_col + w]
            hits[window], passes[window], driven[window] = self._hits, self._passes, self._driven
            log.debug("grid grown from %s to %s cells", (h, w), shape)
        self._hits, self._passes, self._driven = hits, passes, driven
        self._origin_xy = origin_xy
