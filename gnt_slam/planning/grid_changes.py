"""Which cells of the planning grid changed since an earlier grid version.

A value computed from a few cells of the grid (what a gap hides: a sweep of rays from its
tangent point) stays valid while those cells keep their values. :class:`CellChanges` keeps,
for every cell, the version of the last grid that changed it, in any of the layers it is shown
(the cell states, the reachable-unknown mask). A cached value then needs only its
:class:`Footprint` (the cells it read) checked against that array, one gather of
``O(footprint)``, instead of being recomputed whenever anything anywhere in the grid changed.

Cells are named in global lattice coordinates ``floor(xy / resolution)`` (row = y, col = x),
since grids grow on a global chunk lattice (occupancy.lattice_extent) and their origin moves.
Outside the grid a layer reads its ``fill`` value (unknown, reachable): a cell that enters the
grid with a value other than its fill counts as changed.
"""

from __future__ import annotations

import numpy as np

_LATTICE_TOL = 1e-6  # [cells] an origin this close to the lattice is on it
BLOCK_CELLS = 8  # side of the lattice blocks a BlockFootprint is precise to [cells]


class CellChanges:
    """Per cell, the last grid version that changed one of the observed layers."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._layers: tuple[np.ndarray, ...] | None = None
        self._fills: tuple = ()
        self._changed_at = np.zeros((0, 0), dtype=np.int64)
        self._offset_rc = np.zeros(2, dtype=np.int64)  # global cell of array index (0, 0)
        self._resolution_m: float | None = None
        self._first_version = 0  # history before it is unknown: everything changed
        self._version: int | None = None
        self._blocks_for: int | None = None  # the version _block_changed_at was made for
        self._block_changed_at = np.zeros((0, 0), dtype=np.int64)
        self._block_offset = np.zeros(2, dtype=np.int64)  # global block of index (0, 0)

    def observe(self, version: int, origin_xy: np.ndarray, resolution_m: float,
                layers: tuple[np.ndarray, ...], fills: tuple) -> bool:
        """Record the grid of ``version`` (its layers, each (H, W), and the value each reads
        outside the grid). False when it does not continue the grids seen so far (another
        resolution, an origin off the lattice, a shrunk extent, an older version): the
        history starts afresh and every earlier version counts as changed everywhere."""
        if version == self._version:
            return True
        offset = np.asarray(origin_xy, float)[::-1] / resolution_m
        offset_rc = np.rint(offset).astype(np.int64)
        continues = (self._layers is not None and resolution_m == self._resolution_m
                     and version > self._version and len(layers) == len(self._layers)
                     and np.abs(offset - offset_rc).max() < _LATTICE_TOL)
        shape = layers[0].shape
        if continues:
            r0, c0 = self._offset_rc - offset_rc  # the old grid's place in the new one
            h, w = self._changed_at.shape
            continues = r0 >= 0 and c0 >= 0 and r0 + h <= shape[0] and c0 + w <= shape[1]
        if not continues:
            self.reset()
            self._first_version = version
            self._changed_at = np.zeros(shape, dtype=np.int64)
        else:
            changed = np.zeros(shape, dtype=bool)
            for new, old, fill in zip(layers, self._layers, fills, strict=True):
                was = np.full(shape, fill, dtype=new.dtype)
                was[r0:r0 + h, c0:c0 + w] = old
                changed |= new != was
            changed_at = np.zeros(shape, dtype=np.int64)
            changed_at[r0:r0 + h, c0:c0 + w] = self._changed_at
            changed_at[changed] = version
            self._changed_at = changed_at
        self._layers = tuple(np.array(layer, copy=True) for layer in layers)
        self._fills = tuple(fills)
        self._offset_rc = offset_rc
        self._resolution_m = resolution_m
        self._version = version
        return continues

    @property
    def version(self) -> int | None:
        """The last grid version observed (None before the first)."""
        return self._version

    def blocks(self, cells=(), windows=()) -> BlockFootprint:
        """The lattice blocks holding cells of the last observed grid (which may lie beyond
        it), as a footprint for :meth:`changed_since`: a value that read thousands of scattered
        cells is checked by a gather of its few hundred blocks. ``cells``: (rows, cols) pairs
        of int arrays; ``windows``: (lo_rc, bool mask) pairs, the mask's cells of the window
        [lo, lo + shape)."""
        rows, cols = [], []
        for r, c in cells:
            rows.append(np.floor_divide(np.ravel(r) + self._offset_rc[0], BLOCK_CELLS))
            cols.append(np.floor_divide(np.ravel(c) + self._offset_rc[1], BLOCK_CELLS))
        for lo_rc, mask in windows:
            touched, first = _by_block(mask, np.asarray(lo_rc, np.int64) + self._offset_rc,
                                       False, np.any)
            r, c = np.nonzero(touched)
            rows.append(r + first[0])
            cols.append(c + first[1])
        rows = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        cols = np.concatenate(cols) if cols else np.zeros(0, np.int64)
        if len(rows) == 0:
            return BlockFootprint(np.zeros((0, 2), np.int64))
        lo_r, lo_c = int(rows.min()), int(cols.min())
        marked = np.zeros((int(rows.max()) - lo_r + 1, int(cols.max()) - lo_c + 1), dtype=bool)
        marked[rows - lo_r, cols - lo_c] = True
        return BlockFootprint(np.argwhere(marked) + np.array([lo_r, lo_c]))

    def changed_since(self, version: int,
                      footprint: Footprint | BlockFootprint) -> bool:
        """Whether a grid after ``version`` changed any cell of the footprint; cells outside
        the grid never changed (they read their fill throughout)."""
        if self._version is None or version < self._first_version:
            return True
        if isinstance(footprint, BlockFootprint):
            return footprint.last_change(*self._blocks()) > version
        return footprint.last_change(self._changed_at, self._offset_rc) > version

    def _blocks(self) -> tuple[np.ndarray, np.ndarray]:
        """Per lattice block, the last version that changed one of its cells (-1: none), and
        the global block of index (0, 0); made once per observed version."""
        if self._blocks_for != self._version:
            self._block_changed_at, self._block_offset = _by_block(
                self._changed_at, self._offset_rc, -1, np.max)
            self._blocks_for = self._version
        return self._block_changed_at, self._block_offset


def _by_block(array: np.ndarray, lo_global_rc: np.ndarray, fill, reduce):
    """``reduce`` (np.any, np.max) of an array whose index (0, 0) is global cell
    ``lo_global_rc`` over each lattice block it overlaps (cells beyond it read ``fill``), and
    the global block of the result's index (0, 0)."""
    pre = lo_global_rc % BLOCK_CELLS  # the array's place in its first block
    h, w = array.shape
    n_r, n_c = -(-(h + pre[0]) // BLOCK_CELLS), -(-(w + pre[1]) // BLOCK_CELLS)
    padded = np.full((n_r * BLOCK_CELLS, n_c * BLOCK_CELLS), fill, dtype=array.dtype)
    padded[pre[0]:pre[0] + h, pre[1]:pre[1] + w] = array
    reduced = reduce(padded.reshape(n_r, BLOCK_CELLS, n_c, BLOCK_CELLS), axis=(1, 3))
    return reduced, (lo_global_rc - pre) // BLOCK_CELLS


class Footprint:
    """Global lattice cells a cached value read, with their flat indices in the current grid
    layout (recomputed only when the grid grew)."""

    def __init__(self, global_rc: np.ndarray):
        self.global_rc = global_rc
        self._layout: tuple | None = None
        self._flat = np.zeros(0, dtype=np.int32)

    def flat(self, offset_rc: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
        layout = (int(offset_rc[0]), int(offset_rc[1]), *shape)
        if layout != self._layout:
            rc = self.global_rc - offset_rc
            h, w = shape
            inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
            self._flat = (rc[inside, 0] * w + rc[inside, 1]).astype(np.int32)
            self._layout = layout
        return self._flat

    def last_change(self, changed_at: np.ndarray, offset_rc: np.ndarray) -> int:
        """The last version that changed one of the cells (-1: none in the grid)."""
        flat = self.flat(offset_rc, changed_at.shape)
        return int(changed_at.ravel()[flat].max()) if flat.size else -1


class BlockFootprint:
    """Global lattice blocks (``BLOCK_CELLS`` square, (N, 2) [row, col]) a value read cells of:
    precise to a block, and small whatever the number of cells."""

    def __init__(self, blocks_rc: np.ndarray):
        self.blocks_rc = blocks_rc

    def last_change(self, block_changed_at: np.ndarray, block_offset: np.ndarray) -> int:
        rc = self.blocks_rc - block_offset
        h, w = block_changed_at.shape
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        if not inside.any():
            return -1
        return int(block_changed_at[rc[inside, 0], rc[inside, 1]].max())
