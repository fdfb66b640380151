"""What a gap hides, judged from the robot's own occupancy grid (never the true world).

The hidden region of a gap is the wedge with its apex at the tangent point, from the line of
sight carried on past it to that line turned by ``span_rad`` towards the occluded side (as
:func:`gnt_slam.gnt.wedge.occluded_wedge_points`). It is swept by rays from the tangent point
that run ``r_max`` (what the robot would see from there) and stop at their first wall cell, so
space behind other walls, never observable through this gap, does not count. Of the wedge
only the occluder's *shadow* counts (:func:`in_shadow`): the part a robot at the sighting
position cannot see for a wall of the map -- the hidden region of a gap is what its occluder
hides (Tovar, Murrieta-Cid & LaValle, "Distance-optimal navigation in an unknown environment
without sensing distances", IEEE T-RO 2007). Unknown space in the open beside a chair leg is
merely out of range or not yet looked at, and is the frontier search's business, not the
leaf's: without the shadow a chair leg's 90 degree wedge claims a room's worth of unexplored
floor and a cluttered building keeps a hundred leaves open. Two numbers come out of one
sweep:

- ``seen_fraction``: the share of the swept area the map has observed, of the area that
  could be seen through the gap (observed, or unknown behind the gap as below; unknown the
  robot can never see from there -- a wall's inside, the outside through a hole -- does not
  keep a leaf open) (map-aware primitives: at ``seen_fraction_primitive`` the leaf is
  primitive);
- ``unseen_m2``: the unknown area the sweep covers that lies *behind the gap*, each sample
  weighted by the area of its polar cell ``r dtheta dr`` -- the expected gain of chasing the
  gap (next-best-view utility, Gonzalez-Banos & Latombe, IJRR 2002) and the test of a faux
  gap: a jagged wall, clutter or a doubled wall hides almost nothing, whatever its depth jump
  looks like.

Behind the gap (:func:`space_behind`) means: unknown cells a robot body fits in
(OccupancyGrid.open) whose unknown component, within the sensor's reach of the tangent point,
borders the known free space along the gap's far beam -- where the robot's view continued
past the occluding edge -- and that lie in the robot's own open component. Connectivity through
unknown space alone is not enough: the unknown outside a building joins every unexplored
doorway, so the outside of a wall would count as reachable from a faux gap on that wall
(SLAM doubling it, a thick wall's hole) although no path within sensor range gets there.
This is the frontier rule (Yamauchi 1997: unknown space is reached across a free/unknown
boundary) applied at the gap.

Sampling at half the grid resolution never skips a wall cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from gnt_slam.gaps.types import Side
from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS, dilate8, labels_in

N_RAYS = 24
SPAN_RAD = math.pi / 2
_FIRST_ROUND_M = 2.0  # in_shadow marches its rays this far first, then doubles


@dataclass(frozen=True)
class HiddenRegion:
    seen_fraction: float  # observed share of the region's visible area (1: nothing hidden)
    unseen_m2: float  # unknown area in the swept region [m^2]


NOTHING_HIDDEN = HiddenRegion(1.0, 0.0)


@dataclass(frozen=True)
class SpaceBehind:
    """Unknown cells behind a gap (module docstring) in the window [lo, lo + mask.shape) of
    the cells of a grid with origin ``origin_xy``, which may reach beyond the grid (there:
    unknown, open). Grids grow on a global lattice, so the window holds for the later, larger
    grids too (:meth:`lo_in`)."""

    lo_rc: np.ndarray
    mask: np.ndarray
    origin_xy: np.ndarray  # of the grid lo_rc is counted in

    def lo_in(self, grid) -> np.ndarray:
        """The window's first cell in the cells of ``grid`` (of the same lattice)."""
        shift_rc = (np.asarray(self.origin_xy) - grid.origin_xy)[::-1] / grid.resolution_m
        return self.lo_rc + np.rint(shift_rc).astype(np.int64)

    def at(self, grid, cells_rc: np.ndarray) -> np.ndarray:
        """The mask at cells [row, col] (N, 2) of ``grid``; False outside the window."""
        rc = cells_rc - self.lo_in(grid)
        inside = ((rc >= 0) & (rc < self.mask.shape)).all(axis=1)
        out = np.zeros(len(rc), dtype=bool)
        out[inside] = self.mask[rc[inside, 0], rc[inside, 1]]
        return out


def crop_layer(layer: np.ndarray, lo: np.ndarray, hi: np.ndarray, fill) -> np.ndarray:
    """layer[lo:hi] with cells beyond the layer set to ``fill``."""
    out = np.full(tuple(hi - lo), fill, dtype=layer.dtype)
    a, b = np.maximum(lo, 0), np.minimum(hi, layer.shape)
    if (b > a).all():
        out[a[0] - lo[0]:b[0] - lo[0], a[1] - lo[1]:b[1] - lo[1]] = layer[a[0]:b[0], a[1]:b[1]]
    return out


def space_behind(grid, tangent_xy: np.ndarray, far_xy: np.ndarray, r_max_m: float
                 ) -> SpaceBehind:
    """The unknown space a gap can hide: open unknown cells in a window of half-side
    ``r_max`` round its tangent point, in the components (8-neighbour) that touch known free
    space along the gap's far beam -- the segment from the tangent point to ``far_xy``
    (:func:`far_side`), widened by the lethal radius and two cells (the far beam passes a
    beam spacing beside the tangent point; open cells keep the lethal radius from walls)."""
    return space_behind_and_seeds(grid, tangent_xy, far_xy, r_max_m)[0]


def space_behind_and_seeds(grid, tangent_xy: np.ndarray, far_xy: np.ndarray, r_max_m: float
                           ) -> tuple[SpaceBehind, np.ndarray]:
    """:func:`space_behind`, and the box of grid cells [lo, hi) its seeds were searched in
    (the far beam's, a cell wider: the free cells read)."""
    res = grid.resolution_m
    n = int(math.ceil(r_max_m / res)) + 1
    t_xy = np.asarray(tangent_xy, float).reshape(2)
    centre = grid.world_to_cell(t_xy.reshape(1, 2))[0]
    lo, hi = centre - n, centre + n + 1
    unknown = crop_layer(grid.open_unknown, lo, hi, True)
    labels, _ = ndimage.label(unknown, structure=EIGHT_NEIGHBOURS)
    # the far beam in window cells (row = y, col = x), clipped to the window
    a = centre - lo + 0.0
    b = a + np.clip((np.asarray(far_xy, float)[::-1] - t_xy[::-1]) / res, -n, n)
    k = (grid.lethal_m + 2.0 * res) / res
    box_lo = np.maximum(np.floor(np.minimum(a, b) - k - 1).astype(int), 0)
    box_hi = np.minimum(np.ceil(np.maximum(a, b) + k + 2).astype(int), labels.shape)
    box = np.s_[box_lo[0]:box_hi[0], box_lo[1]:box_hi[1]]
    free = crop_layer(grid.free, lo + box_lo - 1, lo + box_hi + 1, False)
    touching = unknown[box] & dilate8(free)[1:-1, 1:-1]
    cells = np.argwhere(touching) + box_lo
    ab = b - a
    t = np.clip(((cells - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    near = np.hypot(*(cells - (a + t[:, None] * ab)).T) <= k
    seeds = np.unique(labels[cells[near, 0], cells[near, 1]])
    mask = labels_in(labels, seeds) if seeds.size else np.zeros(labels.shape, dtype=bool)
    seed_box_rc = np.array([lo + box_lo - 1, lo + box_hi + 1])  # grid cells [lo, hi)
    return SpaceBehind(lo, mask, grid.origin_xy.copy()), seed_box_rc


def far_side(tangent_xy: np.ndarray, from_xy: np.ndarray, r_max_m: float) -> np.ndarray:
    """Where the far beam of a gap seen from ``from_xy`` ends at the latest: the line of
    sight through the tangent point, at the sensor's range. (The far side of the depth jump
    itself is the far beam's first hit, but its distance is the least stable number of a
    gap; the free cells of the beam end at that hit anyway.)"""
    t_xy = np.asarray(tangent_xy, float)
    sight = t_xy - np.asarray(from_xy, float)[:2]
    norm = float(np.hypot(*sight))
    if norm < 1e-9 or norm >= r_max_m:
        return t_xy
    return t_xy + (r_max_m - norm) * sight / norm


def hidden_region(
    grid,
    tangent_xy: np.ndarray,
    robot_xy: np.ndarray,
    side: Side,
    r_max_m: float,
    span_rad: float = SPAN_RAD,
    n_rays: int = N_RAYS,
    unseen_mask: np.ndarray | None = None,
    shadow: bool = True,
) -> HiddenRegion:
    """The region a gap seen from ``robot_xy`` hides (module docstring): with ``shadow``
    only the part of the wedge in its occluder's shadow (:func:`in_shadow`). With
    ``unseen_mask`` (the grid's unknown cells the robot can reach,
    OccupancyGrid.unseen_reachable) only those of them behind the gap (:func:`space_behind`)
    count as unseen area."""
    behind = None
    if unseen_mask is not None:
        far_xy = far_side(tangent_xy, robot_xy, r_max_m)
        behind = space_behind(grid, tangent_xy, far_xy, r_max_m)
    return _sweep(grid, tangent_xy, robot_xy, side, r_max_m, span_rad, n_rays,
                  unseen_mask, behind, shadow)


def in_shadow(grid, from_xy: np.ndarray, points_xy: np.ndarray, r_max_m: float,
              read: list | None = None) -> np.ndarray:
    """Bool (N,): the points a robot at ``from_xy`` cannot see for a wall of the grid: the
    ray to the point meets an occupied cell more than a cell before it. Rays are marched
    (half-cell steps) along angular bins a cell wide at ``r_max``, one ray per bin the points
    fall in, each as far as its farthest point."""
    res = grid.resolution_m
    from_xy = np.asarray(from_xy, float)[:2]
    rel = np.asarray(points_xy, float).reshape(-1, 2) - from_xy
    if len(rel) == 0:
        return np.zeros(0, dtype=bool)
    dist_m = np.hypot(rel[:, 0], rel[:, 1])
    n_bins = max(8, int(math.ceil(2.0 * math.pi * r_max_m / res)))
    bins = np.floor((np.arctan2(rel[:, 1], rel[:, 0]) + math.pi) / (2.0 * math.pi) * n_bins)
    bins = bins.astype(np.int64) % n_bins
    # the bins the points fall in, in order, and each point's index among them (np.unique's
    # answer, by a table over the bins instead of a sort)
    present = np.bincount(bins, minlength=n_bins) > 0
    inverse = (np.cumsum(present) - 1)[bins]
    bins = np.flatnonzero(present)
    reach_m = np.zeros(len(bins))
    np.maximum.at(reach_m, inverse, dist_m)
    theta = (bins + 0.5) / n_bins * 2.0 * math.pi - math.pi
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    # each ray's samples, half a cell apart from two cells out to its reach, marched in
    # rounds of doubling length over the rays no wall has stopped yet (most stop near the
    # robot); each round's samples lie in one flat array, ray by ray, outwards
    step_m = 0.5 * res
    counts = np.maximum(np.floor((reach_m - 2.0 * res) / step_m).astype(np.int64) + 1, 0)
    first_m = np.full(len(bins), np.inf)
    done = np.zeros(len(bins), dtype=np.int64)  # samples marched per ray
    active = np.flatnonzero(counts > 0)
    chunk = max(1, int(round(_FIRST_ROUND_M / step_m)))
    while active.size:
        upto = np.minimum(counts[active], done[active] + chunk)
        n = upto - done[active]
        ray = np.repeat(active, n)
        k = np.repeat(done[active] - (np.cumsum(n) - n), n) + np.arange(n.sum())
        radii = 2.0 * res + step_m * k
        row, col, inside = grid.cells_of(from_xy[0] + radii * cos_t[ray],
                                         from_xy[1] + radii * sin_t[ray])
        wall = np.flatnonzero(inside)
        wall = wall[grid.occupied[row[wall], col[wall]]]
        wall_ray = ray[wall]  # a ray's first wall sample is where its run in wall starts
        first = np.flatnonzero(np.r_[True, wall_ray[1:] != wall_ray[:-1]]) if len(wall) else wall
        first_m[wall_ray[first]] = radii[wall[first]]
        if read is not None:  # each ray's samples up to its first wall decide the answer
            decided = radii <= first_m[ray]
            read.append((row[decided], col[decided]))
        done[active] = upto
        active = active[~np.isfinite(first_m[active]) & (upto < counts[active])]
        chunk *= 2
    return dist_m > first_m[inverse] + res


@dataclass(frozen=True)
class SweptSamples:
    """What a sweep found that does not depend on the space behind the gap: the area of its
    region the map has seen, and its unknown samples with the area each stands for [m^2]. The
    samples are points in the map frame (M, 2), not grid cells, so they stay where they are
    when the grid grows and its cells are numbered anew."""

    seen_m2: float
    points_xy: np.ndarray
    area_m2: np.ndarray


def _sweep(grid, tangent_xy, robot_xy, side, r_max_m, span_rad=SPAN_RAD, n_rays=N_RAYS,
           unseen_mask=None, behind: SpaceBehind | None = None,
           shadow: bool = True, read: list | None = None) -> HiddenRegion:
    """:func:`hidden_region` given the space behind the gap. ``read``: a list the grid cells
    the sweep read are appended to ((rows, cols) arrays, beyond the grid too): each ray's
    samples up to its first wall, and the shadow test's; the space behind depends on others."""
    samples = sweep_samples(grid, tangent_xy, robot_xy, side, r_max_m, span_rad, n_rays,
                            shadow, read)
    return weigh_samples(grid, samples, unseen_mask, behind)


def sweep_samples(grid, tangent_xy, robot_xy, side, r_max_m, span_rad=SPAN_RAD,
                  n_rays=N_RAYS, shadow: bool = True, read: list | None = None
                  ) -> SweptSamples | None:
    """The sweep of :func:`_sweep` up to what the space behind decides (None: no region)."""
    sight = np.asarray(tangent_xy, float) - np.asarray(robot_xy, float)[:2]
    if float(np.hypot(*sight)) < 1e-6:
        return None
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
    known = state != -1
    walls_before = np.cumsum(state == 100, axis=1)
    region = walls_before == 0  # each ray up to its first wall sample
    if read is not None:  # ... which is read too
        upto = cells[(walls_before - (state == 100)).ravel() == 0]
        read.append((upto[:, 0], upto[:, 1]))
    if shadow and region.any():  # ... and in the occluder's shadow, seen from the sighting
        dark = np.zeros(region.shape, dtype=bool)
        dark[region] = in_shadow(grid, robot_xy, points[region],
                                 r_max_m + float(np.hypot(*sight)), read)
        region &= dark
    if not region.any():
        return None
    d_theta = span_rad / max(n_rays - 1, 1)
    area_m2 = radii[None, :] * d_theta * step_m * np.ones_like(state, dtype=float)
    unknown = (region & ~known).ravel()
    return SweptSamples(float(area_m2[region & known].sum()), points.reshape(-1, 2)[unknown],
                        area_m2.ravel()[unknown])


def weigh_samples(grid, samples: SweptSamples | None, unseen_mask=None,
                  behind: SpaceBehind | None = None) -> HiddenRegion:
    """The hidden region of a sweep's samples: its unknown samples count as unseen area where
    the robot can reach them (``unseen_mask``; beyond the grid: unknown, open as far as known)
    behind the gap (``behind``)."""
    if samples is None:
        return NOTHING_HIDDEN
    cells = grid.world_to_cell(samples.points_xy)
    reachable = np.ones(len(cells), dtype=bool)
    if unseen_mask is not None:
        inside = grid.in_bounds(cells)
        reachable[inside] = unseen_mask[cells[inside, 0], cells[inside, 1]]
    if behind is not None:
        reachable &= behind.at(grid, cells)
    unseen_m2 = float(samples.area_m2[reachable].sum())
    if samples.seen_m2 + unseen_m2 <= 0.0:
        return NOTHING_HIDDEN
    return HiddenRegion(samples.seen_m2 / (samples.seen_m2 + unseen_m2), unseen_m2)
