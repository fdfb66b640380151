"""Correlative scan matching with a two-level branch and bound, vectorised in numpy.

Olson, "Real-time correlative scan matching", ICRA 2009: the target points become a likelihood
grid L(c) = exp(-d(c)^2 / (2 sigma^2)), d = distance to the nearest target point (a Euclidean
distance transform); a pose T scores the mean of L over the query points moved by T, and the
search is exhaustive over a window of translations and rotations, so it does not need a good
initial guess (unlike ICP).

Hess, Kohler, Rapp, Andor, "Real-time loop closure in 2D LIDAR SLAM", ICRA 2016, section V:
a precomputed grid L_k(c) = max of L over the k x k block starting at c bounds the score of
every translation inside a block from above. All blocks of all rotations are scored at once on
L_k; blocks are then expanded to their k^2 fine translations in decreasing bound order, and
the search stops when the next bound cannot beat the best fine score (exact, not a heuristic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.ndimage import distance_transform_edt, maximum_filter

_BATCH_BLOCKS = 32  # blocks expanded per branch-and-bound round
_BOUND_CHUNK_INDICES = 1 << 16  # values per chunk of the level-1 bound (256 kB)


@dataclass(frozen=True)
class LikelihoodGrid:
    """L on a grid with cell (row, col) centred at origin + (col, row) * resolution, stored
    with a zero border of ``pad`` cells so that lookups never need bounds checks."""

    origin_xy: np.ndarray
    resolution_m: float
    shape: tuple[int, int]  # (H, W) without the border
    pad: int
    fine: np.ndarray  # (H + 2 pad, W + 2 pad) float32 in [0, 1]
    coarse: np.ndarray  # the same shape: max of ``fine`` over the k x k block from each cell
    block_cells: int

    @classmethod
    def from_points(cls, points_xy: np.ndarray, resolution_m: float, sigma_m: float,
                    block_cells: int, window_xy_m: float) -> LikelihoodGrid:
        pts = np.asarray(points_xy, float).reshape(-1, 2)
        lo = pts.min(axis=0) - 3 * sigma_m
        shape = np.ceil((pts.max(axis=0) + 3 * sigma_m - lo) / resolution_m).astype(int) + 1
        occupied = np.zeros((shape[1], shape[0]), dtype=bool)
        cells = np.round((pts - lo) / resolution_m).astype(int)
        occupied[cells[:, 1], cells[:, 0]] = True
        d_m = distance_transform_edt(~occupied) * resolution_m
        fine = np.exp(-0.5 * (d_m / sigma_m) ** 2).astype(np.float32)
        # block max starting at each cell: a centred filter shifted by origin = -(k // 2)
        k = int(block_cells)
        coarse = maximum_filter(fine, size=k, origin=-(k // 2), mode="constant", cval=0.0)
        # border: twice the largest offset a lookup adds, so clamped indices land in zeros
        pad = 2 * (int(np.ceil(window_xy_m / resolution_m)) + 2 * k)
        return cls(lo, resolution_m, fine.shape, pad, np.pad(fine, pad), np.pad(coarse, pad), k)

    def padded_cells(self, rows: np.ndarray, cols: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) in the padded arrays; cells beyond the border are clamped into it
        (where any offset within the window still reads 0)."""
        h = self.pad // 2
        return (np.clip(rows + self.pad, h, self.shape[0] + 2 * self.pad - 1 - h),
                np.clip(cols + self.pad, h, self.shape[1] + 2 * self.pad - 1 - h))


@dataclass(frozen=True)
class CorrelativeMatch:
    T_target_source: np.ndarray  # best pose (x, y, yaw)
    score: float  # mean likelihood of the query points at the best pose, in [0, 1]
    evaluated_blocks: int  # blocks expanded by the branch and bound
    # best score found farther than the exclusion radius from the best pose (a lower bound of
    # the second peak, exact whenever it reaches ``ambiguity * score``; 0 if none was found)
    second_score: float = 0.0

    @property
    def ambiguity(self) -> float:
        """second-best peak / best peak: near 1 in a symmetric corridor (two places alike)."""
        return self.second_score / self.score if self.score > 0 else 1.0


def _window_means(windows: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Mean over the points of the windows at (rows, cols), each (..., N): (..., window size).
    ``windows`` is a view of the grid holding at each cell the window of values one point
    reads for all the poses at once (a k x k block of translations, or the lattice of block
    starts), so a point costs one indexed copy of a small patch, not one look-up per pose."""
    patches = windows[rows, cols]  # (..., N, a, b)
    return patches.sum(axis=-3).reshape(*rows.shape[:-1], -1) / rows.shape[-1]


def _block_windows(values: np.ndarray, k: int) -> np.ndarray:
    """At each cell, the k x k block starting there: the fine translations of a block."""
    return sliding_window_view(values, (k, k))


def _lattice_windows(values: np.ndarray, n: int, k: int) -> np.ndarray:
    """At each cell, the n x n lattice of cells k apart starting there: all block starts."""
    span = (n - 1) * k + 1
    return sliding_window_view(values, (span, span))[:, :, ::k, ::k]


def _top_indices(values: np.ndarray, n: int) -> np.ndarray:
    """Indices of the ``n`` largest of ``values``, largest first."""
    if n < len(values):
        top = np.argpartition(values, len(values) - n)[len(values) - n:]
    else:
        top = np.arange(len(values))
    return top[np.argsort(values[top], kind="stable")[::-1]]


def _cells(grid: LikelihoodGrid, points_xy: np.ndarray, thetas: np.ndarray,
           T_centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M, N) padded (rows, cols) of the points under each rotation about the centre pose."""
    a = T_centre[2] + thetas[:, None]  # (M, 1)
    c, s = np.cos(a), np.sin(a)
    x = c * points_xy[None, :, 0] - s * points_xy[None, :, 1] + T_centre[0]
    y = s * points_xy[None, :, 0] + c * points_xy[None, :, 1] + T_centre[1]
    cols = np.round((x - grid.origin_xy[0]) / grid.resolution_m).astype(np.int64)
    rows = np.round((y - grid.origin_xy[1]) / grid.resolution_m).astype(np.int64)
    return grid.padded_cells(rows, cols)


def _expand(grid: LikelihoodGrid, base: tuple[np.ndarray, np.ndarray], blocks: np.ndarray,
            bound_shape, ob_r: np.ndarray, ob_c: np.ndarray, fr: np.ndarray, fc: np.ndarray):
    """Fine scores of the k^2 translations of each block: per block its best
    (score, rotation index, row offset, col offset), each (nb,)."""
    m, b = np.unravel_index(blocks, bound_shape)
    dr = ob_r[b][:, None] + fr[None, :]  # (nb, k^2)
    dc = ob_c[b][:, None] + fc[None, :]
    rows, cols = base
    score = _window_means(_block_windows(grid.fine, grid.block_cells),
                          rows[m] + ob_r[b][:, None], cols[m] + ob_c[b][:, None])  # (nb, k^2)
    top = np.argmax(score, axis=1)
    rows = np.arange(len(blocks))
    return score[rows, top], m, dr[rows, top], dc[rows, top]


def score_at(grid: LikelihoodGrid, points_xy: np.ndarray, T_target_source: np.ndarray
             ) -> float:
    """The score :func:`match` gives one pose: the mean likelihood of the moved points."""
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    rows, cols = _cells(grid, pts, np.zeros(1), np.asarray(T_target_source, float))
    return float(grid.fine[rows, cols].mean()) if len(pts) else 0.0


def match(grid: LikelihoodGrid, points_xy: np.ndarray, T_centre: np.ndarray,
          window_xy_m: float, window_theta_rad: float, theta_step_rad: float,
          min_score: float = 0.0, max_blocks: int = 512, exclusion_m: float = 0.5,
          second_margin: float | None = None) -> CorrelativeMatch:
    """Best pose of ``points_xy`` (source frame) on ``grid`` within the window around
    ``T_centre`` (target frame): exhaustive in effect, by branch and bound over blocks.
    Blocks whose bound is below ``min_score`` are never expanded (Hess et al.: a match that
    could not be accepted need not be found); the score is then below ``min_score``. At most
    ``max_blocks`` blocks (the highest bounds) are expanded, which bounds the time in
    self-similar places where the bounds of many blocks are high.

    Second peak (the ratio test of Lowe 2004 applied to scan matching, as in Olson's
    correlative matcher, where a second distinct maximum as good as the first means the match
    is ambiguous): after the best pose is found, the branch and bound continues over the blocks
    farther than ``exclusion_m`` from it whose bound exceeds ``score - second_margin``, and stops
    as soon as one of them reaches that score (ambiguous) or no bound does (unambiguous). With
    ``second_margin = None`` nothing beyond the best is searched."""
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    T_centre = np.asarray(T_centre, float)
    k, res = grid.block_cells, grid.resolution_m
    n_theta = int(np.ceil(window_theta_rad / theta_step_rad))
    thetas = np.arange(-n_theta, n_theta + 1) * theta_step_rad
    base = _cells(grid, pts, thetas, T_centre)  # (M, N) rows and cols
    n_blocks = int(np.ceil(window_xy_m / (k * res)))
    starts = np.arange(-n_blocks, n_blocks + 1) * k - k // 2  # block starts, centred window
    ob_r, ob_c = (a.ravel() for a in np.meshgrid(starts, starts, indexing="ij"))  # (B,)
    # level 1: bound of every (rotation, block), the mean over points of the block maxima,
    # a few rotations at a time so the (rotations, N, B) patches stay in cache
    lattice = _lattice_windows(grid.coarse, len(starts), k)
    bound = np.empty((len(thetas), len(ob_r)), dtype=grid.coarse.dtype)  # (M, B)
    chunk = max(1, _BOUND_CHUNK_INDICES // max(1, len(ob_r) * len(pts)))
    for m0 in range(0, len(thetas), chunk):
        bound[m0:m0 + chunk] = _window_means(lattice, base[0][m0:m0 + chunk] + starts[0],
                                             base[1][m0:m0 + chunk] + starts[0])
    order = _top_indices(bound.ravel(), max_blocks)
    fr, fc = (a.ravel() for a in np.meshgrid(np.arange(k), np.arange(k), indexing="ij"))
    expanded = []  # per batch: (score, m, dr, dc) of each block's best translation
    best_score, best = -1.0, (0, 0, 0)
    done = 0
    while done < len(order) and bound.flat[order[done]] > max(best_score, min_score):
        batch = order[done:done + _BATCH_BLOCKS]
        done += len(batch)
        sc, m, dr, dc = _expand(grid, base, batch, bound.shape, ob_r, ob_c, fr, fc)
        expanded.append((sc, dr, dc))
        top = int(np.argmax(sc))
        if sc[top] > best_score:
            best_score, best = float(sc[top]), (int(m[top]), int(dr[top]), int(dc[top]))
    m, dr, dc = best
    second = 0.0
    if second_margin is not None and best_score >= min_score:
        second = _second_peak(grid, base, bound, order, done, expanded, (dr, dc),
                              best_score - second_margin, exclusion_m / res,
                              (ob_r, ob_c, fr, fc))
    # T = (t_centre + offset, theta_centre + theta_m): the offset is in the target frame
    T = np.array([T_centre[0] + dc * res, T_centre[1] + dr * res, T_centre[2] + thetas[m]])
    T[2] = (T[2] + np.pi) % (2 * np.pi) - np.pi
    return CorrelativeMatch(T, best_score, done, second)


def _second_peak(grid, base, bound, order, done, expanded, best_rc, target, excl_cells,
                 offsets) -> float:
    """Best score farther than ``excl_cells`` from ``best_rc``: from the blocks already
    expanded, then more blocks in bound order until one reaches ``target`` or no bound can."""
    ob_r, ob_c, fr, fc = offsets
    r0, c0 = best_rc
    second = 0.0
    for sc, dr, dc in expanded:
        far = np.hypot(dr - r0, dc - c0) > excl_cells
        if far.any():
            second = max(second, float(sc[far].max()))
    half = grid.block_cells / 2.0
    rest = order[done:]
    _, b = np.unravel_index(rest, bound.shape)
    far = np.hypot(ob_r[b] + half - r0, ob_c[b] + half - c0) > excl_cells + half
    rest = rest[far & (bound.flat[rest] > max(second, target))]
    for start in range(0, len(rest), _BATCH_BLOCKS):
        if second >= target:
            break
        batch = rest[start:start + _BATCH_BLOCKS]
        if bound.flat[batch[0]] <= max(second, target):
            break
        sc, _, dr, dc = _expand(grid, base, batch, bound.shape, ob_r, ob_c, fr, fc)
        far = np.hypot(dr - r0, dc - c0) > excl_cells
        if far.any():
            second = max(second, float(sc[far].max()))
    return second
