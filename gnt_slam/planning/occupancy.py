"""Occupancy grid from the estimated map: free space ray-traced from the keyframe scans in their
estimated poses, occupied cells from the scan points, inflated by the robot radius plus a margin.

Cell (row, col) covers ``origin_xy + [col, row] * resolution_m`` to one cell further; rows grow
with y (row 0 = min y). :meth:`OccupancyGrid.to_map_server` flips rows for image order.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace
from functools import cached_property

import numpy as np
from scipy import ndimage

from gnt_slam.config import PlanningConfig
from gnt_slam.planning.grid_layers import (
    EIGHT_NEIGHBOURS,
    FREE,
    OCCUPIED,
    UNKNOWN,
    GridLayers,
    state_from_counts,
)
from gnt_slam.planning.raytrace import (
    accumulate_counts,
    keyframe_bounds,
    lattice_extent,
    mark_driven,
)
from gnt_slam.slam.base import Keyframe

log = logging.getLogger(__name__)



class OccupancyGrid:
    """An immutable snapshot of the planning grid (states, clearance, traversable cells)."""

    def __init__(
        self,
        state: np.ndarray,
        origin_xy: np.ndarray,
        resolution_m: float,
        inflation_m: float,
        version: int = 0,
        lethal_m: float | None = None,
        contact: np.ndarray | None = None,
        clearance_m: np.ndarray | None = None,
        driven: np.ndarray | None = None,
    ):
        self.state = np.asarray(state, dtype=np.int8)
        self.origin_xy = np.asarray(origin_xy, dtype=float).reshape(2)
        self.resolution_m = float(resolution_m)
        self.inflation_m = float(inflation_m)  # robot radius + margin: where paths are at ease
        # cells closer to a wall than this are not traversable at all (costmap_2d's inscribed
        # radius); between lethal and inflation a cell is a narrow passage: traversable at a
        # high cost (paths.cost_factor), so a doorway narrower than the comfortable width
        # stays passable instead of cutting the building in two
        lethal_m = self.inflation_m if lethal_m is None else float(lethal_m)
        self.lethal_m = min(lethal_m, self.inflation_m)
        self.version = version
        self.epoch = 0  # GridBuilder's count of full rebuilds (loop closures moved the poses)
        self.occupied = self.state == OCCUPIED
        self.free = self.state == FREE
        self.known = self.state != UNKNOWN
        # distance from each cell centre to the nearest occupied cell centre [m] (the
        # GridBuilder's is kept incrementally, capped where no planning rule looks further)
        if clearance_m is not None:
            self.clearance_m = clearance_m
        elif self.occupied.any():
            self.clearance_m = ndimage.distance_transform_edt(~self.occupied) * self.resolution_m
        else:
            self.clearance_m = np.full(self.state.shape, np.inf)
        # cells the robot's centre drove through (GridBuilder): traversable whatever the
        # walls drawn beside them, so a doorway the robot came in by, which the map then
        # drew narrower (drift, a closure, scattered returns in its frame), keeps it a way
        # out: the robot's own path is evidence the map's quantised walls are not
        self.driven = np.zeros(self.state.shape, bool) if driven is None else driven
        self.traversable = self.free & ((self.clearance_m > self.lethal_m) | self.driven)
        self.narrow = self.traversable & (self.clearance_m <= self.inflation_m)
        # bumper contacts (GridBuilder.add_contact): traversable, at a high planning cost
        self.contact = np.zeros(self.state.shape, bool) if contact is None else contact

    @classmethod
    def from_keyframes(
        cls,
        keyframes: Sequence[Keyframe],
        planning_config: PlanningConfig,
        max_range_m: float,
        robot_radius_m: float,
    ) -> OccupancyGrid:
        """Build the grid from scratch from every keyframe in its current pose estimate."""
        res = planning_config.grid_resolution_m
        lo, hi = keyframe_bounds(keyframes, max_range_m)
        origin_xy, shape = lattice_extent(lo, hi, res, planning_config.grid_chunk_cells)
        hits = np.zeros(shape, dtype=np.int32)
        passes = np.zeros(shape, dtype=np.int32)
        driven = np.zeros(shape, dtype=bool)
        accumulate_counts(hits, passes, origin_xy, res, keyframes, max_range_m,
                          planning_config.ray_step_cells)
        mark_driven(driven, origin_xy, res, [kf.T_map_robot[:2] for kf in keyframes],
                    planning_config.driven_max_gap_m)
        state = state_from_counts(hits, passes, planning_config, driven)
        return cls(state, origin_xy, res, robot_radius_m + planning_config.inflation_margin_m,
                   lethal_m=robot_radius_m + planning_config.narrow_passage_margin_m,
                   driven=driven)

    # --- geometry --------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        return self.state.shape

    def world_to_cell(self, points_xy: np.ndarray) -> np.ndarray:
        """(N, 2) map-frame points to (N, 2) int cells [row, col] (may be out of bounds)."""
        points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        col_row = np.floor((points_xy - self.origin_xy) / self.resolution_m).astype(np.int64)
        return col_row[:, ::-1]

    def cells_of(self, x_m: np.ndarray, y_m: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows, cols (intp) and in-bounds mask of map-frame coordinates given apart, of any
        shape (world_to_cell's arithmetic without stacking them into points); rows and cols
        are only meaningful where the mask is True."""
        col = np.floor((x_m - self.origin_xy[0]) / self.resolution_m)
        row = np.floor((y_m - self.origin_xy[1]) / self.resolution_m)
        h, w = self.shape
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        return row.astype(np.intp), col.astype(np.intp), inside

    def cell_to_world(self, cells_rc: np.ndarray) -> np.ndarray:
        """(N, 2) cells [row, col] to (N, 2) map-frame cell centres."""
        cells_rc = np.asarray(cells_rc).reshape(-1, 2)
        return self.origin_xy + (cells_rc[:, ::-1] + 0.5) * self.resolution_m

    def in_bounds(self, cells_rc: np.ndarray) -> np.ndarray:
        cells_rc = np.asarray(cells_rc).reshape(-1, 2)
        h, w = self.shape
        return (cells_rc[:, 0] >= 0) & (cells_rc[:, 0] < h) & (cells_rc[:, 1] >= 0) & (
            cells_rc[:, 1] < w
        )

    def _lookup(self, layer: np.ndarray, points_xy: np.ndarray, outside) -> np.ndarray:
        cells = self.world_to_cell(points_xy)
        inside = self.in_bounds(cells)
        out = np.full(len(cells), outside, dtype=layer.dtype)
        out[inside] = layer[cells[inside, 0], cells[inside, 1]]
        return out

    def occupied_mask(self, points_xy: np.ndarray) -> np.ndarray:
        """Bool (N,): the points fall in occupied cells (False outside the grid)."""
        return self._lookup(self.occupied, points_xy, False)

    def known_mask(self, points_xy: np.ndarray) -> np.ndarray:
        """True where the point's cell has been observed (free or occupied)."""
        return self._lookup(self.known, points_xy, False)

    def free_mask(self, points_xy: np.ndarray) -> np.ndarray:
        """True where the point's cell is known free."""
        return self._lookup(self.free, points_xy, False)

    def traversable_mask(self, points_xy: np.ndarray) -> np.ndarray:
        return self._lookup(self.traversable, points_xy, False)

    def clearance_at(self, points_xy: np.ndarray) -> np.ndarray:
        """Distance to the nearest occupied cell [m] (0 outside the grid)."""
        return self._lookup(self.clearance_m, points_xy, 0.0)

    @cached_property
    def open(self) -> np.ndarray:
        """Cells a robot body fits in, unknown cells counted as open: where the robot could go
        if the unknown were free."""
        return ~self.occupied & (self.clearance_m > self.lethal_m)

    @cached_property
    def open_unknown(self) -> np.ndarray:
        """Unknown cells a robot body fits in (where unseen space can be reached)."""
        return self.open & ~self.known

    @cached_property
    def open_labels(self) -> np.ndarray:
        """Connected components (8-neighbour) of the open cells. Unseen space a robot cannot
        get to or see into from such a place (the inside of a thick wall behind a hole in its
        mapped surface) lies in no component of the robot's."""
        labels, _ = ndimage.label(self.open, structure=EIGHT_NEIGHBOURS)
        return labels

    def open_label_at(self, xy: np.ndarray) -> int:
        """The open component of a point (its nearest traversable cell's if it is not open)."""
        cell = self.world_to_cell(xy)[0]
        if not self.in_bounds(cell)[0]:
            return 0
        label = int(self.open_labels[cell[0], cell[1]])
        if label == 0:
            near = self.nearest_traversable_rc[:, cell[0], cell[1]]
            label = int(self.open_labels[near[0], near[1]]) if near[0] >= 0 else 0
        return label

    def unseen_reachable(self, label: int) -> np.ndarray:
        """Bool (H, W): unknown cells of open component ``label`` (cached per label)."""
        cache = self.__dict__.setdefault("_unseen_cache", {})
        if label not in cache:
            cache.clear()
            cache[label] = ~self.known & (self.open_labels == label) & (label > 0)
        return cache[label]

    @cached_property
    def nearest_traversable_rc(self) -> np.ndarray:
        """(2, H, W) [row, col] of the nearest traversable cell of every cell."""
        if not self.traversable.any():
            return np.full((2, *self.shape), -1, dtype=np.int64)
        _, idx = ndimage.distance_transform_edt(~self.traversable, return_indices=True)
        return idx

    # --- export ----------------------------------------------------------------------------

    def to_map_server(self) -> tuple[np.ndarray, float, np.ndarray]:
        """(int8 (H, W) in {-1, 0, 100}, row 0 = max y as map_server images), resolution, origin."""
        return np.flipud(self.state).copy(), self.resolution_m, self.origin_xy.copy()


class GridBuilder:
    """Keeps hit/pass counts and adds only new keyframes; rebuilds when the mapper rebuilt its
    map (loop closure moved the poses). The counts grow in chunks as the map extent grows."""

    def __init__(self, planning_config: PlanningConfig, max_range_m: float, robot_radius_m: float):
        self.config = planning_config
        self.max_range_m = max_range_m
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
                          step, sign=-1)
        accumulate_counts(self._hits, self._passes, self._origin_xy, res, now, self.max_range_m,
                          step)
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
                          self.config.ray_step_cells)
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
