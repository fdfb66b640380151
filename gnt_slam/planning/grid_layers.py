"""Cell states and clearance from hit / pass counts, recomputed only where the counts changed.

A cell's state depends on its own counts and, through the closing of one-cell holes (3 x 3
dilation then erosion), on the free cells within two cells of it; its clearance (distance to
the nearest occupied cell) is only ever compared with thresholds up to the comfortable
clearance (inflation + wall_penalty_distance_m: traversable, narrow, the wall penalty, path
shortcuts), so it is kept capped at that plus two cells, and a capped value depends only on
the occupied cells within the cap. So when the counts change inside a window, the states
change within two cells of it and the clearance within the cap of that: both are recomputed
there, from a crop that reaches as far again, and equal a computation over the whole grid
(tests/planning/test_occupancy.py checks it against a build from scratch). The per-step cost
follows the sensor's footprint, not the building.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gnt_slam.config import PlanningConfig

UNKNOWN = -1
FREE = 0
OCCUPIED = 100
# the 3 x 3 structuring element of 8-neighbour connectivity (labels, dilation, closing)
EIGHT_NEIGHBOURS = np.ones((3, 3), dtype=bool)
EIGHT_NEIGHBOURS.setflags(write=False)
_CLOSING_REACH_CELLS = 2  # dilation + erosion by a 3 x 3 structure


def dilate8(mask: np.ndarray) -> np.ndarray:
    """``ndimage.binary_dilation(mask, EIGHT_NEIGHBOURS)`` (outside the array: False) as the OR
    of the nine shifted copies: the same cells, without the per-call overhead that dominates
    the small windows of the per-step path."""
    padded = np.zeros((mask.shape[0] + 2, mask.shape[1] + 2), dtype=bool)
    padded[1:-1, 1:-1] = mask
    h, w = mask.shape
    out = padded[1:-1, 1:-1].copy()
    for dr in (0, 1, 2):
        for dc in (0, 1, 2):
            if dr != 1 or dc != 1:
                out |= padded[dr:dr + h, dc:dc + w]
    return out


def labels_in(labels: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``np.isin(labels, ids)`` for the non-negative labels of ``ndimage.label``, by a look-up
    table over the labels (no sort of the whole window)."""
    table = np.zeros(int(labels.max(initial=0)) + 1, dtype=bool)
    ids = np.asarray(ids, dtype=np.int64)
    table[ids[(ids >= 0) & (ids < len(table))]] = True
    return table[labels]
_FULL_SHARE = 0.5  # a window larger than this share of the grid: recompute everything


def state_from_counts(hits: np.ndarray, passes: np.ndarray, config: PlanningConfig,
                      driven: np.ndarray | None = None) -> np.ndarray:
    """int8 cell states: occupied wins where hits are a large enough share of observations,
    but never in a cell the robot's centre drove through (bool ``driven``, raytrace.
    mark_driven): a robot body stood there, so its hits are a wall drawn a little off (SLAM
    drift, a doorway's scattered returns), not a wall. costmap_2d clears the cells under the
    robot's footprint from its obstacle layer for the same reason (footprint_clearing_enabled);
    here only the cells under its centre, which no wall can share with a correct pose."""
    seen = (hits + passes) > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        occupied = (hits > 0) & (hits >= config.occupied_min_ratio * (hits + passes))
    if driven is not None:
        occupied &= ~driven
        seen |= driven
    free = seen & ~occupied
    if config.fill_free_holes:
        # one-cell unknown holes between beams that diverge at long range
        free |= ndimage.binary_closing(free, structure=EIGHT_NEIGHBOURS) & ~seen
    state = np.full(hits.shape, UNKNOWN, dtype=np.int8)
    state[free] = FREE
    state[occupied] = OCCUPIED
    return state


def capped_clearance(occupied: np.ndarray, resolution_m: float, cap_m: float) -> np.ndarray:
    """min(distance to the nearest occupied cell centre, cap) [m] of every cell."""
    if not occupied.any():
        return np.full(occupied.shape, cap_m)
    return np.minimum(ndimage.distance_transform_edt(~occupied) * resolution_m, cap_m)


def _grow(box: tuple[int, int, int, int], n: int, shape: tuple[int, int]):
    """The cell box (r0, r1, c0, c1) grown by n cells, clipped to the grid."""
    r0, r1, c0, c1 = box
    return max(r0 - n, 0), min(r1 + n, shape[0]), max(c0 - n, 0), min(c1 + n, shape[1])


def _sl(box, within=(0, 0, 0, 0)):
    """Slices of ``box`` relative to the corner of the box ``within``."""
    return (slice(box[0] - within[0], box[1] - within[0]),
            slice(box[2] - within[2], box[3] - within[2]))


class GridLayers:
    """The state and capped clearance arrays of a GridBuilder's counts (module docstring)."""

    def __init__(self, config: PlanningConfig, inflation_m: float):
        self.config = config
        res = config.grid_resolution_m
        self.cap_m = inflation_m + config.wall_penalty_distance_m + 2.0 * res
        self._cap_cells = int(np.ceil(self.cap_m / res)) + 1
        self._state: np.ndarray | None = None
        self._clearance = np.zeros((0, 0))
        self._origin_xy = np.zeros(2)
        self.full_updates = 0
        self.window_updates = 0

    def update(self, hits: np.ndarray, passes: np.ndarray, origin_xy: np.ndarray,
               changed: list[tuple[np.ndarray, np.ndarray]], driven: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """(state, clearance_m) copies after the counts (hits, passes, driven) changed inside
        the boxes ``changed`` ([lo_xy, hi_xy] map-frame; every count outside them is as at the
        last call)."""
        box = self._cell_box(changed, origin_xy, hits.shape)
        moved = (self._state is None or self._state.shape != hits.shape
                 or not np.array_equal(self._origin_xy, origin_xy))
        if moved or (box is not None and
                     (box[1] - box[0]) * (box[3] - box[2]) > _FULL_SHARE * hits.size):
            self._full(hits, passes, origin_xy, driven)
        elif box is not None:
            self._window(hits, passes, box, driven)
        return self._state.copy(), self._clearance.copy()

    def _cell_box(self, changed, origin_xy, shape):
        if not changed:
            return None
        res = self.config.grid_resolution_m
        lo = np.min([b[0] for b in changed], axis=0)
        hi = np.max([b[1] for b in changed], axis=0)
        c0, r0 = np.floor((lo - origin_xy) / res).astype(int) - 1
        c1, r1 = np.ceil((hi - origin_xy) / res).astype(int) + 1
        return _grow((r0, r1, c0, c1), 0, shape)

    def _full(self, hits, passes, origin_xy, driven) -> None:
        self.full_updates += 1
        self._state = state_from_counts(hits, passes, self.config, driven)
        self._clearance = capped_clearance(self._state == OCCUPIED,
                                           self.config.grid_resolution_m, self.cap_m)
        self._origin_xy = np.array(origin_xy, dtype=float)

    def _window(self, hits, passes, box, driven) -> None:
        self.window_updates += 1
        shape = hits.shape
        states = _grow(box, _CLOSING_REACH_CELLS, shape)  # where states can change ...
        crop = _grow(states, _CLOSING_REACH_CELLS, shape)  # ... from the counts in here
        driven_crop = None if driven is None else driven[_sl(crop)]
        self._state[_sl(states)] = state_from_counts(hits[_sl(crop)], passes[_sl(crop)],
                                                     self.config, driven_crop)[_sl(states, crop)]
        near = _grow(states, self._cap_cells, shape)  # where capped clearance can change ...
        crop = _grow(near, self._cap_cells, shape)  # ... from the occupied cells in here
        clearance = capped_clearance(self._state[_sl(crop)] == OCCUPIED,
                                     self.config.grid_resolution_m, self.cap_m)
        self._clearance[_sl(near)] = clearance[_sl(near, crop)]
