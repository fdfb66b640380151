"""Occupancy grid from the estimated map: free space ray-traced from the keyframe scans in their
estimated poses, occupied cells from the scan points, inflated by the robot radius plus a margin.

Cell (row, col) covers ``origin_xy + [col, row] * resolution_m`` to one cell further; rows grow
with y (row 0 = min y). :meth:`OccupancyGrid.to_map_server` flips rows for image order.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import numpy as np
from scipy import ndimage

from gnt_slam.config import PlanningConfig
from gnt_slam.planning.grid_layers import (
    EIGHT_NEIGHBOURS,
    FREE,
    OCCUPIED,
    UNKNOWN,
    state_from_counts,
)
from gnt_slam.planning.raytrace import (
    accumulate_counts,
    keyframe_bounds,
    lattice_extent,
    mark_driven,
    surface_join,
)
from gnt_slam.slam.base import Keyframe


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
        range_sigma_m: float = 0.0,
    ) -> OccupancyGrid:
        """Build the grid from scratch from every keyframe in its current pose estimate
        (``range_sigma_m``: the laser's range noise, for the wall between returns on one
        surface, ``raytrace.surface_samples_xy``)."""
        res = planning_config.grid_resolution_m
        lo, hi = keyframe_bounds(keyframes, max_range_m)
        origin_xy, shape = lattice_extent(lo, hi, res, planning_config.grid_chunk_cells)
        hits = np.zeros(shape, dtype=np.int32)
        passes = np.zeros(shape, dtype=np.int32)
        driven = np.zeros(shape, dtype=bool)
        accumulate_counts(hits, passes, origin_xy, res, keyframes, max_range_m,
                          planning_config.ray_step_cells,
                          join=surface_join(planning_config, range_sigma_m))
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
