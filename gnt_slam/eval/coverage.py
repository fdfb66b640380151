"""Coverage: the fraction of the reachable free area of the TRUE world that the TRUE laser saw.

Definition (DESIGN.md): rasterise the true world (0.05 m, or a raster world's own resolution;
walls by the any-pixel rule); the reachable free cells are the free cells 4-connected to the
start cell (scipy.ndimage.label); a cell is covered once, from a true pose of the trajectory,
its centre was within max range and the field of view and had a clear line of sight.

Line of sight is evaluated with a fan of noise-free rays dense enough that neighbouring rays are
at most half a cell apart at max range (n >= 2 fov r_max / res), cast by the world's own
raycaster (grid marching on a raster world); a cell at bearing phi and distance d is visible when
d <= r(phi), with r(phi) linearly interpolated between rays. Each update tests only the unseen
reachable cells that the fan's visibility polygon touches (a scan-line fill of the range box), so
its cost follows the newly seen area, not the building; :func:`coverage_from_trajectory` runs the
same update over a list of poses, so incremental and batch coverage agree exactly.
"""

from __future__ import annotations

import logging

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

from gnt_slam.config import LaserConfig
from gnt_slam.errors import WorldError
from gnt_slam.geometry import wrap_angle
from gnt_slam.sim.raycast import Raycaster, make_raycaster
from gnt_slam.world.model import World

log = logging.getLogger(__name__)

RAY_OVERSAMPLING = 2.0  # rays per cell width of arc at max range
DEFAULT_RESOLUTION_M = 0.05


class CoverageTracker:
    """CoverageTracker(world, laser_config, resolution_m).update(T_world_robot) -> coverage."""

    def __init__(
        self, world: World, laser: LaserConfig, resolution_m: float | None = None,
        raycaster: Raycaster | None = None, memory_budget_mib: float | None = None,
    ):
        if resolution_m is None:
            resolution_m = world.raster.resolution_m if world.raster else DEFAULT_RESOLUTION_M
        if memory_budget_mib is not None:
            check_memory_budget(world, resolution_m, memory_budget_mib)
        self.world = world
        self.laser = laser
        self.resolution_m = float(resolution_m)
        self.raycaster = raycaster if raycaster is not None else make_raycaster(world)
        occupied, self.origin_xy = world.occupancy_raster(self.resolution_m)
        self.reachable = reachable_cells(occupied, self.origin_xy, self.resolution_m, world.start)
        del occupied
        self.n_reachable = int(self.reachable.sum())
        self.covered = np.zeros_like(self.reachable)
        self.n_covered = 0
        full = np.isclose(laser.fov_rad, 2 * np.pi)
        n_rays = int(np.ceil(RAY_OVERSAMPLING * laser.fov_rad * laser.max_range_m / resolution_m))
        half = 0.5 * laser.fov_rad
        self.ray_angles_rad = np.linspace(-half, half, n_rays + 1, endpoint=not full)
        self._full_circle = bool(full)

    @property
    def coverage(self) -> float:
        return self.n_covered / self.n_reachable if self.n_reachable else 0.0

    def update(self, T_world_robot: np.ndarray, ranges_m: np.ndarray | None = None) -> float:
        """Mark the reachable cells visible from this true pose; returns the coverage.
        ``ranges_m``: the true ranges along ``ray_angles_rad`` from that pose if already cast
        (the simulator's, with its scan), else cast here."""
        T = np.asarray(T_world_robot, dtype=float)
        window = self._window(T)
        if window is None:
            return self.coverage
        (r0, r1), (c0, c1) = window
        ranges = ranges_m if ranges_m is not None else self.raycaster.cast(
            T[:2], self.ray_angles_rad + T[2], self.laser.max_range_m)
        # candidates: reachable, not yet covered cells the visibility polygon touches
        touched = self._polygon_touches(T, ranges, r0, r1, c0, c1)
        unseen = self.reachable[r0:r1, c0:c1] & ~self.covered[r0:r1, c0:c1]
        rows, cols = np.nonzero(touched & unseen)
        rows, cols = rows + r0, cols + c0
        seen = self._centre_visible(T, ranges, rows, cols)
        self.covered[rows[seen], cols[seen]] = True
        self.n_covered += int(np.count_nonzero(seen))
        return self.coverage

    def _window(self, T: np.ndarray):
        """Row and column ranges of the max-range box around the pose (None: off the grid)."""
        res, R = self.resolution_m, self.laser.max_range_m
        H, W = self.reachable.shape
        lo = np.floor((T[:2] - R - self.origin_xy) / res).astype(int)
        hi = np.ceil((T[:2] + R - self.origin_xy) / res).astype(int)
        c0, r0 = np.maximum(lo, 0)
        c1, r1 = np.minimum(hi + 1, [W, H])
        if c0 >= c1 or r0 >= r1:
            return None
        return (int(r0), int(r1)), (int(c0), int(c1))

    def _polygon_touches(self, T, ranges, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Bool window: the cells the visibility polygon (the ray fan's end points, and the pose
        for a fan of less than a full circle) touches, filled with its outline by PIL's
        scan-line rasteriser, a superset of the cells whose centre it contains. This costs the
        cells of the window once instead of an angle test for every unseen cell in range."""
        bearings = self.ray_angles_rad + T[2]
        ends = T[:2] + ranges[:, None] * np.column_stack([np.cos(bearings), np.sin(bearings)])
        if not self._full_circle:
            ends = np.vstack([T[:2], ends])
        px = (ends - self.origin_xy) / self.resolution_m - (c0, r0)  # pixel j spans [j, j + 1)
        img = Image.new("1", (c1 - c0, r1 - r0), 0)
        ImageDraw.Draw(img).polygon(px.ravel().tolist(), fill=1, outline=1)
        return np.asarray(img, dtype=bool)

    def _centre_visible(self, T, ranges, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """The definition: centre within range and field of view, and d <= r(phi)."""
        res = self.resolution_m
        dx = self.origin_xy[0] + (cols + 0.5) * res - T[0]
        dy = self.origin_xy[1] + (rows + 0.5) * res - T[1]
        d = np.hypot(dx, dy)
        bearing = wrap_angle(np.arctan2(dy, dx) - T[2])  # robot-frame bearing of the cell centre
        visible = d <= self.laser.max_range_m
        if not self._full_circle:
            visible &= np.abs(bearing) <= 0.5 * self.laser.fov_rad
        period = 2 * np.pi if self._full_circle else None
        r_at = np.interp(bearing[visible], self.ray_angles_rad, ranges, period=period)
        visible[visible] = d[visible] <= r_at  # clear line of sight to the centre
        return visible


BYTES_PER_CELL = 40  # rasterising a polygon world: cell centres (2 float64), labels, masks


def check_memory_budget(world: World, resolution_m: float, budget_mib: float) -> None:
    """A world whose coverage raster would not fit the budget gets a one-line WorldError
    naming its size and the limit, before anything is allocated (never the OOM killer)."""
    width_m, height_m = world.size_m
    cells = (width_m / resolution_m + 3) * (height_m / resolution_m + 3)
    need_mib = cells * BYTES_PER_CELL / 2**20
    if need_mib > budget_mib:
        raise WorldError(
            f"world {world.name!r} is {width_m:.0f} x {height_m:.0f} m: its coverage raster at "
            f"{resolution_m} m needs about {need_mib:,.0f} MiB, over the budget of "
            f"{budget_mib:,.0f} MiB (explore.memory_budget_mib)", world.path)


def reachable_cells(occupied, origin_xy, resolution_m, start) -> np.ndarray:
    """Free cells 4-connected to the start's cell (the nearest free cell if it is a wall)."""
    free = ~occupied
    labels, _ = ndimage.label(free)  # default structure: 4-connectivity
    ij = np.floor((np.asarray(start[:2]) - origin_xy) / resolution_m).astype(int)
    col, row = np.clip(ij, 0, [free.shape[1] - 1, free.shape[0] - 1])
    if not free[row, col]:
        free_rows, free_cols = np.nonzero(free)
        k = np.argmin((free_rows - row) ** 2 + (free_cols - col) ** 2)
        row, col = free_rows[k], free_cols[k]
    return labels == labels[row, col]


def coverage_from_trajectory(
    world: World, laser: LaserConfig, poses_world: np.ndarray, resolution_m: float | None = None
) -> np.ndarray:
    """(K,) coverage after each true pose of a trajectory (same update as the incremental one)."""
    tracker = CoverageTracker(world, laser, resolution_m)
    return np.array([tracker.update(T) for T in np.asarray(poses_world, dtype=float)])
