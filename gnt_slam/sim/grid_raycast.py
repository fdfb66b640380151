"""Ray casting on an occupancy raster: distance-field sphere tracing, vectorised over beams.

A raster world's walls are cells, so a ray is marched through the grid instead of being
intersected with the thousands of boundary segments a floor-plan bitmap has.

1. **Sphere tracing** (Hart, "Sphere tracing", The Visual Computer 12, 1996) on a Euclidean
   distance transform of the free cells (Maurer et al. 2003; ``ndimage.distance_transform_edt``).
   For a point p in a free cell with centre c, every occupied cell box B satisfies
   ``dist(p, B) >= edt(c) - sqrt(2) res``  (|p - c| <= res / sqrt(2), and B reaches res / sqrt(2)
   from its centre), so the ray can advance by that much without missing a wall. Open space is
   crossed in a few steps; rays that come within a cell or two of a wall stop tracing.
2. **A dense tail**: the rays still unresolved after a fixed number of tracing iterations are
   sampled every ``res / TAIL_SAMPLES_PER_CELL`` up to max range in one vectorised pass (ragged,
   no Python loop over rays), and the first occupied sample is taken.
3. **Exact range**: the ray's entry into the first occupied cell found is computed with the slab
   method (Kay & Kajiya 1986), so the range is the distance to the cell's edge, as the segment
   raycaster reports for the boundary of the same cells. Cells outside the raster are walls.

Rays that only graze the corner of a wall cell between two tail samples may pass it; at
``TAIL_SAMPLES_PER_CELL = 3`` that is a sliver of under a third of a cell.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

TRACE_ITERATIONS = 48  # sphere-tracing steps before the dense tail takes over (bench_sim)
TAIL_SAMPLES_PER_CELL = 3.0  # samples per cell width along a ray in the dense tail
_SQRT2 = float(np.sqrt(2.0))


class GridRaycaster:
    """GridRaycaster(occupied, origin_xy, resolution_m).cast(origin_xy, angles_rad, max_range_m).

    ``occupied[i, j]`` is the cell whose lower-left corner is
    ``origin_xy + (j * res, i * res)`` (row index grows with y), as in
    :class:`gnt_slam.world.model.NativeRaster`.
    """

    def __init__(self, occupied: np.ndarray, origin_xy: np.ndarray, resolution_m: float):
        self.occupied = np.ascontiguousarray(occupied, dtype=bool)
        self.origin_xy = np.asarray(origin_xy, dtype=float).copy()
        self.resolution_m = float(resolution_m)
        H, W = self.occupied.shape
        # one wall cell of padding on every side: outside the raster is wall, and a lookup
        # of any in-range sample stays inside the padded array
        padded = np.ones((H + 2, W + 2), dtype=bool)
        padded[1:-1, 1:-1] = self.occupied
        edt_m = ndimage.distance_transform_edt(~padded).astype(np.float32) * self.resolution_m
        # safe step of a point anywhere in the cell (module docstring, step 1)
        self._safe_step_m = np.maximum(edt_m - _SQRT2 * self.resolution_m, 0.0).ravel()
        self._occupied_flat = padded.ravel()
        self._shape_padded = padded.shape

    def cast(
        self, origin_xy: np.ndarray, angles_world_rad: np.ndarray, max_range_m: float
    ) -> np.ndarray:
        """(N,) ranges [m] along world-frame bearings to the first wall cell, at most max range."""
        angles = np.asarray(angles_world_rad, dtype=float)
        o = np.asarray(origin_xy, dtype=float)[:2]
        d = np.column_stack([np.cos(angles), np.sin(angles)]).reshape(-1, 2)
        h_m = self.resolution_m / TAIL_SAMPLES_PER_CELL
        t, hit_cell = np.zeros(angles.size), np.full(angles.size, -1, dtype=np.int64)
        # 1. sphere tracing, never slower than the tail's sample spacing. In cell units of the
        #    padded grid; a sample can land at most in the padding ring (a wall), never beyond.
        u0 = (o - self.origin_xy) / self.resolution_m + 1.0
        du = d / self.resolution_m
        Wp = self._shape_padded[1]
        if self._occupied_flat[self._flat_at(o[None])[0]]:
            return np.zeros(angles.size)  # origin in a wall (or outside the raster)
        active = np.arange(angles.size)
        for _ in range(TRACE_ITERATIONS):
            if active.size == 0:
                break
            ta = t[active]
            col = (u0[0] + ta * du[active, 0]).astype(np.int64)
            row = (u0[1] + ta * du[active, 1]).astype(np.int64)
            flat = row * Wp + col
            wall = self._occupied_flat[flat]
            hit_cell[active[wall]] = flat[wall]
            t[active] = ta + np.maximum(self._safe_step_m[flat], h_m)
            active = active[~wall & (t[active] < max_range_m)]
        # 2. the dense tail: the few rays still open, sampled every h_m up to max range
        if active.size:
            t0 = t[active] - h_m  # the last step may have jumped over a corner: step back
            counts = np.ceil((max_range_m - t0) / h_m).astype(np.int64) + 1
            ray = np.repeat(active, counts)
            k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
            flat = self._flat_at(o + (np.repeat(t0, counts) + k * h_m)[:, None] * d[ray])
            wall = np.flatnonzero(self._occupied_flat[flat])
            first_rays, first = np.unique(ray[wall], return_index=True)
            hit_cell[first_rays] = flat[wall[first]]
        # 3. exact range: entry of the ray into the wall cell (slab method)
        ranges = np.full(angles.size, float(max_range_m))
        hit = np.flatnonzero(hit_cell >= 0)
        if hit.size:
            ranges[hit] = np.minimum(self._entry_range(o, d[hit], hit_cell[hit]), max_range_m)
        return ranges

    def _flat_at(self, points_xy: np.ndarray) -> np.ndarray:
        """Flat index into the padded arrays of the cells holding points (outside: padding)."""
        ij = np.floor((points_xy - self.origin_xy) / self.resolution_m).astype(np.int64) + 1
        Hp, Wp = self._shape_padded
        return np.clip(ij[:, 1], 0, Hp - 1) * Wp + np.clip(ij[:, 0], 0, Wp - 1)

    def _entry_range(self, o: np.ndarray, d: np.ndarray, flat: np.ndarray) -> np.ndarray:
        """Distance along each ray to where it enters its (padded, flat-indexed) cell box."""
        Wp = self._shape_padded[1]
        lo = self.origin_xy + (np.column_stack([flat % Wp, flat // Wp]) - 1) * self.resolution_m
        hi = lo + self.resolution_m
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - o) / d, (hi - o) / d  # +-inf on an axis the ray is parallel to
        t_near = np.where(np.isnan(t1), -np.inf, np.minimum(t1, t2)).max(axis=1)
        return np.maximum(t_near, 0.0)  # an origin inside a wall cell has range 0
